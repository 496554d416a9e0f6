"""Waiting in the orchestrator: for an answer on the executor thread, for a decision; a shutdown ends both."""

from __future__ import annotations

import threading
import time

import pytest
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.task import Future

from vamat_cell.core.decisions import DECIDER_CHECK_S, DecisionBoard
from vamat_common.spinning import SpinningThread


@pytest.fixture
def spinning():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=99)
    node = rclpy.create_node("spinning_test", context=context, start_parameter_services=False)
    thread = SpinningThread(SingleThreadedExecutor(context=context))
    thread.start(node)
    yield context, node, thread
    thread.stop()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_a_waiter_sees_its_answer_and_times_out_without_one(spinning) -> None:
    _, node, thread = spinning
    answered, unanswered = Future(), Future()
    node.create_timer(0.1, lambda: answered.done() or answered.set_result(1))
    assert thread.wait_for(answered, 5.0)
    started = time.monotonic()
    assert not thread.wait_for(unanswered, 0.3)
    assert 0.25 <= time.monotonic() - started < 2.0


def test_a_shutdown_wakes_a_waiter_at_once(spinning) -> None:
    context, _, thread = spinning
    stopped = threading.Event()
    thread.on_stop(stopped.set)
    threading.Timer(0.2, rclpy.shutdown, kwargs={"context": context}).start()
    started = time.monotonic()
    with pytest.raises(ExternalShutdownException):
        thread.wait_for(Future(), 60.0)
    assert time.monotonic() - started < 2.0, "the waiter waited for an answer that could not come"
    assert stopped.wait(2.0), "the stop callbacks ran"


def test_closing_the_decision_board_wakes_its_waiter_at_once() -> None:
    board = DecisionBoard()
    board.post("ep1", "steel")
    assert board.wait("ep1", 0.0) == "steel"
    threading.Timer(0.2, board.close).start()
    started = time.monotonic()
    assert board.wait("ep2", 60.0) is None and board.closed
    assert time.monotonic() - started < 2.0


def test_a_decision_wait_ends_soon_after_its_decider_went_away() -> None:
    board = DecisionBoard()
    leaves_at = time.monotonic() + 0.3
    started = time.monotonic()
    assert board.wait("ep1", 60.0, gone=lambda: time.monotonic() >= leaves_at) is None
    assert 0.3 <= time.monotonic() - started < 0.3 + 2 * DECIDER_CHECK_S
    board.post("ep2", "wood")
    assert board.wait("ep2", 60.0, gone=lambda: True) == "wood"  # a decision already in is kept
