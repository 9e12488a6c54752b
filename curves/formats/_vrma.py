"""VRM Animation (``VRMC_vrm_animation`` 1.0): what the extension says, read from a glTF document.

A ``.vrma`` file is a glTF binary whose root extension ``VRMC_vrm_animation``
maps nodes to VRM's humanoid bones (``humanoid.humanBones.<bone>.node``),
expressions (``expressions.preset|custom.<name>.node``: the *x translation*
of that node is the expression's weight, in [0, 1]) and the eye gaze
(``lookAt.node``: that node's rotation).  The humanoid bones' rest pose is the
nodes' own TRS, in the VRM T-pose; humanoid animation may rotate any bone,
translate only ``hips`` and scale none (vrm-c/vrm-specification,
``specification/VRMC_vrm_animation-1.0/README.md``).

:func:`skeleton` keeps what a writer needs to make the same file again (the
nodes other than expressions, with their rest TRS and parents, and the three
maps by node name); :mod:`curves.formats.vrma_write` writes it back
(``tests/test_formats_vrma.py``).
"""

from __future__ import annotations

import math
from typing import Any

import pygltflib

__all__ = ["EXTENSION", "LOOKAT_PRESETS", "PRESETS", "expressions", "skeleton"]

EXTENSION = "VRMC_vrm_animation"
#: VRM 1.0's preset expressions a VRM animation may animate.
PRESETS = ("happy", "angry", "sad", "relaxed", "surprised", "aa", "ih", "ou", "ee", "oh",
           "blink", "blinkLeft", "blinkRight", "neutral")  # fmt: skip
#: Preset expressions VRM animation leaves to ``lookAt`` (cannot be animated).
LOOKAT_PRESETS = ("lookUp", "lookDown", "lookLeft", "lookRight")


def _extension(gltf: pygltflib.GLTF2) -> dict[str, Any]:
    ext = (gltf.extensions or {}).get(EXTENSION)
    return ext if isinstance(ext, dict) else {}


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _node_of(spec: Any, count: int) -> int | None:
    node = spec.get("node") if isinstance(spec, dict) else None
    return node if isinstance(node, int) and not isinstance(node, bool) and 0 <= node < count else None


def expressions(gltf: pygltflib.GLTF2) -> dict[int, str]:
    """Node index -> expression name, presets and custom alike."""
    exprs = _extension(gltf).get("expressions")
    out: dict[int, str] = {}
    for group in ("preset", "custom"):
        table = exprs.get(group) if isinstance(exprs, dict) else None
        for name, spec in (table or {}).items() if isinstance(table, dict) else ():
            node = _node_of(spec, len(gltf.nodes))
            if node is not None:
                out[node] = str(name)
    return out


def skeleton(gltf: pygltflib.GLTF2, names: list[str]) -> dict[str, Any] | None:
    """The file's VRM animation skeleton by node name (``names``: the reader's node names), or None.

    ``{"nodes": [{"name", "parent", "translation", "rotation", "scale"}, ...],
    "humanBones": {bone: node}, "lookAt": {"node", "offsetFromHeadBone"}}``;
    the nodes are every node but the expressions', parents first.
    """
    ext = _extension(gltf)
    if not ext:
        return None
    count = len(gltf.nodes)
    exprs = expressions(gltf)
    parent: dict[int, int] = {}
    for i, n in enumerate(gltf.nodes):
        for c in n.children or []:
            if isinstance(c, int) and 0 <= c < count:
                parent.setdefault(c, i)
    order: list[int] = []  # parents first
    seen: set[int] = set()
    for i in range(count):
        chain = []
        while i not in seen and i not in exprs:
            seen.add(i)
            chain.append(i)
            if i not in parent:
                break
            i = parent[i]
        order.extend(reversed(chain))
    nodes = []
    for i in order:
        n = gltf.nodes[i]
        entry: dict[str, Any] = {"name": names[i], "parent": names[parent[i]] if i in parent else None}
        for f in ("translation", "rotation", "scale"):
            v = getattr(n, f)
            if isinstance(v, list) and all(_finite(x) for x in v):
                entry[f] = [float(x) for x in v]
        nodes.append(entry)
    bones_in = (
        (ext.get("humanoid") or {}).get("humanBones") if isinstance(ext.get("humanoid"), dict) else None
    )
    bones = {}
    for bone, spec in (bones_in or {}).items() if isinstance(bones_in, dict) else ():
        node = _node_of(spec, count)
        if node is not None and node not in exprs:
            bones[str(bone)] = names[node]
    out: dict[str, Any] = {"nodes": nodes, "humanBones": bones}
    look = ext.get("lookAt")
    node = _node_of(look, count)
    if node is not None and node not in exprs:
        out["lookAt"] = {"node": names[node]}
        offset = look.get("offsetFromHeadBone")
        if isinstance(offset, list) and len(offset) == 3 and all(_finite(x) for x in offset):
            out["lookAt"]["offsetFromHeadBone"] = [float(x) for x in offset]
    return out
