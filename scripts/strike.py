#!/usr/bin/env python3
"""Strike an object of a set at surface points and write the sounds as WAV files, to listen to.

    python3 scripts/strike.py                                        # study63_003, 5 points
    python3 scripts/strike.py --object study63_018 --points 8 --force-n 40
    python3 scripts/strike.py --object study63_000 --resolution 32 --output runs/strike/cup32

Uses the impact_audio node's simulator with the same defaults: the object's modes (cached on
disk, like the node's), then one clip per point, struck along the inward surface normal. The run
folder gets ``strike_NN.wav`` (44.1 kHz float32), ``modes.csv`` (frequency, damping of every
mode) and ``config.json`` (arguments, points, contact durations).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import bootstrap


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object-set", default="study63",
                        help="object set name or manifest path (default: %(default)s)")
    parser.add_argument("--object", default="study63_003", help="object id in the set (default: %(default)s)")
    parser.add_argument("--points", type=int, default=5,
                        help="surface points to strike, drawn uniformly by area (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seeds the points and the microphone noise (default: %(default)s)")
    parser.add_argument("--force-n", type=float, default=10.0,
                        help="peak strike force, N (default: %(default)s)")
    parser.add_argument("--resolution", type=int, default=24,
                        help="voxels along the longest extent (default: %(default)s)")
    parser.add_argument("--max-dofs", type=int, default=12000,
                        help="coarsen bulky objects to this many DOFs, 0 for never (default: %(default)s)")
    parser.add_argument("--n-modes", type=int, default=40,
                        help="elastic modes to compute (default: %(default)s)")
    parser.add_argument("--duration-s", type=float, default=2.0, help="clip length, s (default: %(default)s)")
    parser.add_argument("--snr-db", type=float, default=40.0,
                        help="signal over microphone noise, dB (default: %(default)s)")
    parser.add_argument("--cache-dir", type=Path, default=None,
                        help="modal cache (default: $VAMAT_CACHE_DIR/modal or ~/.cache/vamat/modal)")
    parser.add_argument("--output", type=Path, default=None,
                        help="run folder (default: runs/strike/<object>-<time>)")
    return parser


def main(args: argparse.Namespace) -> None:
    import numpy as np
    import trimesh
    from scipy.io import wavfile
    from tqdm import tqdm

    from vamat_sensors.core.impact_sound import StrikeConfig, synthesize_strike
    from vamat_sensors.core.modal_analysis import ModalCache
    from vamat_sensors.core.object_library import load_object_set

    if args.points < 1 or args.force_n <= 0:
        raise SystemExit("--points must be at least 1 and --force-n positive")
    objects = load_object_set(args.object_set)
    if args.object not in objects:
        raise SystemExit(f"unknown object {args.object!r}; known: {', '.join(sorted(objects))}")
    obj = objects[args.object]
    output = args.output or Path("runs/strike") / f"{obj.object_id}-{time.strftime('%Y%m%d-%H%M%S')}"
    output.mkdir(parents=True, exist_ok=True)

    started = time.perf_counter()
    model = ModalCache(args.cache_dir).modes(obj.mesh, obj.physical, args.resolution, args.n_modes,
                                             max_dofs=args.max_dofs)
    analysis_s = time.perf_counter() - started
    print(f"{obj.object_id} ({obj.name}, {obj.material}): {model.n_modes} audible modes "
          f"in {analysis_s:.1f} s")
    rows = ["mode,frequency_hz,damping_1_s"]
    for index, (frequency, damping) in enumerate(zip(model.frequencies_hz, model.damping_1_s, strict=True)):
        rows.append(f"{index},{frequency:.2f},{damping:.3f}")
        print(f"  mode {index:2d}: {frequency:8.1f} Hz, decay {damping:8.2f} 1/s")
    (output / "modes.csv").write_text("\n".join(rows) + "\n")

    config = StrikeConfig(duration_s=args.duration_s, snr_db=args.snr_db).validate()
    rng = np.random.default_rng(args.seed)
    points, faces = trimesh.sample.sample_surface(obj.mesh, args.points, seed=args.seed)
    strikes = []
    for index, (point, face) in enumerate(tqdm(list(zip(points, faces, strict=True)), desc="strikes")):
        direction = -obj.mesh.face_normals[face]
        strike = synthesize_strike(model, obj.physical, point, direction, args.force_n, config, rng)
        wavfile.write(output / f"strike_{index:02d}.wav", config.sample_rate_hz, strike.samples)
        strikes.append({"wav": f"strike_{index:02d}.wav", "point_m": point.tolist(),
                        "direction": direction.tolist(), "contact_duration_s": strike.contact_duration_s})
    settings = {key: str(value) if isinstance(value, Path) else value for key, value in vars(args).items()}
    (output / "config.json").write_text(json.dumps({
        "args": settings, "object": {"id": obj.object_id, "name": obj.name, "material": obj.material},
        "analysis_s": analysis_s, "resolution": model.grid.resolution,
        "voxels": len(model.grid.voxel_ijk), "pitch_m": model.grid.pitch_m,
        "strikes": strikes}, indent=2))
    print(f"wrote {len(strikes)} clips to {output}")


if __name__ == "__main__":
    bootstrap.enter()
    main(get_args_parser().parse_args())
