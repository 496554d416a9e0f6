#!/usr/bin/env python3
"""Write a contact sheet of an object set (every object from a few views), or of the surface finishes.

    python3 scripts/gallery.py                                  # study63, 3 views each
    python3 scripts/gallery.py --object-set my_set.yaml --views 4 --output runs/my_gallery
    python3 scripts/gallery.py --touch                          # every finish, as the DIGIT feels it
    python3 scripts/gallery.py --touch --tactile-size 240x320   # at the DIGIT's QVGA stream

Each object is rendered by the camera's own renderer (PyBullet TinyRenderer), framed so its
bounding sphere fills the view, lit from a seeded random direction, and labelled with its id,
category and material: a quick look at whether the simulated world looks right.

``--touch`` draws one surface of each finish of the material table and presses the tactile
sensor (its defaults: gel, optics, DIGIT noise) onto a flat face and onto a cylinder of 3 cm
radius at three forces: one row per finish, labelled with its RMS height and wavelength; it
prints, and writes to finishes.csv, how strongly each press shows the relief against the noise.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import bootstrap

if TYPE_CHECKING:  # the environment (numpy, vamat) exists only after bootstrap.enter()
    import numpy as np
    from tqdm import tqdm

    from vamat_sensors.core.renderer import Renderer
    from vamat_sensors.core.scene_object import SceneObject
    from vamat_sensors.core.tactile import TactileSensor

#: Rows of label text under each object's views, and their height in pixels.
LABEL_HEIGHT_PX = 34
#: Elevations of the successive views above the object's equator, degrees.
ELEVATIONS_DEG = (30.0, 12.0, 60.0, -20.0)
#: Width of the label column of the finish sheet, pixels.
FINISH_LABEL_WIDTH_PX = 150


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object-set", default="study63",
                        help="object set name or manifest path (default: %(default)s)")
    parser.add_argument("--views", type=int, default=3, help="views per object (default: %(default)s)")
    parser.add_argument("--view-size", type=int, default=160,
                        help="side of each rendered view, pixels (default: %(default)s)")
    parser.add_argument("--columns", type=int, default=4,
                        help="objects per row of the sheet (default: %(default)s)")
    parser.add_argument("--vertical-fov-deg", type=float, default=45.0,
                        help="camera vertical field of view, degrees (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the lighting (default: %(default)s)")
    parser.add_argument("--output", type=Path, default=None,
                        help="run folder for gallery.png and config.json "
                             "(default: runs/gallery/<object set>-<time>, or runs/gallery/finishes-<time>)")
    touch = parser.add_argument_group("surface finishes (--touch)")
    touch.add_argument("--touch", action="store_true",
                       help="write the sheet of surface finishes felt by the tactile sensor instead")
    touch.add_argument("--forces", default="2,8,20", help="pressing forces, N (default: %(default)s)")
    touch.add_argument("--tactile-size", default="120x160",
                       help="tactile image WIDTHxHEIGHT: 120x160 (TACTO's render) or 240x320 (the DIGIT's "
                            "QVGA stream) (default: %(default)s)")
    return parser


def gallery_poses(bounding_radius_m: float, views: int, vertical_fov_deg: float) -> list[np.ndarray]:
    """Return ``views`` optical-frame poses around the object, each framing its bounding sphere."""
    import numpy as np

    from vamat_common.geometry import look_at

    distance = 1.1 * bounding_radius_m / math.sin(math.radians(vertical_fov_deg) / 2.0)
    poses = []
    for index in range(views):
        azimuth = math.radians(30.0 + 360.0 * index / views)
        elevation = math.radians(ELEVATIONS_DEG[index % len(ELEVATIONS_DEG)])
        eye = distance * np.array([math.cos(elevation) * math.cos(azimuth),
                                   math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
        poses.append(look_at(eye))
    return poses


def label(lines: list[str], width: int, height: int = LABEL_HEIGHT_PX) -> np.ndarray:
    """Return a white ``width`` x ``height`` strip with the text lines written on it (RGB)."""
    import cv2
    import numpy as np

    strip = np.full((height, width, 3), 255, np.uint8)
    for row, text in enumerate(lines):
        cv2.putText(strip, text, (4, 13 + 15 * row), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1,
                    cv2.LINE_AA)
    return strip


def object_cell(obj: SceneObject, renderer: Renderer, views: int, seed: int,
                vertical_fov_deg: float) -> np.ndarray:
    """Render one object's views side by side above its label.

    Lighting seeds derive from the sheet's seed and the object id, so an object looks the same
    whichever set or position it is shown in.
    """
    import numpy as np

    seeds = np.random.SeedSequence([seed, *obj.object_id.encode()]).generate_state(views)
    poses = gallery_poses(obj.bounding_radius_m, views, vertical_fov_deg)
    images = [renderer.render(obj, pose, int(view_seed)).color_rgb
              for pose, view_seed in zip(poses, seeds, strict=True)]
    row = np.hstack(images)
    text = [obj.object_id, f"{obj.category} / {obj.material}"]
    return np.vstack([row, label(text, row.shape[1])])


def contact_sheet(objects: list[SceneObject], renderer: Renderer, views: int, columns: int, seed: int,
                  vertical_fov_deg: float, progress: tqdm | None = None) -> np.ndarray:
    """Return the RGB contact sheet of ``objects``, ``columns`` objects per row."""
    import numpy as np

    cells = []
    for obj in objects:
        cells.append(object_cell(obj, renderer, views, seed, vertical_fov_deg))
        if progress is not None:
            progress.update(1)
    blank = np.full_like(cells[0], 255)
    cells += [blank] * (-len(cells) % columns)
    rows = [np.hstack(cells[start:start + columns]) for start in range(0, len(cells), columns)]
    sheet = np.vstack(rows)
    sheet[::cells[0].shape[0], :] = 200  # thin grey rules between rows and objects
    sheet[:, ::cells[0].shape[1]] = 200
    return sheet


def finish_sheet(sensor: TactileSensor, finishes: list[str], forces: list[float], seed: int,
                 progress: tqdm | None = None) -> tuple[np.ndarray, list[dict]]:
    """Return the RGB sheet of surface finishes (a row per finish, flat then curved presses per force).

    And per press how strongly the relief shows: the standard deviation, inside the contact, of
    the image minus the same press without relief (same noise seed, so the noise cancels), in
    levels and as a ratio to the pixel noise.
    """
    import dataclasses

    import numpy as np
    import trimesh

    from vamat_sensors.core.materials import draw_surface

    places = {  # name: (mesh, point, approach direction); the cylinder's axis runs along the image's y
        "flat": (trimesh.creation.box((0.10, 0.08, 0.06)), (0.0, 0.0, 0.03), (0.0, 0.0, -1.0)),
        "curved": (trimesh.creation.cylinder(radius=0.03, height=0.10, sections=96), (0.03, 0.0, 0.0),
                   (-1.0, 0.0, 0.0)),
    }
    gel = sensor.config.gel
    header = [label([""], FINISH_LABEL_WIDTH_PX)] + [
        label([f"{place} {force:g} N"], gel.width_px) for place in places for force in forces]
    rows, visibility = [np.hstack(header)], []
    for finish in finishes:
        rng = np.random.default_rng(np.random.SeedSequence([seed, *finish.encode()]))
        surface = draw_surface(finish, rng)
        tiles = [label([finish, f"RMS {surface.roughness_rms_m * 1e6:.2g} um",
                        f"wavelength {surface.wavelength_m * 1e3:.2g} mm",
                        f"anisotropy {surface.anisotropy:.2f}"], FINISH_LABEL_WIDTH_PX, gel.height_px)]
        plain_surface = dataclasses.replace(surface, roughness_rms_m=0.0)
        for place, (mesh, point, direction) in places.items():
            for force in forces:
                at = (np.array(point), np.array(direction), force, seed)
                reading = sensor.probe(mesh, surface, *at)
                relief = reading.image.astype(np.float32) - sensor.probe(mesh, plain_surface, *at).image
                levels = float(relief[reading.contact_mask].std()) if reading.contact else 0.0
                noise = sensor.config.shading.noise_std
                visibility.append({"finish": finish, "place": place, "force_n": force,
                                   "relief_levels": round(levels, 3),
                                   "relief_to_noise": round(levels / noise, 3) if noise > 0 else None})
                tiles.append(reading.image)
        rows.append(np.hstack(tiles))
        if progress is not None:
            progress.update(1)
    sheet = np.vstack(rows)
    sheet[LABEL_HEIGHT_PX::gel.height_px, :] = 200  # thin grey rules between the rows
    return sheet, visibility


def write_sheet(sheet: np.ndarray, output: Path, args: argparse.Namespace, extra: dict) -> Path:
    """Write gallery.png and the settings it was made with (config.json) into ``output``."""
    import cv2

    output.mkdir(parents=True, exist_ok=True)
    path = output / "gallery.png"
    if not cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR)):
        raise SystemExit(f"gallery.py: could not write {path}")
    settings = {key: str(value) if isinstance(value, Path) else value for key, value in vars(args).items()}
    (output / "config.json").write_text(json.dumps(settings | extra, indent=2) + "\n")
    return path


def touch_main(args: argparse.Namespace, stamp: str) -> None:
    from tqdm import tqdm

    from vamat_sensors.core.gel import GelConfig
    from vamat_sensors.core.materials import SURFACE_FINISHES
    from vamat_sensors.core.tactile import TactileConfig, TactileSensor

    try:
        forces = [float(force) for force in args.forces.split(",")]
        width, height = (int(side) for side in args.tactile_size.lower().split("x"))
        sensor = TactileSensor(TactileConfig(gel=GelConfig(width_px=width, height_px=height)))
    except ValueError as error:
        raise SystemExit(f"gallery.py: --forces takes numbers, --tactile-size WxH: {error}") from None
    if not forces or min(forces) <= 0:
        raise SystemExit("gallery.py: --forces must be positive")
    finishes = list(SURFACE_FINISHES)
    with tqdm(total=len(finishes), desc="finishes", unit="finish") as bar:
        sheet, visibility = finish_sheet(sensor, finishes, forces, args.seed, progress=bar)
    output = args.output or bootstrap.ROOT / "runs" / "gallery" / f"finishes-{width}x{height}-{stamp}"
    path = write_sheet(sheet, output, args, {"finishes": finishes})
    with (output / "finishes.csv").open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(visibility[0]))
        writer.writeheader()
        writer.writerows(visibility)
    print("relief / pixel noise (std inside the contact):")
    for finish in finishes:
        cells = [f"{v['place']} {v['force_n']:g} N {v['relief_to_noise']:.2f}" for v in visibility
                 if v["finish"] == finish]
        print(f"  {finish:<10} " + "  ".join(cells))
    print(f"wrote {path} ({len(finishes)} finishes, {sheet.shape[1]}x{sheet.shape[0]} px) and finishes.csv")


def main(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from vamat_sensors.core.object_library import load_object_set
    from vamat_sensors.core.renderer import Renderer, RendererConfig

    stamp = time.strftime("%Y%m%d-%H%M%S")
    if args.touch:
        touch_main(args, stamp)
        return
    if args.views < 1 or args.columns < 1 or args.view_size < 16:
        raise SystemExit("gallery.py: --views and --columns must be >= 1, --view-size >= 16")
    objects = load_object_set(args.object_set)
    if not objects:
        raise SystemExit(f"gallery.py: object set {args.object_set!r} is empty")
    set_name = Path(str(args.object_set)).stem
    output = args.output or bootstrap.ROOT / "runs" / "gallery" / f"{set_name}-{stamp}"
    config = RendererConfig(width=args.view_size, height=args.view_size,
                            vertical_fov_deg=args.vertical_fov_deg)
    with Renderer(config) as renderer, tqdm(total=len(objects), desc="gallery", unit="object") as bar:
        sheet = contact_sheet(list(objects.values()), renderer, args.views, args.columns, args.seed,
                              args.vertical_fov_deg, progress=bar)
    path = write_sheet(sheet, output, args, {"objects": len(objects)})
    print(f"wrote {path} ({len(objects)} objects, {sheet.shape[1]}x{sheet.shape[0]} px)")


if __name__ == "__main__":
    bootstrap.enter()
    main(get_args_parser().parse_args())
