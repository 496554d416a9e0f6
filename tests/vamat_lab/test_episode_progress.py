"""The main job's console: a bar over the episodes from the nodes' log lines, and only warnings shown."""

from __future__ import annotations

import io

from vamat_cell.core.console_sink import ConsoleSink
from vamat_lab.episode_progress import EpisodeProgress

#: Lines as rcutils formats them for the orchestrator and the fusion node.
START = "[INFO] [1797610876.519578944] [orchestrator]: episode {n}/4: study63_00{n}:random"
ABORTED = "[WARN] [1797610877.1] [orchestrator]: study63_002:random aborted: tactile/probe: force too high"
DECIDED = "[INFO] [1797610878.2] [fusion]: study63_001:random: wood (feature_mlp)"


def test_the_bar_follows_the_episodes_the_aborts_and_the_last_decision() -> None:
    progress = EpisodeProgress("evaluating")
    progress.watch("orchestrator", START.format(n=1))
    progress.watch("fusion", DECIDED)
    progress.watch("orchestrator", START.format(n=2))
    progress.watch("orchestrator", ABORTED)
    progress.watch("camera", START.format(n=4))  # another node's line that looks alike: ignored
    assert progress._bar is not None and (progress._bar.n, progress._bar.total) == (1, 4)
    assert (progress.current, progress.last_decision, progress.aborted) == (
        "study63_002:random", "study63_001:random -> wood", 1)
    progress.close()
    assert progress._bar is None


def test_the_console_shows_warnings_and_errors_and_every_watcher_sees_every_line() -> None:
    seen: list[tuple[str, str]] = []
    stream = io.StringIO()
    sink = ConsoleSink(stream, echo="warnings", watchers=[lambda node, line: seen.append((node, line))])
    lines = [START.format(n=1), ABORTED, "[ERROR] [1.0] [camera]: capture failed unexpectedly:",
             "Traceback (most recent call last):", "[DEBUG] [1.0] [camera]: detail"]
    for line in lines:
        sink.write("node", line)
    assert stream.getvalue().splitlines() == [f"[node] {line}" for line in lines[1:4]]
    assert [line for _, line in seen] == lines
    quiet = io.StringIO()
    ConsoleSink(quiet, echo="none").write("node", ABORTED)
    assert quiet.getvalue() == ""
