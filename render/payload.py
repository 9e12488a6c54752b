"""A render batch that carries its files, so a worker needs no disk shared with the driver (no bpy).

The driver (:func:`render.clips.render_clips`) reads every input of a
batch (takes, user rigs with a ``.gltf``'s buffer and image files, WAVs)
into a :class:`FileTable`; the batch names each file by a key
``<first 16 hex digits of its SHA-256>/<file name>``, never by a path of
the driver.  The worker (:func:`render.child.run_job`) writes the files
into its own temporary folder (:func:`materialize`), renders, and returns
each MP4 (and ``--keep-frames`` PNGs) as bytes; the driver writes them.
Messages that name a worker's file come back with a token
(``<<file:KEY>>``, ``<<out:CLIP>>``) that the driver turns into its own
path (:func:`untokenize`), so a failing clip reads as it did when the
child wrote into the driver's folder.  ``tests/test_render_units.py``
checks the table and the tokens, ``tests/test_render_cluster.py`` a Dask
cluster whose workers cannot see the driver's folders.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import unquote

from common.errors import ToonfaceError

SCHEMA = "toonface.render-batch/1"
PACKAGES = ("common", "curves", "data_schema", "render")  # what the Blender child imports
REPO = Path(__file__).resolve().parents[1]


@functools.cache
def code_digest(root: Path = REPO) -> str:
    """SHA-256 of the source of the packages a render worker runs (driver and worker must agree).

    Read once a process: the driver sends it with every batch, a worker checks every batch
    against it, and the code a process runs is what it imported, not what is on disk later."""
    h = hashlib.sha256()
    for pkg in PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode() + b"\0")
            h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def _safe_key(key: str) -> PurePosixPath:
    p = PurePosixPath(key)
    if p.is_absolute() or ".." in p.parts or "\\" in key or len(p.parts) < 2:
        raise ToonfaceError(f"render batch: bad file key {key!r}")
    return p


class FileTable:
    """The input files of a render run by content: ``files`` (key -> bytes), ``labels`` (key -> path).

    ``labels`` stays with the driver (it is how messages name files);
    only :meth:`subset` of ``files`` travels.  A missing file gets a key
    with no bytes, so the worker fails that clip with the usual message.
    """

    def __init__(self) -> None:
        self.files: dict[str, bytes] = {}
        self.labels: dict[str, str] = {}
        self._deps: dict[str, list[str]] = {}
        self._missing = 0

    def add(self, path: str | Path) -> str:
        """The key of the file at ``path`` (read now). Raises :class:`ToonfaceError` if unreadable."""
        path = Path(path)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            self._missing += 1
            key = f"missing-{self._missing}/{path.name or 'file'}"
            self.labels[key] = str(path)
            return key
        except OSError as exc:
            raise ToonfaceError(f"cannot read ({exc.strerror})", path=path) from None
        digest = hashlib.sha256(data).hexdigest()[:16]
        key = f"{digest}/{path.name}"
        if key not in self.files:
            self.files[key] = data
            self.labels[key] = str(path)
            self._deps[key] = self._sidecars(path, data, digest)
        return key

    def _sidecars(self, path: Path, data: bytes, digest: str) -> list[str]:
        """A ``.gltf``'s relative buffer and image files, kept beside it under the same key folder."""
        if path.suffix.lower() != ".gltf":
            return []
        try:
            doc = json.loads(data)
        except ValueError:
            return []  # the importer on the worker says what is wrong
        keys = []
        for item in [*doc.get("buffers", []), *doc.get("images", [])]:
            uri = item.get("uri") if isinstance(item, dict) else None
            if not isinstance(uri, str) or uri.startswith("data:") or "://" in uri:
                continue
            rel = PurePosixPath(unquote(uri))
            if rel.is_absolute() or ".." in rel.parts:
                continue  # outside the rig's folder: not sent (the importer reports a missing buffer)
            side = path.parent / rel
            if side.is_file():
                key = f"{digest}/{rel.as_posix()}"
                self.files[key] = side.read_bytes()
                self.labels[key] = str(side)
                keys.append(key)
        return keys

    def subset(self, keys: list[str | None]) -> dict[str, bytes]:
        """The bytes of ``keys`` (and their sidecars) that exist: what one batch sends."""
        out: dict[str, bytes] = {}
        for k in keys:
            if k is None or k not in self.files:
                continue
            for kk in (k, *self._deps.get(k, [])):
                out[kk] = self.files[kk]
        return out


def materialize(files: dict[str, bytes], folder: Path) -> None:
    """Write each file of a batch as ``folder/KEY`` (worker side)."""
    for key, data in files.items():
        dest = folder.joinpath(*_safe_key(key).parts)
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_bytes(data)


def local_path(folder: Path, key: str) -> Path:
    """Where :func:`materialize` puts (or would put) the file ``key``."""
    return folder.joinpath(*_safe_key(key).parts)


def tokenize(text: str, paths: dict[str, str], root: Path) -> str:
    """Replace the worker's paths in ``text`` by tokens (``paths``: local path -> token), longest first."""
    for local in sorted(paths, key=len, reverse=True):
        text = text.replace(local, paths[local])
    return text.replace(str(root), "<worker temporary folder>")


def untokenize(value: Any, labels: dict[str, str], out_dir: Path) -> Any:
    """The driver's reading of a worker's message: tokens become the driver's paths."""
    if not isinstance(value, str) or "<<" not in value:
        return value
    for key, label in labels.items():
        value = value.replace(f"<<file:{key}>>", label)
    while "<<out:" in value:
        head, _, rest = value.partition("<<out:")
        cid, _, tail = rest.partition(">>")
        value = f"{head}{out_dir / cid}.mp4{tail}"
    return value
