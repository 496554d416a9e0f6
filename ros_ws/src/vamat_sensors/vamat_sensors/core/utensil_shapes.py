"""Procedural flat and assembled household objects: cutlery, boards, boxes, blocks and toys.

Flat objects are shapely outlines extruded to their real thickness (a fork is one 2 mm plate);
assembled ones are boolean unions of boxes, cylinders and ellipsoids. Dimensions are drawn from
the ranges of real objects with the given generator; meshes come back centred, z up.
"""

from __future__ import annotations

import numpy as np
import shapely.affinity
import shapely.geometry
import shapely.ops
import trimesh

from vamat_sensors.core.shape_parts import (
    Shape,
    describe,
    extrude,
    finish,
    open_box,
    rod,
    rounded_rectangle,
    uniform,
)


def _tapered_handle(length_m: float, root_w_m: float, end_w_m: float) -> shapely.geometry.Polygon:
    """Outline of a handle along +x from the origin, narrow at the root, rounded at the end."""
    body = shapely.geometry.Polygon([(0, -root_w_m / 2), (length_m, -end_w_m / 2),
                                     (length_m, end_w_m / 2), (0, root_w_m / 2)])
    return body.union(shapely.geometry.Point(length_m, 0).buffer(end_w_m / 2, quad_segs=8))


def spoon(rng: np.random.Generator) -> Shape:
    """A spoon: a shallow ellipsoidal bowl and a flat handle rising from its rim."""
    length, long = uniform(rng, 0.14, 0.2)
    bowl_l = length * rng.uniform(0.28, 0.34)
    bowl_w = bowl_l * rng.uniform(0.6, 0.75)
    depth = rng.uniform(0.007, 0.012)
    thickness = rng.uniform(0.0015, 0.0025)
    outside = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    outside.apply_scale([bowl_l / 2, bowl_w / 2, depth])
    inside = outside.copy()
    inside.apply_translation([0.0, 0.0, thickness * 2.5])
    handle = extrude(_tapered_handle(length - bowl_l * 0.75, 0.006, rng.uniform(0.011, 0.016)),
                     thickness)
    handle.apply_transform(trimesh.transformations.rotation_matrix(-np.deg2rad(8.0), [0.0, 1.0, 0.0]))
    handle.apply_translation([bowl_l * 0.25, 0.0, -depth * 0.3])
    # the handle's root is sunk into the bowl and hollowed with it, so it merges with the wall
    mesh = trimesh.boolean.union([outside, handle]).difference(inside)
    return Shape(finish(mesh), describe(long, "tea", "table"))


def fork(rng: np.random.Generator) -> Shape:
    """A fork cut from one plate: handle, head and three or four tines."""
    length, long = uniform(rng, 0.15, 0.2)
    head_l = length * rng.uniform(0.3, 0.36)
    head_w = rng.uniform(0.018, 0.026)
    n_tines = int(rng.integers(3, 5))
    gap = head_w / (2 * n_tines - 1)
    head = shapely.geometry.box(0, -head_w / 2, head_l * 0.35, head_w / 2)
    tines = [shapely.geometry.box(head_l * 0.3, -head_w / 2 + 2 * i * gap, head_l,
                                  -head_w / 2 + (2 * i + 1) * gap) for i in range(n_tines)]
    handle = shapely.affinity.scale(_tapered_handle(length - head_l, 0.006, rng.uniform(0.01, 0.014)),
                                    xfact=-1.0, origin=(0, 0))
    outline = shapely.ops.unary_union([head, *tines, handle.buffer(0.0005)])
    return Shape(finish(extrude(outline, rng.uniform(0.0018, 0.0028))), describe(long, "dessert", "table"))


def spatula(rng: np.random.Generator) -> Shape:
    """A flat turning spatula: a rounded blade on a long handle."""
    length, long = uniform(rng, 0.25, 0.31)
    blade_l = length * rng.uniform(0.28, 0.34)
    blade_w = rng.uniform(0.05, 0.07)
    blade = rounded_rectangle(blade_l, blade_w, 0.01)
    handle = shapely.affinity.translate(_tapered_handle(length - blade_l, 0.014, 0.022),
                                        xoff=blade_l / 2 - 0.005)
    outline = shapely.ops.unary_union([blade, handle])
    return Shape(finish(extrude(outline, rng.uniform(0.005, 0.008))), describe(long, "short", "long"))


def board(rng: np.random.Generator) -> Shape:
    """A cutting board with rounded corners and a hanging hole near one end."""
    length, large = uniform(rng, 0.2, 0.33)
    width = length * rng.uniform(0.55, 0.75)
    outline = rounded_rectangle(length, width, rng.uniform(0.008, 0.025))
    hole = shapely.geometry.Point(length / 2 - 0.025, 0.0).buffer(rng.uniform(0.006, 0.01), quad_segs=8)
    thickness = rng.uniform(0.015, 0.025)
    return Shape(finish(extrude(outline.difference(hole), thickness)), describe(large, "small", "large"))


def box(rng: np.random.Generator) -> Shape:
    """An open storage box or food container with rounded corners."""
    length, large = uniform(rng, 0.1, 0.24)
    width = length * rng.uniform(0.55, 0.85)
    height = rng.uniform(0.05, 0.12)
    outline = rounded_rectangle(length, width, rng.uniform(0.008, 0.02))
    wall = rng.uniform(0.002, 0.004)
    return Shape(finish(open_box(outline, height, wall, wall * 1.2)), describe(large, "small", "large"))


def block(rng: np.random.Generator) -> Shape:
    """A chamfered building block (cube or short bar)."""
    side, large = uniform(rng, 0.03, 0.07)
    length = side * float(rng.choice([1.0, 1.0, 2.0]))
    chamfer = side * rng.uniform(0.04, 0.1)
    outline = shapely.geometry.box(-length / 2, -side / 2, length / 2, side / 2)
    outline = outline.buffer(-chamfer, join_style="mitre").buffer(chamfer, join_style="bevel")
    return Shape(finish(extrude(outline, side)), "long" if length > side else describe(large, "small", "big"))


def brick(rng: np.random.Generator) -> Shape:
    """A toy construction brick with a grid of studs on top."""
    pitch, large = uniform(rng, 0.01, 0.016)
    columns = int(rng.integers(2, 5))
    rows = int(rng.integers(1, 3))
    height = pitch * 1.2
    body = trimesh.creation.box([columns * pitch, rows * pitch, height])
    studs = []
    for i in range(columns):
        for j in range(rows):
            stud = trimesh.creation.cylinder(pitch * 0.3, pitch * 0.25, sections=20)
            stud.apply_translation([(i - (columns - 1) / 2) * pitch, (j - (rows - 1) / 2) * pitch,
                                    height / 2 + pitch * 0.1])
            studs.append(stud)
    return Shape(finish(trimesh.boolean.union([body, *studs])), describe(large, "small", "large"))


def toy_car(rng: np.random.Generator) -> Shape:
    """A toy car: body, cabin and four wheels."""
    length, large = uniform(rng, 0.08, 0.16)
    width = length * rng.uniform(0.4, 0.5)
    wheel_r = length * rng.uniform(0.1, 0.13)
    body_h = length * rng.uniform(0.16, 0.22)
    body = trimesh.creation.box([length, width, body_h])
    body.apply_translation([0.0, 0.0, wheel_r + body_h / 2 - wheel_r * 0.3])
    cabin_l = length * rng.uniform(0.4, 0.55)
    cabin = trimesh.creation.box([cabin_l, width * 0.85, body_h * 0.8])
    cabin.apply_translation([-length * 0.05, 0.0, wheel_r + body_h * 1.3 - wheel_r * 0.3])
    wheels = [rod(np.array([x, -width / 2 - 0.004, wheel_r]), np.array([x, width / 2 + 0.004, wheel_r]),
                  wheel_r) for x in (-length * 0.32, length * 0.32)]
    return Shape(finish(trimesh.boolean.union([body, cabin, *wheels])), describe(large, "small", "big"))


def dumbbell(rng: np.random.Generator) -> Shape:
    """A hand dumbbell lying along x: a bar with a weight disc at each end."""
    bar, long = uniform(rng, 0.14, 0.2)
    bar_r = rng.uniform(0.012, 0.016)
    disc_r = rng.uniform(0.035, 0.055)
    disc_t = rng.uniform(0.025, 0.04)
    parts = [rod(np.array([-bar / 2, 0, 0]), np.array([bar / 2, 0, 0]), bar_r)]
    for side in (1.0, -1.0):
        inner = side * (bar / 2 - disc_t)
        disc = trimesh.creation.cylinder(disc_r, sections=32,
                                         segment=np.array([[inner, 0, 0], [side * bar / 2, 0, 0]]))
        parts.append(disc)
    return Shape(finish(trimesh.boolean.union(parts)), describe(long, "short", "long"))


#: The categories of this module, by name.
GENERATORS = {
    "spoon": spoon,
    "fork": fork,
    "spatula": spatula,
    "board": board,
    "box": box,
    "block": block,
    "brick": brick,
    "toy_car": toy_car,
    "dumbbell": dumbbell,
}
