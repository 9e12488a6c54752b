"""Geometry of the procedural cartoon head, as pure numpy (no bpy).

Every face feature is laid out in *face coordinates* ``(x, z)`` on the front
of the skull (x towards the character's left = image right, z up, the head
centre at the origin, width 2) and wrapped onto the skull by
:func:`on_face`, so features sit on the skin at any size.  A feature's shape
keys are the same parametric feature drawn with other parameters (a mouth
with its corners lifted is a smile), which keeps every shape key a clean,
deterministic displacement of the same vertices.

The skull is an ellipsoid widened towards the cheeks (a child-like cartoon
proportion); :func:`skull_depth` is its front surface as a height field.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

RX, RY, RZ = 1.0, 0.92, 1.08  # skull radii: width, depth, height


def cheek_widening(z: NDArray) -> NDArray:
    """Widening of the skull at height ``z`` (chubby cartoon cheeks)."""
    return 1.0 + 0.07 * np.exp(-(((z + 0.35) / 0.45) ** 2))


def skull_depth(x: NDArray, z: NDArray) -> NDArray:
    """y of the skull's front surface at face coordinates (x, z) (negative: towards camera)."""
    rx = RX * cheek_widening(z)
    q = 1.0 - (x / rx) ** 2 - (z / RZ) ** 2
    return -RY * np.sqrt(np.clip(q, 1e-4, None))


def on_face(x: NDArray, z: NDArray, lift: NDArray | float = 0.0) -> NDArray:
    """Points ``lift`` above the skull's front surface at face coordinates (x, z).

    Returns an ``(..., 3)`` array; the normal comes from central differences
    of :func:`skull_depth`.
    """
    x = np.asarray(x, float)
    z = np.asarray(z, float)
    h = 1e-4
    y = skull_depth(x, z)
    dydx = (skull_depth(x + h, z) - skull_depth(x - h, z)) / (2 * h)
    dydz = (skull_depth(x, z + h) - skull_depth(x, z - h)) / (2 * h)
    n = np.stack([dydx, -np.ones_like(y), dydz], axis=-1)  # outward (towards -y)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    p = np.stack([x, y, z], axis=-1)
    return p + n * np.asarray(lift, float)[..., None]


# -- the mouth ------------------------------------------------------------------

MOUTH_NU, MOUTH_NV = 33, 12  # grid across (corner to corner) and up (bottom to top)


@dataclass(frozen=True)
class MouthShape:
    """Parameters of the mouth outline; each ARKit mouth shape sets some of them.

    ``bend_l``/``bend_r`` lift the corners (smile > 0, frown < 0); ``top``/
    ``bottom`` are the half-openings above and below the lip line; ``*_l``/
    ``*_r`` variants act on one side only.
    """

    x0: float = 0.0
    z0: float = -0.47
    half_width: float = 0.27
    bend_l: float = 0.03
    bend_r: float = 0.03
    top: float = 0.006
    bottom: float = 0.022
    top_l: float = 0.0
    top_r: float = 0.0
    bottom_l: float = 0.0
    bottom_r: float = 0.0
    widen_l: float = 0.0
    widen_r: float = 0.0
    lower_dx: float = 0.0
    lift: float = 0.012
    protrude: float = 0.0


def mouth_grid() -> tuple[NDArray, NDArray]:
    """Grid parameters ``u`` (-1 right corner .. 1 left corner) and ``v`` (-1 bottom .. 1 top)."""
    u = np.cos(np.linspace(np.pi, 0, MOUTH_NU))  # denser at the corners
    v = np.linspace(-1, 1, MOUTH_NV)
    return np.meshgrid(u, v, indexing="xy")


def mouth_vertices(m: MouthShape) -> NDArray:
    """Vertex positions (NV*NU, 3) of the mouth drawn with parameters ``m``."""
    u, v = mouth_grid()
    left = np.clip(u, 0, None)
    right = np.clip(-u, 0, None)
    x = m.x0 + m.half_width * u * (1 + m.widen_l * left + m.widen_r * right)
    x = x + m.lower_dx * np.clip(-v, 0, None)
    bend = m.bend_l * left**2 + m.bend_r * right**2
    env = np.sqrt(np.clip(1 - u**2, 0, None))
    top = m.top + m.top_l * left + m.top_r * right + (m.top_l + m.top_r) * 0.5 * (1 - np.abs(u))
    bot = m.bottom + m.bottom_l * (0.5 + 0.5 * u) + m.bottom_r * (0.5 - 0.5 * u)
    z = m.z0 + bend + np.where(v >= 0, v * top, v * bot) * env
    lift = m.lift + m.protrude * env
    return on_face(x, z, lift).reshape(-1, 3)


def mouth_faces() -> tuple[list[tuple[int, int, int, int]], list[str]]:
    """Quads of the mouth grid and the part each belongs to (lip, teeth, tongue, inside)."""
    faces, parts = [], []
    u, v = mouth_grid()
    for j in range(MOUTH_NV - 1):
        for i in range(MOUTH_NU - 1):
            a = j * MOUTH_NU + i
            faces.append((a, a + 1, a + 1 + MOUTH_NU, a + MOUTH_NU))
            vc = 0.5 * (v[j, i] + v[j + 1, i])
            uc = 0.5 * (u[j, i] + u[j, i + 1])
            if abs(vc) > 0.8:
                parts.append("lip")
            elif 0.25 < vc < 0.8 and abs(uc) < 0.75:
                parts.append("teeth")
            elif -0.75 < vc < -0.25 and abs(uc) < 0.55:
                parts.append("tongue")
            else:
                parts.append("inside")
    return faces, parts


#: Each ARKit mouth/jaw shape as a change of the neutral mouth's parameters.
MOUTH_SHAPES: dict[str, dict[str, float]] = {
    "jawOpen": {"bottom": 0.05, "top": 0.04, "half_width": -0.05},
    "mouthClose": {"bottom": -0.05, "top": -0.04},
    "mouthFunnel": {"half_width": -0.14, "top": 0.07, "bottom": 0.08, "protrude": 0.05},
    "mouthPucker": {"half_width": -0.11, "top": 0.012, "bottom": 0.01, "protrude": 0.08},
    "mouthLeft": {"x0": 0.12},
    "mouthRight": {"x0": -0.12},
    "mouthSmileLeft": {"bend_l": 0.17, "widen_l": 0.12, "top_l": 0.01},
    "mouthSmileRight": {"bend_r": 0.17, "widen_r": 0.12, "top_r": 0.01},
    "mouthFrownLeft": {"bend_l": -0.16, "widen_l": -0.04},
    "mouthFrownRight": {"bend_r": -0.16, "widen_r": -0.04},
    "mouthDimpleLeft": {"widen_l": 0.08, "bend_l": 0.02},
    "mouthDimpleRight": {"widen_r": 0.08, "bend_r": 0.02},
    "mouthStretchLeft": {"widen_l": 0.2, "bend_l": -0.05, "bottom_l": 0.02},
    "mouthStretchRight": {"widen_r": 0.2, "bend_r": -0.05, "bottom_r": 0.02},
    "mouthRollLower": {"bottom": -0.008, "z0": 0.01},
    "mouthRollUpper": {"top": -0.006, "z0": -0.01},
    "mouthShrugLower": {"bottom": -0.01, "z0": 0.03},
    "mouthShrugUpper": {"top": 0.01, "z0": 0.02},
    "mouthPressLeft": {"top_l": -0.006, "bottom_l": -0.008},
    "mouthPressRight": {"top_r": -0.006, "bottom_r": -0.008},
    "mouthLowerDownLeft": {"bottom_l": 0.09},
    "mouthLowerDownRight": {"bottom_r": 0.09},
    "mouthUpperUpLeft": {"top_l": 0.07},
    "mouthUpperUpRight": {"top_r": 0.07},
    "jawLeft": {"lower_dx": 0.08},
    "jawRight": {"lower_dx": -0.08},
    "jawForward": {"protrude": 0.04, "bottom": 0.01},
    "tongueOut": {"bottom": 0.1, "protrude": 0.03},
}


def mouth_shape(name: str | None) -> MouthShape:
    """The neutral mouth with the full (weight 1) change of ARKit shape ``name``."""
    base = MouthShape()
    if name is None or name not in MOUTH_SHAPES:
        return base
    delta = MOUTH_SHAPES[name]
    return replace(base, **{k: getattr(base, k) + dv for k, dv in delta.items()})


# -- the brows ------------------------------------------------------------------

BROW_NS, BROW_NC = 24, 10  # samples along the brow and around its cross-section


def brow_vertices(side: int, inner_dz: float = 0.0, outer_dz: float = 0.0, inner_dx: float = 0.0) -> NDArray:
    """A thick, arched cartoon eyebrow over the ``side`` (+1 left, -1 right) eye.

    ``inner_dz``/``outer_dz`` raise the inner/outer end (negative lowers it),
    ``inner_dx`` pulls the inner end towards the nose (positive).
    """
    s = np.linspace(0, 1, BROW_NS)
    x = side * (0.13 + 0.5 * s - inner_dx * (1 - s) ** 2)
    z = 0.52 + 0.09 * np.sin(np.pi * (0.15 + 0.85 * s)) + inner_dz * (1 - s) ** 1.5 + outer_dz * s**2
    half_h = 0.05 * (1 - 0.55 * s) + 0.012  # thick at the inner end, tapering out
    a = np.linspace(0, 2 * np.pi, BROW_NC, endpoint=False)
    xx = np.repeat(x[:, None], BROW_NC, 1)
    zz = z[:, None] + half_h[:, None] * np.sin(a)[None, :]
    lift = 0.02 + 0.02 * np.cos(a)[None, :]
    return on_face(xx, zz, np.broadcast_to(lift, xx.shape)).reshape(-1, 3)


def tube_faces(ns: int, nc: int, offset: int = 0) -> list[tuple[int, ...]]:
    """Quads of a tube of ``ns`` rings of ``nc`` points, with end caps."""
    faces: list[tuple[int, ...]] = []
    for i in range(ns - 1):
        for j in range(nc):
            a = offset + i * nc + j
            b = offset + i * nc + (j + 1) % nc
            faces.append((a, b, b + nc, a + nc))
    faces.append(tuple(offset + j for j in reversed(range(nc))))
    faces.append(tuple(offset + (ns - 1) * nc + j for j in range(nc)))
    return faces


#: brow_vertices keyword changes per ARKit brow shape, per side (+1 left, -1 right).
def brow_shape(name: str | None, side: int) -> dict[str, float]:
    """Keyword arguments of :func:`brow_vertices` for ARKit shape ``name`` on ``side``."""
    tag = "Left" if side > 0 else "Right"
    if name == f"browDown{tag}":
        return {"inner_dz": -0.17, "outer_dz": 0.02, "inner_dx": 0.04}
    if name == f"browOuterUp{tag}":
        return {"outer_dz": 0.14}
    if name == "browInnerUp":
        return {"inner_dz": 0.15, "outer_dz": -0.02}
    if name == f"noseSneer{tag}":
        return {"inner_dz": -0.05, "inner_dx": 0.02}
    return {}


# -- small round features: nose, blush, ears -------------------------------------


def disc_vertices(cx: float, cz: float, rx: float, rz: float, lift: float, dome: float,
                  n_ring: int = 6, n_seg: int = 24) -> NDArray:  # fmt: skip
    """A domed ellipse on the face: centre first, then rings outward."""
    pts = [on_face(np.array(cx), np.array(cz), lift + dome)[None, :]]
    for r in range(1, n_ring + 1):
        f = r / n_ring
        a = np.linspace(0, 2 * np.pi, n_seg, endpoint=False)
        x = cx + rx * f * np.cos(a)
        z = cz + rz * f * np.sin(a)
        pts.append(on_face(x, z, lift + dome * np.sqrt(max(1 - f * f, 0.0))))
    return np.concatenate(pts, axis=0)


def disc_faces(n_ring: int = 6, n_seg: int = 24, offset: int = 0) -> list[tuple[int, ...]]:
    faces: list[tuple[int, ...]] = []
    for j in range(n_seg):
        faces.append((offset, offset + 1 + (j + 1) % n_seg, offset + 1 + j))
    for r in range(1, n_ring):
        a0 = offset + 1 + (r - 1) * n_seg
        a1 = a0 + n_seg
        for j in range(n_seg):
            faces.append((a0 + j, a0 + (j + 1) % n_seg, a1 + (j + 1) % n_seg, a1 + j))
    return faces


NOSE = {"cx": 0.0, "cz": -0.17, "rx": 0.1, "rz": 0.08, "lift": 0.0, "dome": 0.11}
BLUSH = {"cz": -0.2, "rx": 0.14, "rz": 0.075, "lift": 0.006, "dome": 0.0}


def nose_params(name: str | None) -> dict[str, float]:
    p = dict(NOSE)
    if name == "noseSneerLeft":
        p.update(cz=p["cz"] + 0.035, cx=0.015, rx=p["rx"] * 1.12)
    elif name == "noseSneerRight":
        p.update(cz=p["cz"] + 0.035, cx=-0.015, rx=p["rx"] * 1.12)
    elif name in ("mouthSmileLeft", "mouthSmileRight"):
        p.update(rx=p["rx"] * 1.04)
    return p


def blush_params(side: int, name: str | None) -> dict[str, float]:
    tag = "Left" if side > 0 else "Right"
    p = dict(BLUSH, cx=side * 0.56)
    if name == f"cheekSquint{tag}" or name == f"mouthSmile{tag}":
        p.update(cz=p["cz"] + 0.06)
    elif name == "cheekPuff":
        p.update(rx=p["rx"] * 1.3, rz=p["rz"] * 1.3, cx=side * 0.6, lift=0.04)
    return p


# -- skin deformations shared by every vertex of the head mesh --------------------


def _smoothstep(x: NDArray) -> NDArray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def jaw_weight(p: NDArray) -> NDArray:
    """How much a head-mesh vertex follows the jaw: the lower front of the face."""
    z0 = MouthShape().z0
    width = 0.09 + 0.45 * p[:, 0] ** 2  # sharp under the lips, soft towards the ears
    return _smoothstep((z0 - 0.005 - p[:, 2]) / width) * _smoothstep((0.25 - p[:, 1]) / 0.6)


def deform(name: str | None, p: NDArray) -> NDArray:
    """The skin deformation of ARKit shape ``name`` at full weight, applied to points ``p``.

    Features ride on the skin: a shape key of the head is the parametric
    feature change (:data:`MOUTH_SHAPES`, :func:`brow_shape`...) followed by
    this deformation of every vertex, so the lower lip stays on the chin
    when the jaw drops.
    """
    out = p.copy()
    if name in ("jawOpen", "jawLeft", "jawRight", "jawForward", "tongueOut"):
        w = jaw_weight(p)
        d = {"jawOpen": (0.0, -0.02, -0.27), "jawLeft": (0.08, 0.0, 0.0), "jawRight": (-0.08, 0.0, 0.0),
             "jawForward": (0.0, -0.06, 0.0), "tongueOut": (0.0, 0.0, -0.06)}[name]  # fmt: skip
        out += w[:, None] * np.asarray(d)[None, :]
    elif name == "cheekPuff" or name in ("mouthSmileLeft", "mouthSmileRight"):
        sides = (1, -1) if name == "cheekPuff" else ((1,) if name.endswith("Left") else (-1,))
        for side in sides:
            g = np.exp(-(((p[:, 0] - side * 0.55) ** 2 + (p[:, 2] + 0.28) ** 2) / 0.22**2))
            g *= p[:, 1] < 0.2
            if name == "cheekPuff":
                nrm = p / np.linalg.norm(p, axis=1, keepdims=True)
                out += 0.12 * g[:, None] * nrm
            else:
                out[:, 2] += 0.035 * g
    return out
