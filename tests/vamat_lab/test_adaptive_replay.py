"""A replay check of adaptive steps: recorded decisions, the replay's votes and decisions, in bags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from test_adaptive_episode import SHARP, SPEC, StubCell, run
from test_playback import RELIABLE, wire_bytes

from vamat_bag.writer import BagWriter
from vamat_cell import conversions
from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_lab.adaptive_replay import check_replay
from vamat_msgs.msg import MaterialDecision, MaterialVote

CONFIG = AdaptiveConfig(threshold=0.9)
OUTPUTS = {"vision": np.array([0.8, 0.2]), "touch": np.array([0.6, 0.4])}


def write(path: Path, messages: list[tuple[str, str, object]]) -> Path:
    with BagWriter(path) as writer:
        channels = {}
        for time_ns, (topic, type_name, msg) in enumerate(messages, start=1):
            if topic not in channels:
                channels[topic] = writer.add_topic(topic, f"vamat_msgs/msg/{type_name}", [RELIABLE])
            writer.write(channels[topic], wire_bytes(msg), time_ns)
    return path


def live_run(tmp_path: Path, tamper: bool = False) -> tuple[Path, StubCell]:
    cell = StubCell(OUTPUTS, {"vision": SHARP})
    run(cell, CONFIG)
    steps = [conversions.adaptive_step(SPEC, step, CONFIG, Time()) for step in cell.steps]
    if tamper:
        steps[1].modality = "touch"  # what the policy would not have chosen
    decision = MaterialDecision(episode_id=SPEC.episode_id, predicted="wood")
    messages = [("/cell/adaptive/steps", "AdaptiveStep", s) for s in steps]
    return write(tmp_path / "live", [*messages, ("/fusion/decision", "MaterialDecision", decision)]), cell


def replay_run(tmp_path: Path, cell: StubCell, vision: np.ndarray, predicted: str = "wood") -> Path:
    votes = [MaterialVote(episode_id=SPEC.episode_id, modality=m, sample_index=i, labels=["steel", "wood"],
                          probabilities=(vision if m == "vision" else OUTPUTS[m])[::-1].astype(np.float32))
             for m, i in cell.taken]  # another label order than the steps'
    decision = MaterialDecision(episode_id=SPEC.episode_id, predicted=predicted)
    return write(tmp_path / "replay", [*(("/classify/vision/votes", "MaterialVote", v) for v in votes),
                                       ("/fusion/decision", "MaterialDecision", decision)])


def test_a_faithful_replay_reproduces_every_step(tmp_path: Path) -> None:
    live, cell = live_run(tmp_path)
    check = check_replay(live, replay_run(tmp_path, cell, OUTPUTS["vision"]))
    assert check.reproduced and check.steps == 3 and check.episodes == 1
    assert check.posteriors_unchecked == 0 and check.largest_difference < 1e-6
    assert "3 of 3 decisions of 1 episodes reproduced by the policy; 3 of 3 posteriors" in check.summary()


def test_a_step_the_policy_would_not_take_is_caught(tmp_path: Path) -> None:
    live, cell = live_run(tmp_path, tamper=True)
    check = check_replay(live, replay_run(tmp_path, cell, OUTPUTS["vision"]))
    assert not check.reproduced
    assert check.actions_differ == [
        "cup:adaptive step 1: recorded Probe(modality='touch', rank=1), the policy gives "
        "Probe(modality='vision', rank=1)"]


def test_other_votes_or_another_decision_are_caught(tmp_path: Path) -> None:
    live, cell = live_run(tmp_path)
    check = check_replay(live, replay_run(tmp_path, cell, np.array([0.7, 0.3]), predicted="steel"))
    differing = [p.split(": ")[0] for p in check.posteriors_differ]
    assert differing == ["cup:adaptive step 1", "cup:adaptive step 2"]
    assert check.decisions_differ == ["cup:adaptive: decided wood live, steel in the replay"]
