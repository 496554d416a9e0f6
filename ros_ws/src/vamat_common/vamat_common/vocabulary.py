"""The words every vamat package shares: modalities, strategies, episode events, outcomes, stop reasons.

Each is an enum defined here once; what differs between the members (which service senses a
modality, which plan a strategy probes from) is a table beside it, so that code looks a member's
traits up instead of comparing strings. The string enums compare equal to their values, so they
travel in messages, bags, YAML and JSON as the plain words they always were.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Word(str, enum.Enum):  # noqa: UP042 (vamat runs on Python 3.10)
    """A string enum that prints, formats and shows as its value (``enum.StrEnum`` needs 3.11).

    A list of words reads ``['vision', 'touch']`` in a message, as the plain strings always did.
    """

    __str__ = str.__str__
    __format__ = str.__format__
    __repr__ = str.__repr__


class Modality(Word):
    """A sense of the cell, in the order its streams start and fusion concatenates them."""

    VISION = "vision"
    TOUCH = "touch"
    AUDIO = "audio"

    @property
    def sensing(self) -> Sensing:
        """The service that takes this modality's samples and the topic they are published on."""
        return SENSING[self]

    @property
    def sample_topic(self) -> str:
        """The orchestrator's topic of this modality's samples (relative to the cell's namespace)."""
        return f"cell/samples/{self.value}"


@dataclass(frozen=True)
class Sensing:
    """How the cell senses one modality: the probe service and its type (the sample goes out as a
    ``vamat_msgs/msg/Sample`` on ``Modality.sample_topic``)."""

    service: str  # relative to the cell's namespace
    service_type: str  # the ROS 2 interface type name of the service


SENSING: dict[Modality, Sensing] = {
    Modality.VISION: Sensing("camera/capture", "vamat_msgs/srv/CaptureView"),
    Modality.TOUCH: Sensing("tactile/probe", "vamat_msgs/srv/TactileProbe"),
    Modality.AUDIO: Sensing("impact_audio/probe", "vamat_msgs/srv/ImpactProbe"),
}

#: The modalities in their canonical order (fusion's feature order, the order streams start).
MODALITIES: tuple[Modality, ...] = tuple(Modality)


class Strategy(Word):
    """How an episode chooses where to look, press and strike."""

    ATTENTION = "attention"
    RANDOM = "random"
    ADAPTIVE = "adaptive"

    @property
    def traits(self) -> StrategyTraits:
        return STRATEGY_TRAITS[self]


@dataclass(frozen=True)
class StrategyTraits:
    """What differs between strategies."""

    planned_as: Strategy  # the plan it probes from (adaptive chooses among the attention plan's candidates)
    adaptive: bool  # probes one at a time, chosen on the fusion's posterior, until its stop rule
    salient: bool  # its plan comes from the attention model (saliency maps, interest points)


STRATEGY_TRAITS: dict[Strategy, StrategyTraits] = {
    Strategy.ATTENTION: StrategyTraits(planned_as=Strategy.ATTENTION, adaptive=False, salient=True),
    Strategy.RANDOM: StrategyTraits(planned_as=Strategy.RANDOM, adaptive=False, salient=False),
    Strategy.ADAPTIVE: StrategyTraits(planned_as=Strategy.ATTENTION, adaptive=True, salient=True),
}

#: Every strategy an episode may follow, and the study's (adaptive is asked for).
STRATEGIES: tuple[Strategy, ...] = tuple(Strategy)
DEFAULT_STRATEGIES: tuple[Strategy, ...] = (Strategy.ATTENTION, Strategy.RANDOM)
#: The strategies the attention node plans (the others probe from one of these plans).
PLANNED_STRATEGIES: tuple[Strategy, ...] = tuple(s for s in Strategy if s.traits.planned_as is s)


class EpisodeEventKind(enum.IntEnum):
    """What ``cell/episode`` announces (the values of vamat_msgs/EpisodeEvent)."""

    START = 0
    END = 1
    ABORT = 2


class Outcome(Word):
    """How an episode of a run ended, as the orchestrator and the run's report see it."""

    DECIDED = "decided"  # the fusion decided a material
    UNDECIDED = "undecided"  # ended without a decision
    ENDED = "ended"  # ended while collecting (no classifiers)
    ABORTED = "aborted"  # a service kept failing, or no decision could come
    UNFINISHED = "unfinished"  # started, never ended (the run was stopped)
    NOT_STARTED = "not started"  # planned, never started (the run was stopped first)


class StopReason(Word):
    """Why an episode stopped sampling (``stop_reason`` of EpisodeEvent and MaterialDecision)."""

    PLAN = "plan"  # a fixed plan: every planned sample taken
    CONFIDENT = "confident"  # the posterior reached the threshold
    BUDGET = "budget"  # the probe or cost budget is spent
    EXHAUSTED = "exhausted"  # no candidate left to probe
