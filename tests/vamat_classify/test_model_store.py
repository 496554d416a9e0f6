"""The models folder's layout: model_store names its paths, training writes them, no one else joins them."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from classify_synth import write_synthetic_bag

from vamat_classify import model_store
from vamat_classify.checkpoint import load_checkpoint
from vamat_classify.training_run import TrainingOptions, train_models

REPO = Path(__file__).resolve().parents[2]
#: The names of the models folder's layout, which only model_store joins into paths.
LAYOUT_NAMES = {
    model_store.MODELS_DIR.name,
    model_store.PRIORS,
    model_store.BENCHMARKS,
    model_store.CHECKPOINT,
    model_store.RUN_SUMMARY,
}
PATH_METHODS = {"Path", "PurePath", "joinpath", "glob", "rglob", "with_name"}


def test_the_layout_is_the_one_existing_models_folders_have() -> None:
    run = model_store.run_folder("r")
    assert run == Path("models/r")
    assert {model: str(path) for model, path in model_store.checkpoints(run).items()} == {
        "vision": "models/r/vision/checkpoint.pt",
        "touch": "models/r/touch/checkpoint.pt",
        "audio": "models/r/audio/checkpoint.pt",
        "fusion": "models/r/fusion/checkpoint.pt",
    }
    files = {model: run / name for model, name in model_store.MODEL_FILES.items()}
    assert files == model_store.checkpoints(run)
    assert model_store.model_folder(run, "touch") == Path("models/r/touch")
    assert model_store.config_path(run) == Path("models/r/config.json")
    assert model_store.summary_path(run) == Path("models/r/summary.json")
    assert model_store.priors_dir() == Path("models/priors")
    assert model_store.prior_folder("pool1k-0123456789ab") == Path("models/priors/pool1k-0123456789ab")
    benchmark = model_store.benchmark_run("vamat-1k-0123456789ab")
    assert benchmark == Path("models/benchmarks/vamat-1k-0123456789ab")
    assert model_store.run_folder("r", Path("/tmp/elsewhere")) == Path("/tmp/elsewhere/r")


def test_an_unnamed_run_is_named_by_its_time_stamp(tmp_path: Path) -> None:
    run = model_store.run_folder("", tmp_path)
    assert run.parent == tmp_path
    assert re.fullmatch(r"\d{8}-\d{6}", run.name), run.name


def test_keyed_names_keep_the_keys_folders_were_made_with() -> None:
    """The key is sorted JSON's SHA-256, so existing runs, priors and benchmarks are found again."""
    identity = {"bag": "pool1k-0123456789ab", "settings": {"epochs": 2, "seed": 0}}
    assert model_store.keyed_name("pool1k", identity) == "pool1k-c30f90190db6"  # hashlib, before this module
    assert model_store.keyed_name("s", {"seed": 3, "objects": ["b", "a"]}) == "s-80d1eef56d8d"
    assert model_store.keyed_name("s", {"seed": 4, "objects": ["b", "a"]}) != "s-80d1eef56d8d"


def test_newest_run_skips_priors_benchmarks_and_partial_runs(tmp_path: Path) -> None:
    for run in (tmp_path / "partial", model_store.prior_folder("p-0", tmp_path), tmp_path / "done"):
        for model in model_store.MODELS if run.name == "done" else ("vision",):
            path = model_store.checkpoint_path(run, model)
            path.parent.mkdir(parents=True)
            path.write_bytes(b"")
    assert model_store.is_complete(tmp_path / "done") and not model_store.is_complete(tmp_path / "partial")
    assert model_store.newest_run(tmp_path) == tmp_path / "done"


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    root = tmp_path_factory.mktemp("store")
    write_synthetic_bag(root / "bag", objects_per_material=3, samples_per_modality=2, seed=2)
    options = TrainingOptions(
        bags=(root / "bag",),
        input_size="64",
        epochs=1,
        batch_size=8,
        n_splits=3,
        fusion=True,
        fusion_epochs=2,
        cache_dir=root / "cache",
    )
    run = model_store.run_folder("r", root / "models")
    return run, train_models(options, run)


def test_training_writes_the_paths_model_store_names(trained_run: tuple[Path, dict]) -> None:
    run, summary = trained_run
    beside = {"curves.csv", "curves.png", "metrics.json"}
    expected = {model_store.config_path(run), model_store.summary_path(run)} | {
        path for model in model_store.MODELS
        for path in (model_store.checkpoint_path(run, model),
                     *(model_store.model_folder(run, model) / name for name in beside))
    }
    assert {path for path in run.rglob("*") if path.is_file()} == expected
    for model in model_store.MODELS:
        assert summary["models"][model]["checkpoint"] == str(model_store.checkpoint_path(run, model))
    assert model_store.is_complete(run)
    assert model_store.newest_run(run.parent) == run


def test_the_checkpoints_model_store_finds_load_as_their_models(trained_run: tuple[Path, dict]) -> None:
    run, _ = trained_run
    kinds = {model: load_checkpoint(path)["kind"] for model, path in model_store.checkpoints(run).items()}
    assert kinds == {"vision": "classifier", "touch": "classifier", "audio": "classifier", "fusion": "fusion"}


def layout_literals(path: Path) -> list[str]:
    """Return ``line: text`` of every string joined into a path that names a part of the models layout.

    A string counts when it is an argument of ``Path(...)`` (or ``joinpath``, ``glob``, ...), an
    operand of ``/`` or an argparse ``default=``, and one of its ``/``-separated parts is a layout
    name (``"models"``, ``"models/priors"``, ``"checkpoint.pt"``, ...). Dictionary keys such as a
    summary's ``"models"`` and prose in help texts and docstrings are not paths and do not count.
    """
    joined: list[ast.AST] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            joined += [node.left, node.right]
        elif isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            joined += node.args if name in PATH_METHODS else []
            joined += [keyword.value for keyword in node.keywords if keyword.arg == "default"]
    found: list[tuple[int, str]] = []
    for node in joined:
        texts = node.values if isinstance(node, ast.JoinedStr) else [node]
        for text in texts:
            if (isinstance(text, ast.Constant) and isinstance(text.value, str)
                    and LAYOUT_NAMES & set(text.value.split("/"))):
                found.append((text.lineno, f"{text.lineno}: {text.value!r}"))
    return [line for _, line in sorted(found)]


def test_no_module_but_model_store_joins_the_models_layout() -> None:
    modules = sorted((REPO / "ros_ws" / "src").rglob("*.py")) + sorted((REPO / "scripts").glob("*.py"))
    modules = [m for m in modules if m.name != "model_store.py"]
    assert len(modules) > 50
    offenders = {}
    for module in modules:
        found = layout_literals(module)
        if found:
            offenders[module.relative_to(REPO).as_posix()] = found
    assert not offenders, f"ask vamat_classify.model_store for these paths instead: {offenders}"


def test_the_layout_check_sees_a_default_and_a_joined_checkpoint(tmp_path: Path) -> None:
    module = tmp_path / "module.py"
    module.write_text(
        "from pathlib import Path\n"
        "def parser(p):\n"
        "    '''Reads models/ (prose: fine).'''\n"
        "    p.add_argument('--models-dir', type=Path, default=Path('models'))\n"
        "    p.add_argument('--out', default='models/priors')\n"
        "    summary = {'models': {}}\n"
        "    return run / 'vision' / 'checkpoint.pt', f'{run}/x', summary['models']\n"
    )
    assert layout_literals(module) == ["4: 'models'", "5: 'models/priors'", "7: 'checkpoint.pt'"]
