"""The fixture of the benchmarks that run the whole cell: tiny models in the installed cell."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vamat_cell"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vamat_lab"))
from cell_runs import collection_config, episode_settings, run_cell, write_cell_config  # noqa: E402
from test_cell_end_to_end import RUN_TIMEOUT_S, TRAIN_OBJECTS, train_tiny_models  # noqa: E402

from vamat_lab.main_job import model_settings  # noqa: E402


@pytest.fixture(scope="module")
def tiny_cell(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, list[str]]:
    """A working directory, the installed whole cell, and the settings that load tiny models into it.

    The models are trained (1 epoch) on random episodes the collection cell takes of four study63
    objects, as the end-to-end tests train them: poor by design, enough to run every node.
    """
    cwd = tmp_path_factory.mktemp("cell")
    collection = collection_config(cwd / "collect.yaml")
    run_cell(cwd, ["--config", str(collection), "--run-id", "collect",
                   *episode_settings(TRAIN_OBJECTS, ["random"])], RUN_TIMEOUT_S)
    models = train_tiny_models(cwd / "bags" / "collect", cwd / "models")
    settings = [flag for setting in model_settings(models) for flag in ("--set", setting)]
    return cwd, write_cell_config(cwd / "cell.yaml"), settings
