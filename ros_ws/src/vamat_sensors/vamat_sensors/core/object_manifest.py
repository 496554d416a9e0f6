"""Object sets as YAML manifests: generated objects and external meshes with a material.

A manifest::

    name: kitchen
    seed: 7                       # seeds the appearance and physics of the external objects
    generated: {set: study63}     # include a packaged set, or {prefix: x, seed: 1, counts: {...}},
                                  # or {prefix: x, seed: 1, size: 1000, shares_of: study63}
    objects:
      - mesh: package://pybullet_data/objects/mug.urdf   # OBJ, STL, PLY, GLB or a URDF
        material: ceramic
        scale: 1.0                # or [sx, sy, sz]; applied after a URDF's own mesh scale
        # size_m: 0.12            # or the longest extent in metres, instead of 'scale'
        rotate_deg: [90, 0, 0]    # optional, xyz Euler angles, to make z point up
        category: mug             # optional, default: the file name
        name: red mug             # optional, default: the file name
        id: pybullet_mug          # optional, default: <manifest name>_<file name>

Paths are relative to the manifest; ``package://<name>/...`` resolves ``pybullet_data`` and ROS
packages. A URDF contributes its visual mesh, or its collision mesh if the visual one cannot be
repaired. Every mesh is made one closed, outward solid (mesh_repair: holes, seams, winding,
overlapping or touching pieces; what was done is logged and kept in ``SceneObject.repairs``);
any file that is missing, unreadable, not repairable or of an implausible size raises
:class:`ObjectSetError` naming the file and the reason (for a size, the units it looks drawn in).
"""

from __future__ import annotations

import hashlib
import json
import logging
import xml.etree.ElementTree as ElementTree
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
import yaml

from vamat_sensors.core.materials import draw_material_model
from vamat_sensors.core.mesh_repair import REPAIR_VERSION, MeshRepairError, repair_mesh
from vamat_sensors.core.object_generator import GeneratedSetSpec, MeshCache, counts_in_shares, generate_set
from vamat_sensors.core.scene_object import MATERIALS, SceneObject
from vamat_sensors.core.shape_parts import Shape

LOG = logging.getLogger(__name__)

#: Largest extent an object may have, metres: outside it the scale is most likely wrong.
PLAUSIBLE_SIZE_M = (0.005, 2.0)
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off", ".dae")


class ObjectSetError(ValueError):
    """An object set or one of its meshes cannot be loaded; the message says which and why."""


def resolve_uri(uri: str, base_dir: Path) -> Path:
    """Resolve ``package://name/rel``, absolute or manifest-relative paths to a file path."""
    if uri.startswith("package://"):
        package, _, relative = uri[len("package://"):].partition("/")
        return package_dir(package) / relative
    path = Path(uri).expanduser()
    return path if path.is_absolute() else base_dir / path


def package_dir(package: str) -> Path:
    """Return the directory of ``pybullet_data`` or of a ROS package (via the ament index)."""
    if package == "pybullet_data":
        import pybullet_data

        return Path(pybullet_data.getDataPath())
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError as error:
        raise ObjectSetError(f"cannot resolve package://{package}: ament_index_python missing") from error
    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError as error:
        raise ObjectSetError(f"package://{package}: no such package") from error


def repaired(mesh: trimesh.Trimesh, source: str) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Make a loaded mesh a closed solid (mesh_repair), logging every note; a failure names the file."""
    try:
        mesh, repairs = repair_mesh(mesh)
    except MeshRepairError as error:
        raise ObjectSetError(f"{source}: {error}") from None
    for note in repairs:
        LOG.info("%s: %s", source, note)
    return mesh, repairs


def repaired_file(path: Path, cache: MeshCache | None) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Load and repair a mesh file, or take its repair from the cache (keyed by the file's bytes).

    A repair takes tens of milliseconds per object in every node that loads the set; the cached
    mesh is the repaired one, bit for bit, and the shape's descriptor holds the repair notes.
    """
    if cache is None or not path.is_file() or path.suffix.lower() not in MESH_SUFFIXES:
        return repaired(load_mesh_file(path), str(path))  # load_mesh_file names what is wrong
    try:
        digest = hashlib.sha256(path.read_bytes()).digest()
    except OSError as error:
        raise ObjectSetError(f"{path}: cannot read mesh ({error})") from error
    entropy = (REPAIR_VERSION, *(int.from_bytes(digest[i:i + 8], "big") for i in range(0, 32, 8)))
    cached = cache.get("external", entropy)
    if cached is not None:
        return cached.mesh, tuple(json.loads(cached.descriptor))
    mesh, repairs = repaired(load_mesh_file(path), str(path))
    cache.put("external", entropy, Shape(mesh, json.dumps(repairs)))
    return mesh, repairs


def load_mesh_file(path: Path) -> trimesh.Trimesh:
    """Load a mesh file as one triangle mesh, wrapping every failure in ObjectSetError."""
    if not path.is_file():
        raise ObjectSetError(f"{path}: no such mesh file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ObjectSetError(f"{path}: unsupported mesh format; use one of {MESH_SUFFIXES} or .urdf")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as error:  # trimesh raises many types for broken files
        raise ObjectSetError(f"{path}: cannot read mesh ({type(error).__name__}: {error})") from error
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ObjectSetError(f"{path}: the file holds no triangles")
    return mesh


def urdf_meshes(path: Path) -> list[tuple[Path, np.ndarray]]:
    """Return (file, scale) of a URDF's first link mesh: the visual one first, then collision."""
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as error:
        raise ObjectSetError(f"{path}: not a readable URDF ({error})") from error
    found = []
    for kind in ("visual", "collision"):
        element = root.find(f"./link/{kind}/geometry/mesh")
        if element is not None and element.get("filename"):
            scale = np.array([float(v) for v in element.get("scale", "1 1 1").split()], dtype=np.float64)
            found.append((resolve_uri(element.get("filename"), path.parent), scale))
    if not found:
        raise ObjectSetError(f"{path}: URDF has no visual or collision mesh")
    return found


def load_external_mesh(path: Path,
                       cache: MeshCache | None = None) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Load and repair a mesh file or a URDF's mesh (in the file's own units, URDF scale applied)."""
    if path.suffix.lower() != ".urdf":
        return repaired_file(path, cache)
    if not path.is_file():
        raise ObjectSetError(f"{path}: no such URDF file")
    failures = []
    for mesh_path, scale in urdf_meshes(path):
        try:
            mesh, repairs = repaired_file(mesh_path, cache)
        except ObjectSetError as error:
            failures.append(str(error))
            continue
        mesh.apply_scale(scale)
        if failures:
            repairs = (f"used the collision mesh: {failures[0]}", *repairs)
        return mesh, repairs
    raise ObjectSetError(f"{path}: no usable mesh: " + "; ".join(failures))


#: Units meshes are often drawn in, and the scale that turns each into metres.
MESH_UNITS = {"millimetres": 0.001, "centimetres": 0.01, "inches": 0.0254}


def unit_hint(size: float) -> str:
    """Suggest the scale that makes an implausible size plausible: the units the mesh looks drawn in."""
    likely = [f"{unit} (scale: {factor:g})" for unit, factor in MESH_UNITS.items()
              if PLAUSIBLE_SIZE_M[0] <= size * factor <= PLAUSIBLE_SIZE_M[1]]
    guess = f"looks like {' or '.join(likely)}; " if likely else ""
    return f"{guess}give 'scale', or 'size_m' (the longest extent in metres)"


#: How a manifest error names the type a key wants.
KIND_NAMES = {int: "an integer", str: "a string"}


def _field(entry: dict[str, Any], key: str, kind: type, where: str, default: Any = None) -> Any:
    value = entry.get(key, default)
    if value is None or not isinstance(value, kind):
        raise ObjectSetError(f"{where}: '{key}' must be {KIND_NAMES[kind]}, got {value!r}")
    return value


def _vector(entry: dict[str, Any], key: str, default: float, where: str) -> np.ndarray:
    """Read a number or a list of three numbers as a 3-vector."""
    value = entry.get(key, default)
    try:
        vector = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    except (TypeError, ValueError):
        raise ObjectSetError(f"{where}: '{key}' must be a number or [x, y, z], got {value!r}") from None
    if not np.all(np.isfinite(vector)):
        raise ObjectSetError(f"{where}: '{key}' must be finite, got {value!r}")
    return vector


def placed(mesh: trimesh.Trimesh, entry: dict[str, Any], where: str) -> trimesh.Trimesh:
    """Scale (or size) and rotate a mesh as its manifest entry says, centred; refuse an implausible size."""
    if "size_m" in entry and "scale" in entry:
        raise ObjectSetError(f"{where}: give 'scale' or 'size_m', not both")
    rotation = trimesh.transformations.euler_matrix(*np.deg2rad(_vector(entry, "rotate_deg", 0.0, where)),
                                                    axes="sxyz")
    if "size_m" in entry:
        size_m = entry["size_m"]
        if isinstance(size_m, bool) or not isinstance(size_m, (int, float)) or not 0 < size_m < np.inf:
            raise ObjectSetError(f"{where}: 'size_m' (the longest extent, m) must be a positive number, "
                                 f"got {size_m!r}")
        mesh.apply_transform(rotation)
        mesh.apply_scale(size_m / float(mesh.extents.max()))
    else:
        scale = _vector(entry, "scale", 1.0, where)
        if np.any(scale == 0):
            raise ObjectSetError(f"{where}: 'scale' must not be zero, got {entry['scale']!r}")
        mesh.apply_scale(scale)
        mesh.apply_transform(rotation)
    if mesh.volume < 0:  # a mirroring scale turns the surface inside out
        mesh.invert()
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    size = float(mesh.extents.max())
    if not PLAUSIBLE_SIZE_M[0] <= size <= PLAUSIBLE_SIZE_M[1]:
        raise ObjectSetError(f"{where}: {size:.4g} m across after scaling; outside {PLAUSIBLE_SIZE_M} m "
                             f"(meshes are in metres): {unit_hint(size)}")
    return mesh


def external_object(entry: dict[str, Any], set_name: str, seed: int, base_dir: Path,
                    texture_size: int, cache: MeshCache | None = None) -> SceneObject:
    """Build a SceneObject from one manifest entry (see the module docstring)."""
    where = f"{set_name}: object {entry.get('id') or entry.get('mesh')!r}"
    uri = _field(entry, "mesh", str, where)
    material = _field(entry, "material", str, where)
    if material not in MATERIALS:
        raise ObjectSetError(f"{where}: unknown material {material!r}; known: {list(MATERIALS)}")
    path = resolve_uri(uri, base_dir)
    mesh, repairs = load_external_mesh(path, cache)
    mesh = placed(mesh, entry, where)
    stem = path.stem
    object_id = str(entry.get("id") or f"{set_name}_{stem}")
    entropy = (seed, zlib.crc32(object_id.encode()))
    physical, appearance, surface = draw_material_model(material, entropy, texture_size)
    return SceneObject(object_id=object_id, name=str(entry.get("name", stem)),
                       category=str(entry.get("category", stem)), material=material, mesh=mesh,
                       physical=physical, appearance=appearance, surface=surface, repairs=repairs)


def generated_counts(generated: dict[str, Any], resolve_set: Callable[[str], Path]) -> dict[str, int]:
    """Return the objects per material of a generated set: its ``counts``, or ``size`` objects in the
    material shares of the set named by ``shares_of`` (read from that manifest, never generated)."""
    if "size" not in generated:
        return {str(k): int(v) for k, v in dict(generated.get("counts", {})).items()}
    if "counts" in generated or "shares_of" not in generated:
        raise ValueError("'size' goes with 'shares_of' (a set whose counts give the shares), not 'counts'")
    reference = yaml.safe_load(resolve_set(str(generated["shares_of"])).read_text())
    shares = (reference.get("generated") or {}).get("counts") if isinstance(reference, dict) else None
    if not isinstance(shares, dict):
        raise ValueError(f"shares_of: {generated['shares_of']!r} is not a generated set with counts")
    return counts_in_shares(int(generated["size"]), {str(k): int(v) for k, v in shares.items()})


def load_manifest(path: Path, resolve_set: Callable[[str], Path], cache: MeshCache | None = None,
                  _including: tuple[Path, ...] = ()) -> dict[str, SceneObject]:
    """Load every object of a manifest, keyed by id; ``resolve_set`` maps set names to manifests."""
    path = Path(path).resolve()
    if path in _including:
        raise ObjectSetError(f"{path}: manifests include each other in a cycle")
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ObjectSetError(f"{path}: cannot read manifest ({error})") from error
    if not isinstance(document, dict):
        raise ObjectSetError(f"{path}: a manifest is a mapping with 'objects' and/or 'generated'")
    set_name = str(document.get("name", path.stem))
    seed = _field(document, "seed", int, str(path), 0)
    texture_size = _field(document, "texture_size", int, str(path), 128)
    if texture_size < 1:
        raise ObjectSetError(f"{path}: 'texture_size' must be positive, got {texture_size}")
    objects: dict[str, SceneObject] = {}
    generated = document.get("generated")
    if isinstance(generated, dict) and "set" in generated:
        objects.update(load_manifest(resolve_set(str(generated["set"])), resolve_set, cache,
                                     (*_including, path)))
    elif isinstance(generated, dict):
        try:
            spec = GeneratedSetSpec(prefix=str(generated.get("prefix", set_name)),
                                    seed=int(generated.get("seed", seed)),
                                    counts=generated_counts(generated, resolve_set),
                                    texture_size=texture_size)
            spec.validate()
        except (ValueError, TypeError) as error:
            raise ObjectSetError(f"{path}: generated set: {error}") from error
        objects.update(generate_set(spec, cache))
    elif generated is not None:
        raise ObjectSetError(f"{path}: 'generated' must be a mapping, got {generated!r}")
    entries = document.get("objects") or []
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise ObjectSetError(f"{path}: 'objects' must be a list of mappings")
    for entry in entries:
        scene_object = external_object(entry, set_name, seed, path.parent, texture_size, cache)
        if scene_object.object_id in objects:
            raise ObjectSetError(f"{path}: duplicate object id {scene_object.object_id!r}")
        objects[scene_object.object_id] = scene_object
    if not objects:
        raise ObjectSetError(f"{path}: the manifest defines no objects")
    return objects
