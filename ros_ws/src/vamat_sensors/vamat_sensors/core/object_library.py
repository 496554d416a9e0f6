"""The entry point to the simulated world's objects: named object sets and manifest files.

Every simulator node loads the same set with ``load_object_set(name_or_path)`` and looks objects
up by id. Named sets are the manifests packaged under ``vamat_sensors/data/`` (``study63``: the
study's 63 generated objects; ``pybullet_examples``: the mug, duck and bunny of pybullet_data);
any other YAML manifest is loaded by path (format in :mod:`object_manifest`).
"""

from __future__ import annotations

from pathlib import Path

from vamat_sensors.core.object_generator import MeshCache, default_cache_dir
from vamat_sensors.core.object_manifest import ObjectSetError, load_manifest
from vamat_sensors.core.scene_object import SceneObject

#: Where the packaged manifests live (installed as package data).
DATA_DIR = Path(__file__).resolve().parent.parent / "data"

__all__ = ["DATA_DIR", "ObjectSetError", "list_object_sets", "load_object_set", "resolve_object_set"]


def list_object_sets() -> list[str]:
    """Return the names of the packaged object sets."""
    return sorted(path.stem for path in DATA_DIR.glob("*.yaml"))


def resolve_object_set(name_or_path: str | Path) -> Path:
    """Return the manifest of a packaged set name or of a path to a YAML file."""
    candidate = Path(name_or_path).expanduser()
    if candidate.suffix in (".yaml", ".yml") or candidate.is_file():
        if not candidate.is_file():
            raise ObjectSetError(f"{candidate}: no such object set manifest")
        return candidate
    packaged = DATA_DIR / f"{name_or_path}.yaml"
    if not packaged.is_file():
        raise ObjectSetError(f"unknown object set {str(name_or_path)!r}; packaged sets: "
                             f"{list_object_sets()}, or give the path of a manifest")
    return packaged


def load_object_set(name_or_path: str | Path, cache_dir: Path | None = None,
                    use_cache: bool = True) -> dict[str, SceneObject]:
    """Load an object set by packaged name or manifest path, keyed by object id.

    Generated meshes are cached under ``cache_dir`` (default ``$VAMAT_CACHE_DIR`` or
    ``~/.cache/vamat``) unless ``use_cache`` is false; the result is the same either way.
    """
    cache = MeshCache(cache_dir or default_cache_dir()) if use_cache else None
    return load_manifest(resolve_object_set(name_or_path), resolve_object_set, cache)
