"""Procedural household objects at metric scale: vessels of revolution and their handles.

Each generator draws its dimensions from the ranges real objects of its kind have (a mug is
7-10 cm across with a 3-6 mm wall) with the given generator, and returns a watertight mesh
centred on its bounding-box centre, z up. The flat and assembled objects (cutlery, boards,
blocks, toys) live in :mod:`utensil_shapes`; :data:`GENERATORS` names them all.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

from vamat_sensors.core import utensil_shapes
from vamat_sensors.core.shape_parts import (
    Shape,
    attach,
    describe,
    finish,
    loop_handle,
    rod,
    solid_of_revolution,
    uniform,
    vessel,
)

ShapeGenerator = Callable[[np.random.Generator], Shape]


def mug(rng: np.random.Generator) -> Shape:
    """A straight or slightly bellied mug with a loop handle."""
    radius, wide = uniform(rng, 0.036, 0.048)
    height, tall = uniform(rng, 0.08, 0.11)
    wall = rng.uniform(0.003, 0.006)
    belly = radius * rng.uniform(0.98, 1.06)
    shell = vessel(np.array([[0, 0], [radius * 0.92, 0], [radius, 0.01], [belly, height * 0.5],
                             [radius, height]]), wall)
    handle_r = rng.uniform(0.022, 0.03) * height / 0.1
    handle = loop_handle(np.array([radius + 0.4 * handle_r, 0.0, height * 0.52]), handle_r,
                         rng.uniform(0.008, 0.012), scale_z=rng.uniform(1.0, 1.25))
    word = describe(tall, "short", "tall") if abs(tall - 0.5) > abs(wide - 0.5) else describe(
        wide, "slim", "wide")
    return Shape(finish(attach(shell, [handle])), word)


def cup(rng: np.random.Generator) -> Shape:
    """A tumbler: a tapered cup without a handle."""
    top, wide = uniform(rng, 0.035, 0.045)
    base = top * rng.uniform(0.7, 0.88)
    height, tall = uniform(rng, 0.08, 0.13)
    shell = vessel(np.array([[0, 0], [base, 0], [base + 0.3 * (top - base), height * 0.3],
                             [top, height]]), rng.uniform(0.002, 0.004))
    return Shape(finish(shell.mesh), describe(tall, "short", "tall"))


def bowl(rng: np.random.Generator) -> Shape:
    """A bowl on a foot ring, its wall curving up like a quarter ellipse."""
    rim, wide = uniform(rng, 0.06, 0.11)
    depth = rim * rng.uniform(0.45, 0.8)
    foot = rim * rng.uniform(0.35, 0.5)
    angles = np.linspace(0.0, np.pi / 2, 6)
    side = np.stack([foot + (rim - foot) * np.sin(angles), depth * (1 - np.cos(angles))], axis=1)
    shell = vessel(np.vstack([[[0, 0]], side]), rng.uniform(0.003, 0.006))
    return Shape(finish(shell.mesh), describe(wide, "small", "large"))


def plate(rng: np.random.Generator) -> Shape:
    """A plate: a flat well and a low rim."""
    rim, wide = uniform(rng, 0.09, 0.14)
    height = rng.uniform(0.015, 0.03)
    well = rim * rng.uniform(0.55, 0.7)
    shell = vessel(np.array([[0, 0], [well, 0], [well + 0.3 * (rim - well), height * 0.6],
                             [rim, height]]), rng.uniform(0.003, 0.005))
    return Shape(finish(shell.mesh), describe(wide, "side", "dinner"))


def vase(rng: np.random.Generator) -> Shape:
    """A vase: base, belly, neck and a flared lip."""
    height, tall = uniform(rng, 0.15, 0.3)
    base = rng.uniform(0.03, 0.05)
    belly = base * rng.uniform(1.2, 1.7)
    neck = rng.uniform(0.018, 0.03)
    lip = neck * rng.uniform(1.1, 1.5)
    belly_at = rng.uniform(0.25, 0.5)
    shell = vessel(np.array([[0, 0], [base, 0], [belly, height * belly_at], [neck, height * 0.82],
                             [lip, height]]), rng.uniform(0.003, 0.006))
    return Shape(finish(shell.mesh), describe(tall, "squat", "tall"))


def bottle(rng: np.random.Generator) -> Shape:
    """A bottle with a shoulder, a neck and a screw cap that closes it."""
    height, tall = uniform(rng, 0.15, 0.27)
    radius = rng.uniform(0.03, 0.045)
    neck = rng.uniform(0.01, 0.016)
    shoulder = rng.uniform(0.55, 0.7)
    shell = vessel(np.array([[0, 0], [radius, 0], [radius, height * shoulder],
                             [neck, height * 0.88], [neck, height]]), rng.uniform(0.0015, 0.003))
    cap_h = rng.uniform(0.015, 0.025)
    cap = trimesh.creation.cylinder(neck + 0.002, cap_h, sections=32)
    cap.apply_translation([0.0, 0.0, height + cap_h / 2 - 0.01])
    return Shape(finish(shell.mesh.union(cap)), describe(tall, "short", "tall"))


def jar(rng: np.random.Generator) -> Shape:
    """A jar with a shoulder, a wide neck and a lid with a knob."""
    radius, wide = uniform(rng, 0.04, 0.07)
    height = rng.uniform(0.08, 0.16)
    neck = radius * rng.uniform(0.75, 0.9)
    shell = vessel(np.array([[0, 0], [radius, 0], [radius, height * 0.8], [neck, height * 0.92],
                             [neck, height]]), rng.uniform(0.003, 0.005))
    lid_h = rng.uniform(0.008, 0.014)
    lid = solid_of_revolution(np.array([[0, 0], [neck + 0.003, 0], [neck + 0.003, lid_h],
                                        [0.012, lid_h], [0.012, lid_h + 0.012], [0, lid_h + 0.014]]), 1)
    lid.apply_translation([0.0, 0.0, height - 0.004])
    return Shape(finish(shell.mesh.union(lid)), describe(wide, "narrow", "wide"))


def pot(rng: np.random.Generator) -> Shape:
    """A cooking pot with two loop handles below the rim."""
    radius, wide = uniform(rng, 0.08, 0.115)
    height = rng.uniform(0.09, 0.15)
    shell = vessel(np.array([[0, 0], [radius * 0.95, 0], [radius, 0.012], [radius, height]]),
                   rng.uniform(0.003, 0.006))
    handle_r = rng.uniform(0.014, 0.02)
    thickness = rng.uniform(0.008, 0.012)
    handles = [loop_handle(np.array([side * (radius + 0.3 * handle_r), 0.0, height * 0.82]), handle_r,
                           thickness, scale_z=0.7) for side in (1.0, -1.0)]
    return Shape(finish(attach(shell, handles)), describe(wide, "small", "large"))


def pan(rng: np.random.Generator) -> Shape:
    """A frying pan: a shallow sloped vessel and a long straight handle."""
    radius, wide = uniform(rng, 0.08, 0.11)
    height = rng.uniform(0.035, 0.06)
    floor = radius * rng.uniform(0.78, 0.88)
    shell = vessel(np.array([[0, 0], [floor, 0], [floor + 0.2 * (radius - floor), height * 0.25],
                             [radius, height]]), rng.uniform(0.0025, 0.005))
    length = rng.uniform(0.09, 0.13)
    tilt = np.deg2rad(rng.uniform(8.0, 20.0))
    start = np.array([radius - 0.01, 0.0, height * 0.75])
    end = start + length * np.array([np.cos(tilt), 0.0, np.sin(tilt)])
    handle = rod(start, end, rng.uniform(0.008, 0.011))
    return Shape(finish(attach(shell, [handle])), describe(wide, "small", "large"))


def rolling_pin(rng: np.random.Generator) -> Shape:
    """A rolling pin lying along x: a barrel with a handle at each end."""
    barrel, long = uniform(rng, 0.18, 0.23)
    radius = rng.uniform(0.024, 0.032)
    grip_r = rng.uniform(0.011, 0.015)
    grip = rng.uniform(0.04, 0.05)
    z = np.cumsum([0.0, grip * 0.9, grip * 0.1, barrel, grip * 0.1, grip * 0.9])
    outline = np.array([[0, z[0]], [grip_r, z[0]], [grip_r, z[1]], [radius, z[2]], [radius, z[3]],
                        [grip_r, z[4]], [grip_r, z[5]], [0, z[5]]])
    mesh = solid_of_revolution(outline, 1)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0]))
    return Shape(finish(mesh), describe(long, "short", "long"))


def figurine(rng: np.random.Generator) -> Shape:
    """A turned figurine: round base, waisted body, shoulders and a spherical head."""
    height, tall = uniform(rng, 0.08, 0.16)
    base = rng.uniform(0.02, 0.035)
    waist = base * rng.uniform(0.4, 0.6)
    shoulders = base * rng.uniform(0.6, 0.9)
    body_h = height * 0.75
    outline = np.array([[0, 0], [base, 0], [base, height * 0.06], [waist, body_h * 0.45],
                        [shoulders, body_h * 0.85], [waist * 0.6, body_h], [0, body_h]])
    head_r = shoulders * rng.uniform(0.7, 0.9)
    head = trimesh.creation.icosphere(subdivisions=3, radius=head_r)
    head.apply_translation([0.0, 0.0, body_h + head_r * 0.8])
    return Shape(finish(solid_of_revolution(outline).union(head)), describe(tall, "small", "tall"))


#: Every household category, by name.
GENERATORS: dict[str, ShapeGenerator] = {
    "mug": mug,
    "cup": cup,
    "bowl": bowl,
    "plate": plate,
    "vase": vase,
    "bottle": bottle,
    "jar": jar,
    "pot": pot,
    "pan": pan,
    "rolling_pin": rolling_pin,
    "figurine": figurine,
    **utensil_shapes.GENERATORS,
}


def generate_shape(category: str, rng: np.random.Generator) -> Shape:
    """Generate one object of a category; unknown categories raise KeyError naming the known ones."""
    try:
        generator = GENERATORS[category]
    except KeyError:
        raise KeyError(f"unknown category {category!r}; known: {sorted(GENERATORS)}") from None
    return generator(rng)
