"""Modal analysis per study63 object (target: median < 3 s) and one strike synthesis (< 20 ms).

Default node settings (resolution 24, at most 12000 DOFs, 40 modes). The modal figure is split
into voxelisation + assembly and the shift-invert eigen-solve (the ratio says where the time
goes); the strike is compared with a bare ``np.sin`` of the clip's length, the least any
synthesis of 88200 samples costs. Figures are printed (``scripts/run_tests.py --benchmarks``).
"""

import statistics
import time

import numpy as np
import pytest
import trimesh
from timing import best_of_ms

from vamat_sensors.core import hex_fem, modal_analysis, voxel_grid
from vamat_sensors.core.impact_sound import StrikeConfig, synthesize_strike
from vamat_sensors.core.object_library import load_object_set

OBJECT_STRIDE = 7  # every 7th of the 63 objects: all categories
RESOLUTION, MAX_DOFS, N_MODES = 24, 12000, 40
REPEATS = 5


@pytest.mark.benchmark
def test_modal_analysis_per_object_and_one_strike() -> None:
    objects = list(load_object_set("study63").values())[::OBJECT_STRIDE]
    config = StrikeConfig()
    total_s, setup_s, dofs, strike_ms, sine_ms = [], [], [], [], []
    for index, obj in enumerate(objects):
        start = time.perf_counter()
        model = modal_analysis.compute_modes(obj.mesh, obj.physical, RESOLUTION, N_MODES, max_dofs=MAX_DOFS)
        total_s.append(time.perf_counter() - start)
        start = time.perf_counter()  # the part before the eigen-solve, on the grid actually used
        grid = voxel_grid.voxelize(obj.mesh, model.grid.resolution)
        _, voxel_nodes = hex_fem.element_nodes(grid.voxel_ijk)
        hex_fem.assemble(voxel_nodes, int(voxel_nodes.max()) + 1,
                         hex_fem.element_stiffness(grid.pitch_m, 1e9, 0.3), grid.solid_fraction)
        setup_s.append(time.perf_counter() - start)
        dofs.append(3 * len(model.node_ijk))
        points, faces = trimesh.sample.sample_surface(obj.mesh, 1, seed=index)
        strike_ms.append(best_of_ms(lambda m=model, o=obj, p=points[0], d=-obj.mesh.face_normals[faces[0]]:
                                    synthesize_strike(m, o.physical, p, d, 10.0, config,
                                                      np.random.default_rng(0)), REPEATS))
        samples = np.arange(round(config.duration_s * config.sample_rate_hz), dtype=np.float64)
        sine_ms.append(best_of_ms(lambda s=samples: np.sin(s * 0.1), REPEATS))
    median_s, setup, strike, sine = (statistics.median(values) for values in (total_s, setup_s, strike_ms,
                                                                               sine_ms))
    print(f"\nmodal analysis, {len(objects)} study63 objects at resolution {RESOLUTION} (<= {MAX_DOFS} DOFs, "
          f"median {statistics.median(dofs):.0f} DOFs): median {median_s:.2f} s (max {max(total_s):.2f} s); "
          f"voxels + assembly {setup:.2f} s, so eigen-solve / setup = {(median_s - setup) / setup:.1f}")
    print(f"one strike ({N_MODES} modes, 2 s at 44.1 kHz): median {strike:.2f} ms; baseline np.sin of "
          f"88200 samples {sine:.2f} ms; strike / sine = {strike / sine:.1f}")
    assert strike < 20.0
    assert median_s < 3.0
