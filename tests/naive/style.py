"""Style features and the Kolmogorov-Smirnov statistic, key by key: reference for stylize/style.py."""

from __future__ import annotations

import itertools


def ks_statistic(a, b):
    """sup_x |F_a(x) - F_b(x)|, with both empirical CDFs evaluated at every sample by counting."""
    best = 0.0
    for x in list(a) + list(b):
        fa = sum(1 for y in a if y <= x) / len(a)
        fb = sum(1 for y in b if y <= x) / len(b)
        best = max(best, abs(fa - fb))
    return best


def curve_features(curve, fps, hold=1e-3):
    """The features of one curve, by the definitions in stylize.style's docstring, key by key."""
    keys = curve.keys
    vals = [k.value for k in keys]
    rng = max(vals) - min(vals) if vals else 0.0
    tol = hold * rng if rng > 0 else 1e-12
    out = {f: [] for f in ("easing_out_x", "easing_out_y", "easing_in_x", "easing_in_y", "interval_s",
                           "hold", "whole_frame", "flat_extreme")}  # fmt: skip
    for k in keys:
        out["whole_frame"].append(1.0 if abs(k.time - round(k.time)) < 1e-6 else 0.0)
    for a, b in itertools.pairwise(keys):
        dt, dv = b.time - a.time, b.value - a.value
        flat_ends = abs(a.out_slope) * dt <= tol and abs(b.in_slope) * dt <= tol
        is_hold = a.interpolation == "constant" or (
            abs(dv) <= tol and (a.interpolation == "linear" or flat_ends)
        )
        out["interval_s"].append(dt / fps)
        out["hold"].append(1.0 if is_hold else 0.0)
        if is_hold or abs(dv) <= tol:
            continue
        if a.interpolation == "linear":
            x1, y1, x2, y2 = 1 / 3, 1 / 3, 2 / 3, 2 / 3
        else:
            x1, y1 = a.out_weight, a.out_slope * a.out_weight * dt / dv
            x2, y2 = 1 - b.in_weight, 1 - b.in_slope * b.in_weight * dt / dv
        for name, x in zip(
            ("easing_out_x", "easing_out_y", "easing_in_x", "easing_in_y"), (x1, y1, x2, y2), strict=True
        ):
            out[name].append(x)
    for i in range(1, len(keys) - 1):
        left, right = vals[i] - vals[i - 1], vals[i + 1] - vals[i]
        if left * right <= 0 and (abs(left) > tol or abs(right) > tol):
            dl, dr = keys[i].time - keys[i - 1].time, keys[i + 1].time - keys[i].time
            flat = abs(keys[i].in_slope) * dl <= tol and abs(keys[i].out_slope) * dr <= tol
            out["flat_extreme"].append(1.0 if flat else 0.0)
    return out


def style_distance(curves_features, library_features):
    """Mean KS over the features with a sample on either side (1 where only one side has any)."""
    stats = []
    for f in curves_features:
        a, b = curves_features[f], library_features[f]
        if not a and not b:
            continue
        stats.append(ks_statistic(a, b) if a and b else 1.0)
    return sum(stats) / len(stats) if stats else 0.0
