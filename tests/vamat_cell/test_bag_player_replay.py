"""Replay equals the run that recorded it: ``run_cell.py --replay`` twice, same checkpoint, same decisions.

The first replay plays a synthetic recording (classify_synth's learnable samples) into the real
classifier and fusion nodes and records their decisions, as a live run records them; the second
replays that first run's own bag. With the same checkpoint both decide every episode alike, and
both reports name every episode against the ground truth of the bag they replayed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "vamat_classify"))
from cell_runs import run_cell  # noqa: E402
from classify_synth import write_synthetic_bag  # noqa: E402
from test_playback import LATCHED, RELIABLE  # noqa: E402

from vamat_bag.playback import PlaybackReader, TopicSelection  # noqa: E402
from vamat_bag.reader import BagReader  # noqa: E402
from vamat_bag.writer import BagWriter  # noqa: E402
from vamat_lab.run_results import episode_results  # noqa: E402

RUN_TIMEOUT_S = 240.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A synthetic recording (one episode per object) and a vision checkpoint trained on it."""
    from vamat_classify.checkpoint import save_checkpoint
    from vamat_classify.core.dataset import object_materials, split_by_object
    from vamat_classify.core.experiment import train_classifier
    from vamat_classify.core.recognisers import RecogniserSpec
    from vamat_classify.dataset_cache import read_bag

    folder = tmp_path_factory.mktemp("replay")
    write_synthetic_bag(folder / "written", objects_per_material=1, samples_per_modality=2, seed=4)
    vision = read_bag(folder / "written")["vision"]
    split = split_by_object(object_materials([vision]), n_splits=3, seed=0)
    spec = RecogniserSpec(input_size="64", epochs=1, batch_size=8)
    trained = train_classifier(vision, split, spec, kinds=("paper",))
    return (as_recorded(folder / "written", folder / "synthetic"),
            save_checkpoint(folder / "vision.pt", "classifier", **trained.payload))


def as_recorded(source: Path, target: Path) -> Path:
    """Copy a bag written by rosbags into one as the recorder writes it, the offered QoS included."""
    with PlaybackReader(source, TopicSelection((".*",))) as reader, BagWriter(target) as writer:
        channels = {topic.topic: writer.add_topic(topic.topic, topic.type_name,
                                                  [LATCHED if "ground_truth" in topic.topic else RELIABLE])
                    for topic in reader.playback_topics}
        for message in reader.playback_messages():
            writer.write(channels[message.topic], message.data, message.log_time_ns)
    return target


def replay(bag: Path, run_id: str, checkpoint: Path, cwd: Path, *topics: str) -> str:
    """Run ``run_cell.py --replay`` with the vision classifier only; return its output."""
    replayed = ["cell/episode", "cell/samples/vision", *topics]
    run = run_cell(cwd, ["--replay", str(bag), "--run-id", run_id,
                         "--only", "recorder,vision_classifier,fusion,bag_player",
                         "--set", f"vision_classifier.checkpoint={checkpoint}",
                         "--set", "fusion.modalities=[vision]", "--set", f"bag_player.topics={replayed}"],
                   RUN_TIMEOUT_S)
    return run.output()


def decisions(bag: Path) -> dict[str, tuple[str, list[float]]]:
    with BagReader(bag) as reader:
        return {m.message.episode_id: (m.message.predicted, list(m.message.probabilities))
                for m in reader.messages(["/fusion/decision"])}


@pytest.mark.graph
def test_replaying_a_run_decides_what_the_run_decided(recorded: tuple[Path, Path], tmp_path: Path) -> None:
    synthetic, checkpoint = recorded
    # The first run stands for the live one: its scene's ground truth is recorded with it.
    first_output = replay(synthetic, "first", checkpoint, tmp_path, "scene/ground_truth")
    first = tmp_path / "bags" / "first"
    second_output = replay(first, "second", checkpoint, tmp_path)
    second = tmp_path / "bags" / "second"

    live, again = decisions(first), decisions(second)
    assert len(live) == 6, first_output
    assert sorted(again) == sorted(live), second_output
    for episode_id, (predicted, probabilities) in live.items():
        assert again[episode_id][0] == predicted
        np.testing.assert_allclose(again[episode_id][1], probabilities, atol=1e-6)

    results = episode_results([second], ground_truth_bags=[first])
    assert [r.truth for r in results] == [r.object_id.split("_")[1] for r in results]
    for output in (first_output, second_output):
        assert "accuracy random: fusion" in output and "ep_synth_wood_0_random" in output
