"""Digests of code by what it does, so that a study reuses its bags and folds exactly when it may.

A source file counts by ``source_fingerprint``: a Python module by its syntax tree without
docstrings, a YAML file by its data, an interface file by its lines without comments. Editing a
comment or a docstring changes no digest; any other change does.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import json
from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory


def code_digest(packages: tuple[str, ...]) -> str:
    """Return a sha256 over what the Python sources and interface files of ``packages`` do.

    Each file counts by ``source_fingerprint``, so that editing a comment or a docstring does
    not make a study collect its bags or train its folds again.
    """
    digest = hashlib.sha256()
    for package in packages:
        spec = importlib.util.find_spec(package)
        roots = list(spec.submodule_search_locations or []) if spec else []
        roots.append(get_package_share_directory(package))
        for root in roots:
            for path in sorted(Path(root).resolve().rglob("*")):
                if path.suffix in (".py", ".msg", ".srv", ".yaml") and "__pycache__" not in path.parts:
                    digest.update(f"{package}/{path.relative_to(Path(root).resolve())}".encode())
                    digest.update(source_fingerprint(path))
    return digest.hexdigest()


def module_digest(module: str) -> str:
    """Return a sha256 over ``module`` and every vamat module it imports, transitively.

    That is the code a computation in ``module`` can depend on (a study's folds depend on
    ``vamat_lab.study.run`` and the training it calls, not on the report written from them).
    """
    digest = hashlib.sha256()
    for name, path in sorted(imported_modules(module).items()):
        digest.update(name.encode())
        digest.update(source_fingerprint(path))
    return digest.hexdigest()


def imported_modules(module: str) -> dict[str, Path]:
    """Return the source file of ``module`` and of every vamat module it imports, transitively."""
    found: dict[str, Path] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        spec = importlib.util.find_spec(name) if name not in found else None
        if spec is None or not spec.origin or not spec.origin.endswith(".py"):
            continue
        found[name] = Path(spec.origin)
        for node in ast.walk(ast.parse(found[name].read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and is_vamat(node.module):
                todo.append(node.module)
                todo += [
                    f"{node.module}.{alias.name}"
                    for alias in node.names
                    if is_module(f"{node.module}.{alias.name}")
                ]
            elif isinstance(node, ast.Import):
                todo += [alias.name for alias in node.names if is_vamat(alias.name)]
    return found


def is_vamat(module: str) -> bool:
    """Tell whether ``module`` belongs to one of vamat's packages (whose code a digest follows)."""
    return module.split(".")[0].startswith("vamat_")


def is_module(name: str) -> bool:
    """Tell whether ``name`` is an importable module (``from package import name`` may name either)."""
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def source_fingerprint(path: Path) -> bytes:
    """Return a file's content without its comments: a Python module's syntax tree without
    docstrings, a YAML file's data, an interface file's lines without comments."""
    text = path.read_text()
    if path.suffix == ".py":
        tree = ast.parse(text)
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if (
                isinstance(body, list)
                and body
                and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)
            ):
                node.body = body[1:] or [ast.Pass()]
        return ast.dump(tree).encode()
    if path.suffix == ".yaml":
        return json.dumps(yaml.safe_load(text), sort_keys=True).encode()
    lines = (line.split("#", 1)[0].strip() for line in text.splitlines())
    return "\n".join(line for line in lines if line).encode()
