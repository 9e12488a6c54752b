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

Parsing every module costs about a second on this project's machine; an
:class:`EdgeCache` keeps each file's edges by the SHA-256 of its bytes in a
JSON file (the protocol keeps one in its run folder), so an unchanged re-run
parses nothing and an edited file is parsed again because its bytes changed
(``tests/test_protocol_codehash.py``).
"""

from __future__ import annotations

import ast
import hashlib
import itertools
import json
import os
from collections.abc import Iterable
from functools import cache
from pathlib import Path

__all__ = ["PROJECT_PACKAGES", "EdgeCache", "code_sha256", "reachable_modules"]

Edges = tuple[tuple[str, bool], ...]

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


class EdgeCache:
    """The edges of source files by the SHA-256 of their bytes, kept in a JSON file between runs.

    A missing or unreadable file starts an empty cache (it is only a cache);
    :meth:`save` writes it atomically, and only when something was added.
    """

    SCHEMA = "toonface.protocol.code-edges/1"

    def __init__(self, path: Path | None = None) -> None:
        self.path, self._edges, self._dirty = path, {}, False
        if path is not None and path.is_file():
            try:
                data = json.loads(path.read_text(encoding="utf-8"))
                if data.get("schema") == self.SCHEMA:
                    self._edges = {k: tuple((m, bool(b)) for m, b in v) for k, v in data["edges"].items()}
            except (OSError, ValueError, TypeError, KeyError, AttributeError):
                self._edges = {}

    def edges(self, data: bytes, filename: str, package: str) -> Edges:
        """The edges of a file with these bytes in ``package``, parsed only when not cached."""
        key = hashlib.sha256(package.encode() + b"\0" + data).hexdigest()
        hit = self._edges.get(key)
        if hit is None:
            hit = self._edges[key] = _parse_edges(data, filename, package)
            self._dirty = True
        return hit

    def save(self) -> None:
        """Write the cache file (atomically) if edges were added since it was read."""
        if self.path is None or not self._dirty:
            return
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"schema": self.SCHEMA, "edges": self._edges}), encoding="utf-8")
        os.replace(tmp, self.path)
        self._dirty = False


def _parse_edges(data: bytes, filename: str, package: str) -> Edges:
    """(module name, named by a string) of every project name the source ``data`` mentions."""
    tree = ast.parse(data, filename=filename)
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


@cache
def _edges(path: Path, mtime_ns: int, package: str) -> Edges:
    """:func:`_parse_edges` of the file at ``path`` (once a process for each version of the file)."""
    return _parse_edges(path.read_bytes(), str(path), package)


def reachable_modules(
    entries: Iterable[str], root: Path | None = None, edge_cache: EdgeCache | None = None
) -> list[str]:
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
        if edge_cache is None:
            todo += list(_edges(path, path.stat().st_mtime_ns, package))
        else:
            todo += list(edge_cache.edges(path.read_bytes(), str(path), package))
    return sorted(seen)


def code_sha256(entries: Iterable[str], root: Path | None = None, edge_cache: EdgeCache | None = None) -> str:
    """SHA-256 over the names and source bytes of :func:`reachable_modules` of ``entries``."""
    root = project_root() if root is None else Path(root)
    h = hashlib.sha256()
    for name in reachable_modules(entries, root, edge_cache):
        path = _file_of(name, root)
        assert path is not None
        h.update(f"{name}\0".encode())
        h.update(hashlib.sha256(path.read_bytes()).hexdigest().encode())
    return h.hexdigest()
