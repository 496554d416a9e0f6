"""Which latched history samples a respawned classifier still classifies."""

from __future__ import annotations

from vamat_classify.latched_inputs import OpenEpisode


def test_only_the_history_of_the_last_started_episode_is_classified() -> None:
    history = OpenEpisode()
    assert not history.admit("ep2", "ep2/0")  # its START has not come yet: held
    assert history.started("ep1", live=False) == []
    assert history.started("ep2", live=False) == ["ep2/0"]
    assert history.admit("ep2", "ep2/1")  # the running episode
    assert not history.admit("ep1", "ep1/3")  # decided before the node started, and not held


def test_a_live_start_drops_the_samples_still_held() -> None:
    history = OpenEpisode()
    assert not history.admit("ep0", "ep0/0")  # its START is older than the events' history
    assert history.started("ep5", live=True) == []
    assert history.started("ep0", live=False) == []
