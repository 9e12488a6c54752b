"""A stage's code identity: the source of every project module its entry point reaches.

:func:`reachable_modules` follows imports statically (``ast``) from the
stage's entry module through the project's packages: ``import`` and ``from
... import`` statements anywhere in a module (function-level ones too), the
packages whose ``__init__`` such an import runs, dotted string literals that
name a project module (how lazy registries such as ``curves.formats``'
readers and ``toonface``'s commands name their code), and ``"-m", "PACKAGE"``
in a command list (a child ``python -m PACKAGE``, which runs its ``__main__``).  No list of modules is
written anywhere, so none can go stale: ``tests/test_protocol_codehash.py``
changes a module that render reaches and sees render's identity change.
"""

from __future__ import annotations

import ast
import hashlib
import itertools
from collections.abc import Iterable
from functools import cache
from pathlib import Path

__all__ = ["PROJECT_PACKAGES", "code_sha256", "reachable_modules"]

PROJECT_PACKAGES: tuple[str, ...] = (
    "common", "curves", "data_schema", "stylize", "render", "study", "analysis", "protocol",
)  # fmt: skip


def project_root() -> Path:
    """The folder holding the project's packages (the checkout, or site-packages)."""
    return Path(__file__).resolve().parents[1]


def _file_of(name: str, root: Path) -> Path | None:
    parts = name.split(".")
    if parts[0] not in PROJECT_PACKAGES:
        return None
    base = root.joinpath(*parts)
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


@cache
def _edges(path: Path, mtime_ns: int, package: str) -> tuple[tuple[str, bool], ...]:
    """(module name, named by a string) of every project name the file at ``path`` mentions."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    out: list[tuple[str, bool]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, False) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's package
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((mod, False))
            out += [(f"{mod}.{a.name}", False) for a in node.names]  # `from pkg import submodule`
        elif isinstance(node, (ast.List, ast.Tuple)):  # [sys.executable, "-m", "render", ...]
            words = [e.value if isinstance(e, ast.Constant) else None for e in node.elts]
            out += [(w, True) for m, w in itertools.pairwise(words) if m == "-m" and isinstance(w, str)]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and "." in node.value:
            text = node.value  # a dotted module name in a lazy registry
            if text.split(".")[0] in PROJECT_PACKAGES and text.replace(".", "").replace("_", "").isalnum():
                out.append((text, False))
    return tuple(out)


def reachable_modules(entries: Iterable[str], root: Path | None = None) -> list[str]:
    """Every project module (dotted name, sorted) reachable from ``entries`` through imports."""
    root = project_root() if root is None else Path(root)
    seen: set[str] = set()
    todo = [(e, True) for e in entries]
    while todo:
        name, by_string = todo.pop()
        path = _file_of(name, root)
        if path is None:
            continue
        parts = name.split(".")
        todo += [(".".join(parts[:i]), False) for i in range(1, len(parts))]  # parents' __init__ run first
        if by_string and path.name == "__init__.py" and (path.parent / "__main__.py").is_file():
            todo.append((f"{name}.__main__", False))
        if name in seen:
            continue
        seen.add(name)
        package = name if path.name == "__init__.py" else ".".join(parts[:-1])
        todo += list(_edges(path, path.stat().st_mtime_ns, package))
    return sorted(seen)


def code_sha256(entries: Iterable[str], root: Path | None = None) -> str:
    """SHA-256 over the names and source bytes of :func:`reachable_modules` of ``entries``."""
    root = project_root() if root is None else Path(root)
    h = hashlib.sha256()
    for name in reachable_modules(entries, root):
        path = _file_of(name, root)
        assert path is not None
        h.update(f"{name}\0".encode())
        h.update(hashlib.sha256(path.read_bytes()).hexdigest().encode())
    return h.hexdigest()
