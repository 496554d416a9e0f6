"""The main job of ``run_cell.py``: explore the object set, learn the materials, report.

1. Split the object set by object (stratified by material, seeded): training and held-out objects.
2. Unless models trained on that split with these settings exist under ``models/``: run the cell
   without classifiers on the training objects (attention and random episodes, recorded to a
   bag), then train one classifier per modality and the fusion MLP from that bag.
3. Run the whole cell with those models on the held-out objects, recorded to a bag.
4. Print every episode's decisions against the truth and the accuracy per strategy, and write a
   Markdown report with confusion matrices and the saliency overlays the attention node saw.

Each step is a real cell run through the launcher (every node its own process) or a training
run from a bag; nothing is shared in memory between them. The terminal shows the stages, a bar
over each run's episodes and over each network's epochs, and the nodes' warnings and errors;
every node's whole log is in ``runs/<run>/logs/`` (and on the terminal with ``--verbose``).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path

from vamat_bag.playback import PlaybackError, check_replayable
from vamat_cell import launcher
from vamat_classify.model_store import (
    DEFAULT_EPOCHS,
    DEFAULT_FUSION_EPOCHS,
    DEFAULT_INPUT_SIZE,
    FUSION,
    MODELS_DIR,
    checkpoint_path,
    checkpoints,
    is_complete,
    keyed_name,
    run_folder,
)
from vamat_lab.adaptive_replay import check_replay
from vamat_lab.collection import collect, episode_settings
from vamat_lab.episode_progress import EpisodeProgress
from vamat_lab.run_results import (
    EpisodeResult,
    episode_results,
    format_table,
    interruption_line,
    with_unstarted,
)
from vamat_lab.world_truth import object_materials

logger = logging.getLogger("vamat_lab.main_job")

REPLAY_CONFIG = "cell_replay.yaml"  # installed beside the default cell.yaml


@dataclass(frozen=True)
class JobConfig:
    """What the main job does; the defaults reproduce the study on study63."""

    object_set: str = "study63"  # packaged object set name or manifest path
    seed: int = 0  # seeds the split, every episode and the training
    held_out_fraction_folds: int = 3  # 1 of this many stratified folds of objects is held out
    objects_per_material: int = 0  # > 0: use only this many objects of each material (quick runs)
    epochs: int = DEFAULT_EPOCHS  # training epochs per modality classifier
    fusion_epochs: int = DEFAULT_FUSION_EPOCHS  # epochs of the fusion MLP
    input_size: str = DEFAULT_INPUT_SIZE  # "cpu" (112 px, 64 mel bands) or "224" (the paper's input size)
    models_dir: Path = MODELS_DIR  # trained models, one folder per split and training setting
    retrain: bool = False  # train again even when matching models exist
    strategies: tuple[str, ...] = ("attention", "random")  # collected for training
    prior: Path | None = None  # the backbones' initial weights (a prior folder); None: from scratch
    evaluated: tuple[str, ...] = ("attention", "random")  # run on the held-out objects (or adaptive)

    def models_key(self, train_objects: list[str]) -> str:
        """Identify the models trained on these objects with these settings."""
        identity = {
            "object_set": self.object_set,
            "objects": sorted(train_objects),
            "seed": self.seed,
            "epochs": self.epochs,
            "fusion_epochs": self.fusion_epochs,
            "input_size": self.input_size,
            "strategies": list(self.strategies),
            "calibrated": True,  # checkpoints carry their temperature and validation confusion
            "recognisers": "tuned/features/hybrid, the validation objects choose",  # training_run's
            **({"prior": self.prior.name} if self.prior else {}),
        }
        return keyed_name(Path(self.object_set).stem, identity)


@dataclass(frozen=True)
class JobResult:
    exit_code: int
    results: list[EpisodeResult]
    bag: Path | None
    report: Path | None


def split_objects(config: JobConfig) -> tuple[list[str], list[str]]:
    """Return (training, held-out) object ids, stratified by material and seeded."""
    from vamat_classify.core.dataset import split_by_object

    materials = object_materials(config.object_set, config.objects_per_material)
    split = split_by_object(materials, n_splits=config.held_out_fraction_folds, fold=0, seed=config.seed)
    held_out = sorted(split.test_objects)
    return sorted(set(materials) - set(held_out)), held_out


def run_main_job(config: JobConfig, base: launcher.LaunchOptions) -> JobResult:
    """Collect and train when needed, then evaluate on held-out objects; return what happened.

    A stop (Ctrl-C, SIGTERM) ends the job with exit code 130, after what was done is reported.
    """
    base = dataclasses.replace(base, interrupted_code=launcher.EXIT_INTERRUPTED)
    train_objects, held_out = split_objects(config)
    logger.info(
        "%d training objects, %d held-out objects; networks start from %s",
        len(train_objects),
        len(held_out),
        f"the prior {config.prior}" if config.prior else "scratch (no prior: scripts/pretrain.py builds one)",
    )
    models = run_folder(config.models_key(train_objects), config.models_dir)
    if config.retrain or not is_complete(models):
        code = collect_and_train(config, base, train_objects, models)
        if code != launcher.EXIT_OK:
            return JobResult(code, [], None, None)
    else:
        logger.info("stages 1-2/3: reusing the models in %s (--retrain trains new ones)", models)
    return evaluate(config, base, held_out, models)


def with_progress(
    base: launcher.LaunchOptions, description: str
) -> tuple[launcher.LaunchOptions, EpisodeProgress]:
    """Return ``base`` with a progress bar over its episodes watching the nodes' output."""
    progress = EpisodeProgress(description)
    return dataclasses.replace(base, watchers=(*base.watchers, progress.watch)), progress


def launch_watched(options: launcher.LaunchOptions, description: str) -> int:
    """Run the cell of ``options`` under a progress bar over its episodes; return its exit code.

    The bar ends complete when the run ended by itself, else where the run got to.
    """
    options, progress = with_progress(options, description)
    code = launcher.EXIT_FAILED
    try:
        code = launcher.launch(options)
    finally:
        progress.close(finished=code == launcher.EXIT_OK)
    return code


def collect_and_train(
    config: JobConfig, base: launcher.LaunchOptions, train_objects: list[str], models: Path
) -> int:
    """Record training episodes on the training objects, then train every model from the bag."""
    from vamat_classify.training_run import TrainingOptions, train_models

    logger.info("stage 1/3: collecting training episodes on %d objects", len(train_objects))
    options, progress = with_progress(base, "collecting")
    code = launcher.EXIT_FAILED
    try:
        code, bag = collect(options, job_episode_settings(config, train_objects),
                            f"{base.run_id}-collect" if base.run_id else None)
    finally:
        progress.close(finished=code == launcher.EXIT_OK)
    if code != launcher.EXIT_OK:
        return code
    logger.info("stage 2/3: training the classifiers and the fusion MLP into %s", models)
    train_models(
        TrainingOptions(
            bags=(bag,),
            seed=config.seed,
            epochs=config.epochs,
            fusion=True,
            fusion_epochs=config.fusion_epochs,
            input_size=config.input_size,
            hold_out_test=False,
            init_weights=config.prior,
        ),
        models,
    )
    return launcher.EXIT_OK


def evaluate(config: JobConfig, base: launcher.LaunchOptions, held_out: list[str], models: Path) -> JobResult:
    """Run the whole cell with the trained models on the held-out objects and report."""
    from vamat_lab.run_report import write_report

    episodes = episode_settings(config.object_set, held_out, config.evaluated, config.seed)
    options = dataclasses.replace(base, settings=(*episodes, *model_settings(models), *base.settings))
    plan = launcher.prepare(options)
    logger.info("stage 3/3: evaluating on %d held-out objects into %s", len(held_out), plan.bag_path)
    code = launch_watched(dataclasses.replace(options, run_id=plan.run_id), "evaluating")
    if not plan.bag_path.exists():
        return JobResult(code or launcher.EXIT_FAILED, [], None, None)
    results = episode_results([plan.bag_path])
    note = ""
    if code == launcher.EXIT_INTERRUPTED:
        results = with_unstarted(results, [(o, s) for o in held_out for s in config.evaluated])
        note = interruption_line(results)
    report = write_report(plan.bag_path, results, plan.run_path / "report", models, note)
    start = f"the prior {config.prior.name}" if config.prior else "scratch"
    print(f"\n{format_table(results)}\n\nbag: {plan.bag_path}\nreport: {report}")
    print(f"models: {models} (networks from {start})")
    if note:
        print(note)
    return JobResult(code, results, plan.bag_path, report)


def job_episode_settings(config: JobConfig, objects: list[str]) -> tuple[str, ...]:
    """Return the --set overrides that make the cell explore ``objects`` with the job's seed."""
    return episode_settings(config.object_set, objects, config.strategies, config.seed)


def model_settings(models: Path) -> tuple[str, ...]:
    """Return the --set overrides that load the models of a models folder into the cell."""
    paths = {model: path.absolute() for model, path in checkpoints(models).items()}
    return (*(f"{m}_classifier.checkpoint={paths[m]}" for m in ("vision", "touch", "audio")),
            f"fusion.fusion_checkpoint={paths['fusion']}")


def fusion_exponents(models: Path | None) -> dict[str, float]:
    """The fusion checkpoint's tempering of each modality's samples (none without models)."""
    if models is None or not checkpoint_path(models, FUSION).is_file():
        return {}
    from vamat_classify.checkpoint import load_checkpoint

    calibrations = load_checkpoint(checkpoint_path(models, FUSION), kind="fusion").get("likelihoods", {})
    return {m: float(c["object_exponent"]) for m, c in calibrations.items() if "object_exponent" in c}


def replay(options: launcher.LaunchOptions, replayed_bag: Path, models: Path | None) -> int:
    """Run the replay cell, then report its decisions against the replayed bag's ground truth.

    The classifiers use ``models`` unless the caller's own settings name checkpoints.
    """
    from vamat_bag.reader import BagReadError

    if not replayed_bag.exists():
        raise launcher.CellConfigError(f"--replay {replayed_bag}: no such bag")
    try:
        count = check_replayable(replayed_bag)
    except PlaybackError as error:
        raise launcher.CellConfigError(f"--replay {replayed_bag}: {error}") from None
    logger.info("replaying %d messages of %s", count, replayed_bag)
    settings = (f"bag_player.bag={replayed_bag.absolute()}", *(model_settings(models) if models else ()))
    options = dataclasses.replace(options, settings=(*settings, *options.settings),
                                  interrupted_code=launcher.EXIT_INTERRUPTED)
    plan = launcher.prepare(options)  # fixes the run id, so that the replay's own bag is known
    code = launch_watched(dataclasses.replace(options, run_id=plan.run_id), "replaying")
    try:
        results = episode_results([plan.bag_path], ground_truth_bags=[replayed_bag])
    except BagReadError as error:
        logger.error("no report: %s", error)
        return code or launcher.EXIT_FAILED
    print(f"\nreplay of {replayed_bag}:\n{format_table(results)}\nbag: {plan.bag_path}")
    if code == launcher.EXIT_INTERRUPTED:
        return code  # a partial replay reproduces only part of the run: nothing to check
    check = check_replay(replayed_bag, plan.bag_path, fusion_exponents(models))
    if check.steps:
        print(check.summary())
        if not check.reproduced:
            logger.error("the replay did not reproduce the adaptive run's decisions")
            return code or launcher.EXIT_FAILED
    return code
