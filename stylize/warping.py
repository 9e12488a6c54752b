"""Curve warping (paper, section "Curve Warping").

Each matched span of the motion curve is replaced by the example segment's
keys: key times follow the match's time map (uniform for distance and SAX,
the Viterbi correspondence for HMM), and values are warped so that the
segment meets the motion curve with the paper's endpoint constraints

    p(r*) = w(p(r*)),  p(r* + n(s) - 1) = w(p(r* + n(s) - 1))       (values)
    p'(r*) = w'(p(r*)), p'(r* + n(s) - 1) = w'(p(r* + n(s) - 1))    (tangents)

i.e. C1 continuity at every join.  The warp adds to the segment the
deviation offset h(t) that solves the 1-D Laplace ("Poisson-like")
interpolation of the value deviations at both ends: linear in 1-D
(h'' = 0), applied key by key (value += h, both slopes += h'), so the
artist's keys, eases and holds are kept.  Then the tangent constraints set
the two end keys' slopes to the performer's, which changes only the first
and last Bezier interval of the segment.  (A cubic Hermite spread of the
tangent deviation over the whole span, which we tried first, bends long
segments far from both curves.)

Amplitude
    ``amplitude="keep"`` keeps the artist's amplitude (only the offset h);
    ``"fit"`` first maps the segment by the least-squares gain and offset onto
    the span (gain clamped to ``gain_limits``), which a scale-free match
    (SAX, HMM) needs.

Gaps (the paper deletes uncovered points; it does not say how the curve is
closed)
    :mod:`stylize.bridging` closes every span no segment matched, its ends
    the performer's value and tangent (so the joins stay C1).

Style
    The artist's flat keys (an extreme or a hold keyed flat) stay flat under
    the offset (``keep_flat``), and a whole-frame library's keys land on whole
    frames (``whole_frames``), so the output keeps the library's eases, holds
    and timing grid (measured by :mod:`stylize.style`).

Bounds
    ``bounds="auto"``: when the mocap channel stays within [0, 1] (a
    blendshape weight), keys are kept within [0, 1]: a key the warp pushed
    outside is put on the bound with flat tangents, as an animator keys a
    shape at rest or full on; ``None`` leaves values alone.

Quality guards (:func:`assemble`)
    A match whose warped keys still stray far from the mocap is dropped and
    bridged: by RMS over its span (``reject``) or anywhere by more than
    ``max_miss`` channel units from the raw mocap; handles that would
    overshoot their interval are shortened with their direction kept
    (``overshoot``, :func:`guard_handles`), before those checks.

Output keys carry explicit tangents (``tangent_type`` "aligned"), so that a
DCC tool does not recompute warped slopes as auto tangents.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from common.errors import ToonfaceError
from curves.model import Curve, Key
from stylize.bridging import BridgeStyle, bridge_gap, quick_samples
from stylize.motion import MotionCurve
from stylize.queries import Match


def _time_mapped(match: Match, t0: float) -> list[Key]:
    """The segment's keys placed on the span: times by the match's time map, slopes rescaled."""
    keys = match.segment.keys
    tau = np.array([k.time for k in keys])
    f = np.interp(tau, match.example_times, match.motion_samples)
    f[0], f[-1] = match.start, match.end
    rate = np.gradient(f, tau) if tau.size > 2 else np.full(tau.size, (f[-1] - f[0]) / (tau[-1] - tau[0]))
    out = []
    for k, fk, a in zip(keys, f, rate, strict=True):
        out.append(
            Key(
                t0 + float(fk),
                k.value,
                k.interpolation,
                k.in_slope / a,
                k.out_slope / a,
                k.in_weight,
                k.out_weight,
                k.tangent_type,
                k.breakdown,
            )
        )
    return out


def warp_segment(
    match: Match,
    motion: MotionCurve,
    *,
    amplitude: str = "keep",
    gain_limits: tuple[float, float] = (0.25, 4.0),
    keep_flat: bool = True,
    whole_frames: bool = True,
) -> list[Key]:
    """The keys that replace ``motion`` on ``match``'s span (module docstring).

    Returns keys in take frames, the first at ``match.start`` and the last at
    ``match.end``, each end with the smoothed mocap's value and slope.
    ``keep_flat``: an artist's flat key (both slopes 0: an extreme or a hold,
    keyed flat) stays flat under the offset, which then moves only its value.
    ``whole_frames``: inner keys land on the nearest whole frame where the
    artist's keys were on whole frames, as keys are in a DCC tool (a key that
    would land on its neighbour's frame keeps its time).
    """
    if amplitude not in ("keep", "fit"):
        raise ToonfaceError(f"unknown amplitude {amplitude!r} (use keep or fit)")
    t0 = motion.start
    keys = _time_mapped(match, t0)
    # Join intervals must be Bezier: a linear or constant interval ignores tangents.
    keys[0] = replace(keys[0], interpolation="bezier")
    keys[-2] = replace(keys[-2], interpolation="bezier")
    s, e = match.start, match.end
    target = motion.smooth
    if amplitude == "fit":
        w = quick_samples(keys, t0 + np.arange(s, e + 1.0))
        var = float(np.var(w))
        g = 1.0
        if var > 1e-12 * max(motion.range, 1e-12) ** 2:
            g = float(np.mean((w - w.mean()) * (target[s : e + 1] - target[s : e + 1].mean())) / var)
            g = min(max(g, gain_limits[0]), gain_limits[1])
        c = float(target[s : e + 1].mean() - g * w.mean())
        keys = [
            Key(
                k.time,
                g * k.value + c,
                k.interpolation,
                g * k.in_slope,
                g * k.out_slope,
                k.in_weight,
                k.out_weight,
                k.tangent_type,
                k.breakdown,
            )
            for k in keys
        ]
    length = float(e - s)
    d0 = target[s] - keys[0].value
    d1 = target[e] - keys[-1].value
    ft = np.array([k.time - t0 for k in keys])
    h = d0 + (d1 - d0) * (ft - s) / length
    dh = (d1 - d0) / length
    out = []
    for k, hk in zip(keys, h, strict=True):
        flat = keep_flat and k.in_slope == 0.0 and k.out_slope == 0.0
        out.append(
            Key(
                k.time,
                k.value + float(hk),
                k.interpolation,
                0.0 if flat else k.in_slope + dh,
                0.0 if flat else k.out_slope + dh,
                k.in_weight,
                k.out_weight,
                "flat" if flat else "aligned",
                k.breakdown,
            )
        )
    if whole_frames and all(abs(k.time - round(k.time)) < 1e-6 for k in match.segment.keys):
        out = _on_whole_frames(out)
    # Exact ends (no rounding drift): the performer's value and tangent.
    out[0] = replace(
        out[0],
        time=t0 + s,
        value=float(target[s]),
        out_slope=float(motion.slope[s]),
        in_slope=float(motion.slope[s]),
    )
    out[-1] = replace(
        out[-1],
        time=t0 + e,
        value=float(target[e]),
        in_slope=float(motion.slope[e]),
        out_slope=float(motion.slope[e]),
    )
    return out


def _on_whole_frames(keys: list[Key]) -> list[Key]:
    """Inner keys moved to the nearest whole frame, where that keeps the times increasing."""
    out = list(keys)
    for i in range(1, len(out) - 1):
        t = float(round(out[i].time))
        if out[i - 1].time < t < out[i + 1].time:
            out[i] = replace(out[i], time=t)
    return out


def _merge(left: Key, right: Key) -> Key:
    """One key where two runs join: the in side of ``left``, the out side of ``right``."""
    return replace(right, in_slope=left.in_slope, in_weight=left.in_weight)


def within_bounds(keys: list[Key], lo: float, hi: float) -> list[Key]:
    """Keys outside [lo, hi] moved onto the bound with flat tangents."""
    out = []
    for k in keys:
        if k.value < lo or k.value > hi:
            k = replace(k, value=min(max(k.value, lo), hi), in_slope=0.0, out_slope=0.0)
        out.append(k)
    return out


def guard_handles(keys: list[Key], limit_floor: float) -> list[Key]:
    """Shorten handles that rise higher than their interval's value change.

    A handle's height is ``|slope| * weight * interval``; where it exceeds
    ``max(|v1 - v0|, limit_floor)`` the handle is shortened to that height.
    Its direction (the slope) is kept, so continuity of the tangent at the
    key is too; only the overshoot goes (Blender's and Maya's clamped
    tangents do the same to auto handles).
    """
    out = list(keys)
    for i in range(len(out) - 1):
        k0, k1 = out[i], out[i + 1]
        if k0.interpolation != "bezier":
            continue
        d = k1.time - k0.time
        limit = max(abs(k1.value - k0.value), limit_floor)
        if abs(k0.out_slope) * k0.out_weight * d > limit:
            out[i] = replace(k0, out_weight=max(limit / (abs(k0.out_slope) * d), 1e-3))
        if abs(k1.in_slope) * k1.in_weight * d > limit:
            out[i + 1] = replace(k1, in_weight=max(limit / (abs(k1.in_slope) * d), 1e-3))
    return out


def assemble(
    motion: MotionCurve,
    matches: Sequence[Match],
    *,
    amplitude: str = "keep",
    gap_tolerance: float | None = None,
    gain_limits: tuple[float, float] = (0.25, 4.0),
    bounds: str | None = "auto",
    reject: float | None = 0.15,
    overshoot: float | None = 0.05,
    max_miss: float | None = None,
    keep_flat: bool = False,
    whole_frames: bool = False,
    bridge_idiom: str = "performer",
    style: BridgeStyle | None = None,
) -> tuple[Curve, list[Match]]:
    """The stylized curve: warped segments on their spans, bridges in between.

    Parameters
    ----------
    reject : float, optional
        A match whose warped keys stray from the smoothed mocap on its span
        by more than ``reject * range`` (RMS) is dropped and its span bridged
        instead: a last check after amplitude fitting and warping, which a
        scale-free (SAX) match needs most.  None keeps every match.
    overshoot : float, optional
        :func:`guard_handles` with a floor of ``overshoot * range``; None
        leaves handles as warped.
    max_miss : float, optional
        A match whose warped keys stray anywhere on its span more than this
        (channel units) from the smoothed mocap is dropped and bridged: no
        large local miss.  None keeps them.
    keep_flat, whole_frames
        :func:`warp_segment`'s; ``bridge_idiom``, ``style``: :func:`bridge_gap`'s.

    Returns
    -------
    (Curve, list of Match)
        The curve and the matches it kept.
    """
    if bounds not in (None, "auto"):
        raise ToonfaceError(f"unknown bounds {bounds!r} (use auto or None)")
    blend = bounds == "auto" and motion.p.min() >= 0.0 and motion.p.max() <= 1.0
    warped: list[tuple[Match, list[Key]]] = []
    for m in sorted(matches, key=lambda m: m.start):
        keys = warp_segment(
            m,
            motion,
            amplitude=amplitude,
            gain_limits=gain_limits,
            keep_flat=keep_flat,
            whole_frames=whole_frames,
        )
        if blend:
            keys = within_bounds(keys, 0.0, 1.0)
        if overshoot is not None:  # the handles as they will be, before the checks
            keys = guard_handles(keys, overshoot * motion.range)
        if reject is not None or max_miss is not None:
            w = quick_samples(keys, motion.start + np.arange(m.start, m.end + 1.0))
            d = w - motion.smooth[m.start : m.end + 1]
            if reject is not None and float(np.sqrt(np.mean(d**2))) > reject * motion.range:
                continue
            raw = w - motion.p[m.start : m.end + 1]
            if max_miss is not None and float(np.abs(raw).max()) > max_miss:
                continue
        warped.append((m, keys))
    runs: list[list[Key]] = []
    pos = 0
    for m, keys in warped:
        if m.start > pos:
            runs.append(bridge_gap(motion, pos, m.start, gap_tolerance, bridge_idiom, max_miss, style))
        runs.append(keys)
        pos = m.end
    if pos < motion.n - 1 or not runs:
        runs.append(bridge_gap(motion, pos, motion.n - 1, gap_tolerance, bridge_idiom, max_miss, style))
    if blend:
        runs = [within_bounds(r, 0.0, 1.0) for r in runs]
    keys_out: list[Key] = []
    for run in runs:
        if keys_out and abs(keys_out[-1].time - run[0].time) < 1e-9:
            keys_out[-1] = _merge(keys_out[-1], run[0])
            keys_out.extend(run[1:])
        else:
            keys_out.extend(run)
    if overshoot is not None:
        keys_out = guard_handles(keys_out, overshoot * motion.range)
    return Curve(motion.name, keys_out), [m for m, _ in warped]
