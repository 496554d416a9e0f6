"""The shared vocabulary: words that travel as their plain strings, tables that cover every word."""

import json
import pickle

import pytest

from vamat_common.vocabulary import (
    DEFAULT_STRATEGIES,
    MODALITIES,
    PLANNED_STRATEGIES,
    SENSING,
    STRATEGY_TRAITS,
    EpisodeEventKind,
    Modality,
    Outcome,
    StopReason,
    Strategy,
)


def test_words_print_format_compare_and_serialize_as_their_plain_strings() -> None:
    assert MODALITIES == ("vision", "touch", "audio")
    assert [str(m) for m in MODALITIES] == ["vision", "touch", "audio"]
    assert f"{Strategy.ADAPTIVE}:{Outcome.ABORTED}" == "adaptive:aborted"
    assert repr(list(DEFAULT_STRATEGIES)) == "['attention', 'random']"
    assert json.dumps({Modality.TOUCH: [StopReason.BUDGET]}) == '{"touch": ["budget"]}'
    assert {"vision": 1}[Modality.VISION] == 1 and Modality("audio") is Modality.AUDIO
    assert pickle.loads(pickle.dumps(Strategy.RANDOM)) is Strategy.RANDOM


def test_every_modality_and_strategy_has_its_traits() -> None:
    assert set(SENSING) == set(Modality) and set(STRATEGY_TRAITS) == set(Strategy)
    assert Modality.TOUCH.sensing.service == "tactile/probe"
    assert Modality.AUDIO.sample_topic == "cell/samples/audio"
    assert len({m.sensing.service for m in Modality}) == len(Modality)
    adaptive = Strategy.ADAPTIVE.traits
    assert adaptive.adaptive and adaptive.planned_as is Strategy.ATTENTION and adaptive.salient
    assert not Strategy.RANDOM.traits.salient and not Strategy.ATTENTION.traits.adaptive
    # the attention node plans exactly the strategies that probe from a plan of their own
    assert PLANNED_STRATEGIES == (Strategy.ATTENTION, Strategy.RANDOM)


@pytest.mark.parametrize(("word_class", "word"), [(Modality, "Vision"), (Modality, ""), (Strategy, "rand")])
def test_an_unknown_word_is_refused(word_class: type, word: str) -> None:
    with pytest.raises(ValueError):
        word_class(word)


def test_episode_event_kinds_are_the_message_constants() -> None:
    from vamat_msgs.msg import EpisodeEvent

    assert (EpisodeEventKind.START, EpisodeEventKind.END, EpisodeEventKind.ABORT) == (
        EpisodeEvent.START, EpisodeEvent.END, EpisodeEvent.ABORT)


def test_the_orchestrator_calls_each_modality_by_its_service_type() -> None:
    from vamat_cell.orchestrator_node import SENSING_TYPES, SERVICE_TYPES

    for modality in Modality:
        srv_type = SERVICE_TYPES[modality.sensing.service]
        assert srv_type is SENSING_TYPES[modality]
        assert modality.sensing.service_type == f"vamat_msgs/srv/{srv_type.__name__}"
