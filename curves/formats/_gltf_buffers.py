"""Reading and writing glTF accessors as numpy arrays (no pygltflib helpers needed).

Bounds, counts and component types are checked so that a broken file raises
:class:`ToonfaceError` naming the accessor, never an IndexError from numpy
(``tests/test_formats_gltf.py``, ``test_buffer_view_with_a_bad_field_is_named``,
``test_fuzzed_file_raises_only_toonface_error``).
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pygltflib
from numpy.typing import NDArray

from common.errors import ToonfaceError

COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
# glTF 2.0 section 3.11: normalized integers map to [-1, 1] or [0, 1]
NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}


def buffer_bytes(gltf: pygltflib.GLTF2, index: int, path: Path) -> bytes:
    """The bytes of buffer ``index``: the GLB chunk, a data URI or a file beside ``path``."""
    if not 0 <= index < len(gltf.buffers):
        raise ToonfaceError(f"buffer {index} does not exist", path=path)
    buf = gltf.buffers[index]
    if buf.uri is None:
        blob = gltf.binary_blob()
        if blob is None:
            raise ToonfaceError(f"buffer {index} has no uri and the file has no binary chunk", path=path)
        data = bytes(blob)
    elif buf.uri.startswith("data:"):
        try:
            data = base64.b64decode(buf.uri.split(",", 1)[1], validate=False)
        except (IndexError, ValueError):
            raise ToonfaceError(f"buffer {index} has a malformed data URI", path=path) from None
    else:
        target = path.parent / buf.uri
        try:
            data = target.read_bytes()
        except OSError:
            raise ToonfaceError(f"buffer {index} file {buf.uri!r} cannot be read", path=path) from None
    if buf.byteLength is not None and len(data) < buf.byteLength:
        raise ToonfaceError(
            f"buffer {index} holds {len(data)} bytes, byteLength says {buf.byteLength} (truncated?)",
            path=path,
        )
    return data


def read_accessor(
    gltf: pygltflib.GLTF2, index: int, path: Path, cache: dict[int, bytes]
) -> NDArray[np.float64]:
    """Accessor ``index`` as a float64 array of shape ``(count, components)``."""
    if not isinstance(index, int) or not 0 <= index < len(gltf.accessors):
        raise ToonfaceError(f"accessor {index} does not exist", path=path)
    acc = gltf.accessors[index]
    what = f"accessor {index}"
    if acc.sparse is not None:
        raise ToonfaceError(f"{what} is sparse, which animation data should not be", path=path)
    if acc.type not in COMPONENTS or acc.componentType not in DTYPES:
        raise ToonfaceError(
            f"{what} has type {acc.type}/{acc.componentType} that animation cannot use", path=path
        )
    if not isinstance(acc.count, int) or acc.count < 0:
        raise ToonfaceError(f"{what} has a bad count {acc.count!r}", path=path)
    ncomp = COMPONENTS[acc.type]
    dtype = np.dtype(DTYPES[acc.componentType]).newbyteorder("<")
    if acc.bufferView is None:
        return np.zeros((acc.count, ncomp))
    if not 0 <= acc.bufferView < len(gltf.bufferViews):
        raise ToonfaceError(f"{what} refers to missing bufferView {acc.bufferView}", path=path)
    view = gltf.bufferViews[acc.bufferView]
    # a damaged file can hold any JSON value here: only non-negative integers address bytes
    for owner, field, value, required in (
        (f"bufferView {acc.bufferView}", "buffer", view.buffer, True),
        (f"bufferView {acc.bufferView}", "byteLength", view.byteLength, True),
        (f"bufferView {acc.bufferView}", "byteOffset", view.byteOffset, False),
        (f"bufferView {acc.bufferView}", "byteStride", view.byteStride, False),
        (what, "byteOffset", acc.byteOffset, False),
    ):
        if (value is None and required) or not (
            value is None or (isinstance(value, int) and not isinstance(value, bool) and value >= 0)
        ):
            raise ToonfaceError(f"{owner} has a bad {field} {value!r}", path=path)
    if view.buffer not in cache:
        cache[view.buffer] = buffer_bytes(gltf, view.buffer, path)
    data = cache[view.buffer]
    elem = dtype.itemsize * ncomp
    stride = view.byteStride or elem
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    need = 0 if acc.count == 0 else (acc.count - 1) * stride + elem
    view_end = (view.byteOffset or 0) + view.byteLength
    if stride < elem or (acc.byteOffset or 0) + need > view.byteLength or view_end > len(data):
        raise ToonfaceError(
            f"{what} ({acc.count} x {acc.type}) runs past the end of bufferView {acc.bufferView} "
            "(count mismatch or truncated buffer)",
            path=path,
        )
    if acc.count == 0:
        return np.zeros((0, ncomp))
    raw = np.lib.stride_tricks.as_strided(
        np.frombuffer(data, dtype=np.uint8, count=need, offset=start),
        shape=(acc.count, elem),
        strides=(stride, 1),
    )
    with np.errstate(invalid="ignore"):  # NaN in the file is reported below, not warned about
        out = np.ascontiguousarray(raw).view(dtype).reshape(acc.count, ncomp).astype(np.float64)
    if acc.normalized and acc.componentType in NORMALIZE:
        out = np.maximum(out / NORMALIZE[acc.componentType], -1.0)
    if not np.all(np.isfinite(out)):
        bad = int(np.flatnonzero(~np.isfinite(out).all(axis=1))[0])
        raise ToonfaceError(f"{what} element {bad} is not finite", path=path)
    return out


class BufferBuilder:
    """Collects float32 arrays into one buffer and makes their accessors."""

    def __init__(self, gltf: pygltflib.GLTF2) -> None:
        self.gltf = gltf
        self.blob = bytearray()

    def add(self, array: NDArray[np.float64], type_: str, minmax: bool = False) -> int:
        arr = np.ascontiguousarray(np.asarray(array, dtype="<f4"))
        while len(self.blob) % 4:
            self.blob.append(0)
        self.gltf.bufferViews.append(
            pygltflib.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=arr.nbytes)
        )
        self.blob.extend(arr.tobytes())
        flat = arr.reshape(len(arr), -1) if arr.size else arr.reshape(0, COMPONENTS[type_])
        acc = pygltflib.Accessor(
            bufferView=len(self.gltf.bufferViews) - 1,
            componentType=5126,
            count=len(flat),
            type=type_,
            min=[float(x) for x in flat.min(axis=0)] if minmax and len(flat) else None,
            max=[float(x) for x in flat.max(axis=0)] if minmax and len(flat) else None,
        )
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def finish(self) -> None:
        self.gltf.buffers = [pygltflib.Buffer(byteLength=len(self.blob))]
        self.gltf.set_binary_blob(bytes(self.blob))
