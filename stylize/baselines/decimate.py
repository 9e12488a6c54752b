"""Blender's Graph Editor Decimate as a baseline: the mocap reduced by the tool an animator has at hand.

:func:`decimate_takes` sends every take's channels, sampled at every frame,
to one Blender child process (:mod:`stylize.baselines.blender_child`), which
keys them as Blender keys a value (Bezier, auto-clamped), runs Decimate per
channel (RATIO to ``keys`` keys, or ERROR with an error margin) and returns
the kept keys as Blender's arrays; :func:`curves.fcurves.curve_from_fcurve`
turns them into curves.  The curves evaluate as Blender's ``FCurve.evaluate``
does (``tests/test_blender_eval.py``), so the deviation a report gives is the
one Blender shows.  ``tests/test_baselines.py`` checks the key counts and
that the decimated curves follow the mocap.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from common.errors import ToonfaceError
from curves.fcurves import curve_from_fcurve
from curves.model import Curve, Take

__all__ = ["decimate_takes", "per_channel_keys"]

Targets = int | Mapping[str, int] | None


def per_channel_keys(take: Take, keys: Targets, source: str = "") -> dict[str, int] | None:
    """``keys`` as a count per channel of ``take``, checked against its keys (None: error mode).

    A channel missing from a mapping keeps all its keys.  Asking a channel for
    more keys than the take has there is an error naming the channel.
    """
    if keys is None:
        return None
    where = f"{source}: " if source else ""
    out = {}
    for name, curve in take.curves.items():
        n = keys if isinstance(keys, int) else keys.get(name, len(curve))
        if n > len(curve):
            raise ToonfaceError(
                f"{where}--keys {n} for channel {name!r}, which has only {len(curve)} keys in the take"
            )
        out[name] = int(n)
    if isinstance(keys, Mapping):
        unknown = sorted(set(keys) - set(take.curves))
        if unknown:
            raise ToonfaceError(f"{where}the key counts name channel {unknown[0]!r}, which the take lacks")
    return out


def _dense(curve: Curve) -> dict[str, list[float]]:
    n = round(curve.end - curve.start) + 1
    t = curve.start + np.arange(n, dtype=float)
    return {"t": t.tolist(), "v": curve.evaluate(t).tolist()}


def decimate_takes(
    takes: Sequence[Take],
    keys: Sequence[Targets],
    errors: Sequence[float | None] | float | None = None,
    timeout: float = 600.0,
) -> list[Take]:
    """Every take decimated in one Blender child: to ``keys[i]`` per channel, or to ``errors[i]``.

    ``keys[i]`` is an int (every channel), a ``{channel: keys}`` mapping, or
    None when ``errors[i]`` (the Graph Editor's error margin, channel units) is
    given; one ``errors`` value applies to every take.
    """
    if errors is None or isinstance(errors, (int, float)):
        errors = [errors] * len(takes)
    jobs = []
    for take, k, error in zip(takes, keys, errors, strict=True):
        targets = per_channel_keys(take, k, str(take.meta.get("source", "")))
        if targets is None and error is None:
            raise ToonfaceError(
                "decimate needs a key count (--keys, --keys-like) or an error margin (--error)"
            )
        jobs.append(
            {"curves": {n: _dense(c) for n, c in take.curves.items()}, "keys": targets, "error": error}
        )
    with tempfile.TemporaryDirectory(prefix="toonface-decimate-") as tmp:
        job_path, out_path = Path(tmp) / "job.json", Path(tmp) / "out.json"
        job_path.write_text(json.dumps(jobs), encoding="utf-8")
        cmd = [sys.executable, "-m", "stylize.baselines.blender_child", str(job_path), str(out_path)]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise ToonfaceError(f"Blender's Decimate did not finish within {timeout:g} s") from None
        if proc.returncode != 0 or not out_path.is_file():
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            if "No module named 'bpy'" in proc.stderr:
                last = "bpy is not installed (pip install 'toonface[render]')"
            raise ToonfaceError(f"Blender's Decimate failed: {last}")
        results = json.loads(out_path.read_text(encoding="utf-8"))
    out = []
    for take, arrays in zip(takes, results, strict=True):
        curves = {
            name: curve_from_fcurve(
                name,
                np.asarray(a["co"]),
                np.asarray(a["handle_left"]),
                np.asarray(a["handle_right"]),
                a["interpolation"],
                a["handle_types"],
            )
            for name, a in arrays.items()
        }
        out.append(Take(curves, take.fps, take.rig, dict(take.meta)))
    return out
