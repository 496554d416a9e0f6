"""Seeded generation of a set of household objects with per-material category priors.

A generated set is described by a prefix, one seed and the number of objects per material. Its
plan (which object is which material and category) is fixed by the seed; every object then
draws its shape, physics, appearance and surface from its own seed ``(set seed, index)``, so
one object never depends on how another was generated. Meshes are cached on disk, keyed by
:data:`GENERATOR_VERSION`, category and seed; bump the version whenever a shape changes.
"""

from __future__ import annotations

import hashlib
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from vamat_sensors.core.household_shapes import GENERATORS, generate_shape
from vamat_sensors.core.materials import draw_material_model
from vamat_sensors.core.scene_object import MATERIALS, SceneObject
from vamat_sensors.core.shape_parts import Shape, ShapeError

LOG = logging.getLogger(__name__)

#: Version of the shape generators; part of every mesh cache key.
GENERATOR_VERSION = 1

#: How likely each household category is for a material (relative weights), from what such
#: objects are usually made of: steel pans and cutlery, wooden bowls and boards, ceramic mugs
#: and vases, polycarbonate bottles and boxes, plastic toys and containers, cast-iron pans and
#: pots. Categories are shared between materials so that shape alone does not tell.
CATEGORY_PRIORS: dict[str, dict[str, float]] = {
    "ceramic": {"mug": 3, "vase": 3, "bowl": 2, "plate": 2, "cup": 1.5, "jar": 1.5, "pot": 1,
                "figurine": 1},
    "plastic": {"toy_car": 2, "brick": 2, "figurine": 1.5, "box": 2, "cup": 1.5, "bottle": 1,
                "bowl": 1, "spoon": 1, "mug": 1},
    "polycarbonate": {"bottle": 4, "box": 3, "cup": 2, "jar": 1, "bowl": 1, "mug": 1},
    "steel": {"pan": 2.5, "pot": 2, "spoon": 2, "fork": 2, "bowl": 1, "mug": 1, "bottle": 1,
              "spatula": 0.5},
    "wood": {"bowl": 2, "board": 3, "block": 2, "spoon": 1, "spatula": 1, "rolling_pin": 1,
             "figurine": 1, "plate": 1, "box": 1},
    "iron": {"pan": 3, "pot": 2.5, "dumbbell": 1, "plate": 0.5},
}

#: Stream number of the shape within an object's seed entropy (materials use 1-3).
SHAPE_STREAM = 0
#: Draws of a shape before its object is given up.
SHAPE_ATTEMPTS = 5


@dataclass(frozen=True)
class GeneratedSetSpec:
    """What defines a generated object set."""

    prefix: str  # object ids are f"{prefix}_{index:03d}" (more digits from 1,000 objects on)
    seed: int  # the one seed of the set
    counts: dict[str, int]  # number of objects per material
    texture_size: int = 128  # side of the texture images, pixels

    def validate(self) -> None:
        unknown = sorted(set(self.counts) - set(MATERIALS))
        if unknown:
            raise ValueError(f"unknown materials {unknown}; known: {list(MATERIALS)}")
        if any(count < 0 for count in self.counts.values()):
            raise ValueError(f"object counts must not be negative: {self.counts}")
        if not self.prefix:
            raise ValueError("a generated set needs a non-empty id prefix")


def allocate(count: int, weights: dict[str, float]) -> list[str]:
    """Split ``count`` objects over categories in proportion to weights (largest remainder)."""
    names = list(weights)
    share = np.array([weights[name] for name in names], dtype=np.float64)
    exact = count * share / share.sum()
    whole = np.floor(exact).astype(int)
    order = np.argsort(-(exact - whole), kind="stable")
    whole[order[: count - int(whole.sum())]] += 1
    return [name for name, n in zip(names, whole, strict=True) for _ in range(int(n))]


def counts_in_shares(size: int, shares: dict[str, int]) -> dict[str, int]:
    """Split ``size`` objects over materials in the proportions of ``shares`` (largest remainder).

    How a pool of any size keeps the material shares of a reference set such as study63.
    """
    if size < 0:
        raise ValueError(f"a set's size must not be negative, got {size}")
    if not any(shares.values()):
        raise ValueError(f"material shares must not all be zero: {shares}")
    drawn = allocate(size, {material: float(n) for material, n in shares.items()})
    return {material: drawn.count(material) for material in shares}


def object_id(prefix: str, index: int, size: int) -> str:
    """Return the id of object ``index`` of a set of ``size``: zero-padded to at least 3 digits."""
    return f"{prefix}_{index:0{max(3, len(str(size - 1)))}d}"


def plan_set(spec: GeneratedSetSpec) -> list[tuple[str, str]]:
    """Return the (material, category) of every object, in id order, shuffled by the set seed."""
    plan = [(material, category) for material in MATERIALS
            for category in allocate(spec.counts.get(material, 0), CATEGORY_PRIORS[material])]
    order = np.random.default_rng(np.random.SeedSequence([spec.seed])).permutation(len(plan))
    return [plan[i] for i in order]


def default_cache_dir() -> Path:
    """Return ``$VAMAT_CACHE_DIR`` or ``~/.cache/vamat``."""
    return Path(os.environ.get("VAMAT_CACHE_DIR", Path.home() / ".cache" / "vamat"))


class MeshCache:
    """Generated meshes on disk as .npz files, keyed by generator version, category and seed."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory) / "meshes"

    def path(self, category: str, entropy: tuple[int, ...]) -> Path:
        key = hashlib.sha256(repr((GENERATOR_VERSION, category, entropy)).encode()).hexdigest()[:24]
        return self.directory / f"{category}_{key}.npz"

    def get(self, category: str, entropy: tuple[int, ...]) -> Shape | None:
        path = self.path(category, entropy)
        if not path.exists():
            return None
        try:
            with np.load(path) as data:
                mesh = trimesh.Trimesh(vertices=data["vertices"], faces=data["faces"], process=False)
                return Shape(mesh, str(data["descriptor"]))
        except (OSError, ValueError, KeyError) as error:
            LOG.warning("ignoring unreadable cached mesh %s: %s", path, error)
            return None

    def put(self, category: str, entropy: tuple[int, ...], shape: Shape) -> None:
        path = self.path(category, entropy)
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(partial, vertices=shape.mesh.vertices, faces=shape.mesh.faces,
                 descriptor=np.array(shape.descriptor))
        partial.replace(path)  # atomic: concurrent nodes never read a half-written file


def draw_shape(category: str, entropy: tuple[int, ...]) -> Shape:
    """Draw an object's shape; a draw the mesh booleans cannot close is redrawn from the next stream.

    About one draw in a thousand fails (a fork's tines that touch); the redraw keeps the set's
    plan and every other object as they are. The first draw uses ``(*entropy, SHAPE_STREAM)``.
    """
    for attempt in range(SHAPE_ATTEMPTS):
        stream = [*entropy, SHAPE_STREAM] + ([attempt] if attempt else [])
        try:
            return generate_shape(category, np.random.default_rng(np.random.SeedSequence(stream)))
        except ShapeError as error:
            LOG.debug("redrawing the %s of %s: %s", category, entropy, error)
    raise ShapeError(f"no closed {category} in {SHAPE_ATTEMPTS} draws from {entropy}")


def generate_object(object_id: str, name_index: int, material: str, category: str,
                    entropy: tuple[int, ...], texture_size: int = 128,
                    cache: MeshCache | None = None) -> SceneObject:
    """Generate one object from its own seed entropy (e.g. ``(set_seed, index)``)."""
    if category not in GENERATORS:
        raise KeyError(f"unknown category {category!r}; known: {sorted(GENERATORS)}")
    shape = cache.get(category, entropy) if cache else None
    if shape is None:
        shape = draw_shape(category, entropy)
        if cache:
            cache.put(category, entropy, shape)
    physical, appearance, surface = draw_material_model(material, entropy, texture_size)
    return SceneObject(
        object_id=object_id,
        name=f"{shape.descriptor} {category.replace('_', ' ')} {name_index}",
        category=category,
        material=material,
        mesh=shape.mesh,
        physical=physical,
        appearance=appearance,
        surface=surface,
    )


def generate_set(spec: GeneratedSetSpec, cache: MeshCache | None = None) -> dict[str, SceneObject]:
    """Generate every object of a set, keyed by id in id order."""
    spec.validate()
    plan = plan_set(spec)
    objects = {}
    for index, (material, category) in enumerate(plan):
        key = object_id(spec.prefix, index, len(plan))
        objects[key] = generate_object(key, index, material, category, (spec.seed, index),
                                       spec.texture_size, cache)
    return objects
