#!/usr/bin/env python3
"""Show what the attention model sees on one object: its eight maps, salient pixels, 3D plan.

    python3 scripts/attention_demo.py                                 # study63_000
    python3 scripts/attention_demo.py --object study63_041 --view 2
    python3 scripts/attention_demo.py --mesh cup.stl --output runs/my_demo

The object is rendered by the camera's own renderer from the attention node's exploration
views (same planner, default node parameters); the PNG shows one view's eight conspicuity maps
with their weights, the combined saliency map with the pixels NMS chose, and the 3D interest
points (coloured by saliency) with the chosen viewpoints (arrows along the optical axis).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

import bootstrap

if TYPE_CHECKING:  # the environment (numpy, vamat) exists only after bootstrap.enter()
    from vamat_attention.core.planner import Plan
    from vamat_sensors.core.scene_object import SceneObject


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object-set", default="study63",
                        help="object set name or manifest path (default: %(default)s)")
    parser.add_argument("--object", default="study63_000", help="object id in the set (default: %(default)s)")
    parser.add_argument("--mesh", type=Path, default=None,
                        help="a mesh file to use instead of the object set (grey, untextured)")
    parser.add_argument("--n-views", type=int, default=4, help="viewpoints to plan (default: %(default)s)")
    parser.add_argument("--n-points", type=int, default=10,
                        help="interest points to plan (default: %(default)s)")
    parser.add_argument("--exploration-views", type=int, default=6,
                        help="exploration captures (default: %(default)s)")
    parser.add_argument("--weights", choices=("ssim", "equal"), default="ssim",
                        help="feature weights (default: %(default)s)")
    parser.add_argument("--view", type=int, default=0, help="exploration view to show (default: %(default)s)")
    parser.add_argument("--size", type=int, default=256, help="capture side, pixels (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="plan seed (lighting) (default: %(default)s)")
    parser.add_argument("--output", type=Path, default=None,
                        help="run folder for attention.png and config.json "
                             "(default: runs/attention_demo/<object>-<time>)")
    return parser


def load_object(args: argparse.Namespace) -> SceneObject:
    """Return the object of the set, or a grey object around ``--mesh``."""
    import numpy as np
    import trimesh

    from vamat_sensors.core.object_library import load_object_set
    from vamat_sensors.core.scene_object import Appearance, PhysicalMaterial, SceneObject, SurfaceTexture

    if args.mesh is None:
        objects = load_object_set(args.object_set)
        if args.object not in objects:
            raise SystemExit(f"unknown object {args.object!r}; known: {', '.join(sorted(objects))}")
        return objects[args.object]
    mesh = trimesh.load_mesh(args.mesh, force="mesh")
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return SceneObject(object_id=args.mesh.stem, name=args.mesh.stem, category="mesh", material="plastic",
                       mesh=mesh, physical=PhysicalMaterial(1070.0, 1.4e9, 0.35, 30.0, 1e-6),
                       appearance=Appearance((0.8, 0.8, 0.8), np.full((8, 8, 3), 255, np.uint8), "painted",
                                             0.5, 0.6, 0.2),
                       surface=SurfaceTexture("smooth", 1e-6, 1e-3, 0.0, 0))


def draw(plan: Plan, obj: SceneObject, view_index: int, path: Path) -> None:
    """Write the figure: view, eight maps, combined map with pixels, 3D points and viewpoints."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from vamat_attention.core.saliency import FEATURE_NAMES

    view = plan.views[view_index]
    figure = plt.figure(figsize=(16, 12))
    panels = [("exploration view", view.capture.rgb, None)]
    panels += [(f"{name} (w={plan.weights[name]:.3f})", view.maps[name], "inferno") for name in FEATURE_NAMES]
    for index, (title, image, cmap) in enumerate(panels):
        axis = figure.add_subplot(3, 4, index + 1)
        axis.imshow(image, cmap=cmap)
        axis.set_title(title, fontsize=10)
        axis.axis("off")
    axis = figure.add_subplot(3, 4, 10)
    axis.imshow(view.saliency, cmap="inferno")
    axis.scatter(view.pixels[:, 1], view.pixels[:, 0], s=40, facecolors="none", edgecolors="lime")
    axis.set_title(f"saliency (eq. 1), {len(view.pixels)} NMS pixels", fontsize=10)
    axis.axis("off")
    axis = figure.add_subplot(3, 4, (11, 12), projection="3d")
    vertices = obj.mesh.vertices[:: max(1, len(obj.mesh.vertices) // 3000)]
    axis.scatter(*vertices.T, s=1, c="lightgrey", alpha=0.4)
    points = plan.interest.points
    shown = axis.scatter(*points.T, s=60, c=plan.interest.saliency, cmap="coolwarm", vmin=0, vmax=1)
    for rank, point in enumerate(points):
        axis.text(*point, str(rank), fontsize=8)
    eyes, forward = plan.viewpoint_poses[:, :3, 3], plan.viewpoint_poses[:, :3, 2]
    length = 0.3 * float(np.linalg.norm(eyes, axis=1).mean())
    axis.quiver(*eyes.T, *forward.T, length=length, color="green")
    for rank, (eye, score) in enumerate(zip(eyes, plan.viewpoint_scores, strict=True)):
        axis.text(*eye, f"v{rank}: {int(score)}", fontsize=8, color="green")
    limit = float(np.abs(eyes).max()) if len(eyes) else 0.1
    axis.set_xlim(-limit, limit), axis.set_ylim(-limit, limit), axis.set_zlim(-limit, limit)
    axis.set_box_aspect((1, 1, 1))
    axis.set_title(f"{len(points)} interest points, {len(eyes)} viewpoints (visible points)", fontsize=10)
    figure.colorbar(shown, ax=axis, shrink=0.6, label="saliency")
    figure.suptitle(f"{obj.object_id} ({obj.name}), view {view_index}: timings "
                    + ", ".join(f"{k} {v:.2f} s" for k, v in plan.timings_s.items()))
    figure.tight_layout()
    figure.savefig(path, dpi=80)
    plt.close(figure)


def main(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from vamat_attention.core.planner import AttentionPlanner, Capture, PlannerConfig
    from vamat_sensors.core.renderer import Renderer, RendererConfig

    if not 0 <= args.view < args.exploration_views:
        raise SystemExit(f"--view must be in [0, {args.exploration_views - 1}]")
    obj = load_object(args)
    output = args.output or Path("runs/attention_demo") / f"{obj.object_id}-{time.strftime('%Y%m%d-%H%M%S')}"
    output.mkdir(parents=True, exist_ok=True)
    config = PlannerConfig(exploration_views=args.exploration_views, weights=args.weights)
    with Renderer(RendererConfig(width=args.size, height=args.size)) as renderer, \
            tqdm(total=args.exploration_views, desc="exploration captures") as progress:

        def capture(pose, seed: int) -> Capture:
            shot = renderer.render(obj, pose, seed)
            progress.update()
            return Capture(shot.color_rgb, shot.depth_m, renderer.intrinsics.matrix, shot.camera_pose)

        plan = AttentionPlanner(config).plan("attention", obj.mesh, args.n_views, args.n_points, args.seed,
                                             capture)
    draw(plan, obj, args.view, output / "attention.png")
    settings = {key: str(value) if isinstance(value, Path) else value for key, value in vars(args).items()}
    (output / "config.json").write_text(json.dumps({
        "args": settings, "weights": plan.weights, "timings_s": plan.timings_s,
        "interest_points": plan.interest.points.tolist(), "saliency": plan.interest.saliency.tolist(),
        "viewpoint_positions": plan.viewpoint_poses[:, :3, 3].tolist(),
        "viewpoint_scores": plan.viewpoint_scores.tolist()}, indent=2))
    print(f"wrote {output / 'attention.png'}")


if __name__ == "__main__":
    bootstrap.enter()
    main(get_args_parser().parse_args())
