"""Render the study report's prose: its opening, what the numbers show, and the world it ran in.

The words are generated from the computed numbers (a finding needs both intervals to agree),
so that a report says no more than its tables do.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import yaml

from vamat_classify.core.evaluation import markdown_table
from vamat_lab.study.report_format import PROTOCOL_NAMES, pct, signed
from vamat_lab.study.report_numbers import NetworkGap, StudyNumbers
from vamat_lab.study.results import Difference
from vamat_lab.study.settings import StudySettings, prior_model


def opening(numbers: StudyNumbers, settings: StudySettings, name: str) -> list[str]:
    """The title and the paragraph that says what the two protocols measure."""
    return [
        f"# Study `{name}`: does attention-guided sampling help?",
        f"{numbers.objects} objects; samples per modality "
        f"and strategy {json.dumps(numbers.samples)}. Two protocols, always side by side: **by object** "
        f"(stratified grouped {settings.folds}-fold: a test object is never seen in training; this "
        f"measures recognising a material) and **by sample** (stratified {settings.folds}-fold over the "
        "samples: an object's other samples may be in training; this measures recognising an object seen "
        "before, not a material). "
        + (
            f"Every network runs twice: from scratch (the tables' `{settings.backbones[0]}`) and from the "
            f"pool prior `{Path(settings.prior).name}` (`{prior_model(settings.backbones[0])}`, compared in "
            "*Scratch against the pool prior*)."
            if settings.prior
            else "Every network starts from scratch (no prior was given)."
        ),
    ]


def verdict(d: Difference) -> str:
    """Say in words what a paired difference shows: both intervals must agree for a finding."""
    sides = [1 if i.low > 0 else -1 if i.high < 0 else 0 for i in (d.over_folds, d.over_objects)]
    better = "attention" if sum(sides) > 0 else "random"
    if sides[0] == sides[1] != 0:
        finding = f"{better} is better (both intervals exclude 0)"
    elif any(sides) and 0 in sides:
        finding = f"weak evidence that {better} is better (one of the two intervals excludes 0)"
    elif any(sides):
        finding = "the two intervals disagree in direction: no finding"
    else:
        finding = "no difference can be told from noise"
    return (
        f"attention minus random {signed(d.over_folds.mean)} points (p = {d.folds_test.p_value:.3f} over "
        f"folds, {d.objects_test.p_value:.3f} over objects): {finding}."
    )


def discussion(
    differences: Sequence[Difference], gaps: Sequence[NetworkGap], settings: StudySettings
) -> list[str]:
    """Say what the numbers show, and why they differ from the paper's."""
    lines = [
        f"- {PROTOCOL_NAMES[d.protocol]}, {d.modality}: {verdict(d)}"
        for d in differences
        if d.model == settings.backbones[0]
    ]
    lines.append(
        f"- With {settings.folds} folds the smallest p a sign-flip test over folds can give is "
        f"2 / 2^{settings.folds} = {2 / 2**settings.folds:.4f}; the test over objects resolves finer."
    )
    gap_text = "; ".join(
        f"{g.modality} {PROTOCOL_NAMES[g.protocol]}: network {pct(g.network)} %, baseline {pct(g.baseline)} %"
        for g in gaps
    )
    return [
        "## Discussion",
        "\n".join(lines),
        "- Networks against the signal baseline (mean of both strategies): " + gap_text + ".",
        "- Why the numbers differ from the paper's: the paper fine-tunes ImageNet weights, which cannot be "
        "loaded here, so every network starts from scratch on a few hundred samples; its objects are "
        "ObjectFolder's scanned meshes and recordings, vamat's are generated and simulated; its split is "
        "most likely by sample, which the by-sample rows approximate and which lets a network recognise "
        "an object it has seen. The by-object rows are the ones that say whether a material is recognised.",
        "- The simulated world was fixed before this study ran and nothing in it was tuned to reproduce "
        "the paper's numbers.",
    ]


def world_section(
    world: dict, stages: Mapping[str, float], collection: dict, settings: StudySettings
) -> list[str]:
    """The world's digest, objects and parameters, the study's settings, and the wall time per stage."""
    stage_rows = [[name, f"{seconds:.0f}"] for name, seconds in stages.items()]
    return [
        "## The world and the settings",
        f"World digest `{world['digest']}` (object set, materials, simulator and attention code and "
        f"parameters, sampling); bags {', '.join(world['bags'])}.",
        f"- Objects: {world['objects']} of `{world['object_set']}`, by material {world['materials']}.",
        "- Collection: "
        + json.dumps({k: len(v) if k == "objects" else v for k, v in collection.items()})
        + " (the objects are listed in `metrics.json`).",
        f"- Study: {json.dumps(settings.as_dict())}.",
        f"- Code digest of the simulators, the attention model and the messages: "
        f"`{world.get('code_digest', '-')}`.",
        "<details><summary>The world's parameters (the simulators', the attention node's and the "
        "orchestrator's YAML)</summary>\n\n```yaml\n"
        + yaml.safe_dump(world.get("parameters", {}), sort_keys=True, width=100)
        + "```\n</details>",
        "### Wall time per stage (s)",
        "Folds: the summed time of each kind of task (a resumed study adds the tasks it ran to those that "
        "ran before). Collection: this run's (0 when the bags were reused) and the bags' recorded time.",
        markdown_table(["stage", "s"], stage_rows),
    ]
