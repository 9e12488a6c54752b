"""What a library bridge takes from the library of the run: holds, handle weights, key spacing.

Each property can fail: a still stretch that is not keyed as a hold, a hold
that misses the mocap by more than its tolerance, a bridge whose handles are
not the library's (or are the same for two libraries), tolerance keys closer
than the library's spacing.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from common.errors import ToonfaceError
from curves.model import NONWEIGHTED, Curve, Database, Key, Take
from stylize.bridging import BridgeStyle, bridge_style, handle_pair, library_bridge, still_spans
from stylize.motion import motion_curve
from stylize.params import Params
from stylize.pipeline import stylize
from stylize.style import style_features

FPS = 60.0


def _dense(values: np.ndarray, name: str = "jawOpen") -> Curve:
    return Curve(name, [Key(float(i), float(v), "linear") for i, v in enumerate(values)])


def _plateau_take(noise: float = 0.004, seed: int = 0) -> np.ndarray:
    """Up, nearly still for 40 frames (small tracker noise), down, then up again."""
    rng = np.random.default_rng(seed)
    up = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, 30))  # 0 -> 1
    still = np.ones(40) + rng.normal(0, noise, 40)
    down = 0.5 + 0.5 * np.cos(np.linspace(0, np.pi, 30))  # 1 -> 0
    return np.concatenate([np.zeros(10), up, still, down, 0.6 * up, np.full(10, 0.6)])


def _library(w_out: float, w_in: float, dt: float = 12.0) -> list[Take]:
    """A one-curve library whose moving intervals all carry the handle weights (w_out, w_in)."""
    keys = []
    for i, v in enumerate([0.0, 1.0, 0.2, 0.8, 0.0, 0.5]):
        keys.append(Key(i * dt, v, "bezier", 0.0, 0.0, w_in, w_out))
    return [Take({"jawOpen": Curve("jawOpen", keys)}, fps=FPS)]


def test_a_still_stretch_is_keyed_as_a_hold_within_its_tolerance():
    motion = motion_curve(_dense(_plateau_take()), FPS)
    tol = 0.05 * motion.range
    style = BridgeStyle(hold_tolerance=0.03, hold_frames=9)
    keys = library_bridge(motion, 0, motion.n - 1, tol, max_miss=0.1, style=style)
    c = Curve("b", keys)
    holds = [
        (k0, k1)
        for k0, k1 in itertools.pairwise(keys)
        if k0.value == k1.value and k0.out_slope == 0.0 and k1.in_slope == 0.0 and k1.time - k0.time >= 9
    ]
    assert holds, "the still stretch (frames 40-79) is not keyed as a hold"
    k0, k1 = max(holds, key=lambda h: h[1].time - h[0].time)
    assert k0.time <= 45 and k1.time >= 74  # it covers most of the still stretch
    frames = np.arange(k0.time, k1.time + 1)
    v = c.evaluate(frames)
    assert np.ptp(v) == pytest.approx(0.0, abs=1e-12)  # held: one value
    i = frames.astype(int)
    assert np.abs(v - motion.smooth[i]).max() <= 0.03 * motion.range + 1e-12
    assert np.abs(v - motion.p[i]).max() <= 0.1
    # outside the holds the bridge keeps its tolerance
    dev = np.abs(c.evaluate(np.arange(motion.n, dtype=float)) - motion.smooth)
    dev[int(k0.time) : int(k1.time) + 1] = 0.0
    assert dev.max() <= tol * 1.02


def test_a_moving_stretch_is_not_a_hold_and_every_hold_found_is_still():
    ramp = motion_curve(_dense(np.linspace(0.0, 1.0, 120)), FPS)
    assert still_spans(ramp, 0, ramp.n - 1, 0.01 * ramp.range, 9) == []
    motion = motion_curve(_dense(_plateau_take(noise=0.01, seed=3)), FPS)
    tol = 0.02 * motion.range
    spans = still_spans(motion, 0, motion.n - 1, tol, 9, max_miss=0.03, clear=3)
    assert spans
    for j0, j1, v in spans:
        assert j1 - j0 + 1 >= 9 and 3 <= j0 and j1 <= motion.n - 1 - 3
        assert np.abs(motion.smooth[j0 : j1 + 1] - v).max() <= tol + 1e-12
        assert np.abs(motion.p[j0 : j1 + 1] - v).max() <= 0.03 + 1e-12


def test_bridge_handles_are_the_librarys_own_and_differ_between_libraries():
    motion = motion_curve(_dense(_plateau_take()), FPS)
    tol = 0.05 * motion.range
    got = {}
    for name, (w_out, w_in) in {"A": (0.167, 0.5), "B": (0.6, 0.25)}.items():
        style = bridge_style(_library(w_out, w_in), FPS, handles="library")
        assert style.handles is not None
        assert np.allclose(style.handles, [w_out, w_in])
        keys = library_bridge(motion, 0, motion.n - 1, tol, style=style)
        inner = [(k0.out_weight, k1.in_weight) for k0, k1 in itertools.pairwise(keys)]
        assert inner and all(np.allclose(w, (w_out, w_in)) for w in inner)
        c = Curve("b", keys)
        dev = np.abs(c.evaluate(np.arange(motion.n, dtype=float)) - motion.smooth)
        assert dev.max() <= tol * 1.02
        got[name] = inner
    assert got["A"] != got["B"]
    assert handle_pair(None, 12.0) == (NONWEIGHTED, NONWEIGHTED)


def test_handle_pairs_spread_over_the_librarys_distribution():
    lib = _library(0.2, 0.3) + _library(0.8, 0.7)
    style = bridge_style(lib, FPS, handles="library")
    picks = np.array([handle_pair(style, float(t))[0] for t in range(200)])
    feats = style_features(lib)
    assert set(np.round(picks, 6)) == set(np.round(feats["easing_out_x"], 6))
    assert abs(np.mean(picks == 0.2) - 0.5) < 0.05  # each half of the library about half the time


def test_library_spacing_keeps_tolerance_keys_apart():
    lib = _library(NONWEIGHTED, NONWEIGHTED, dt=12.0)  # every interval 0.2 s = 12 frames at 60 fps
    style = bridge_style(lib, FPS, spacing="library")
    assert style.spacing == 12
    assert bridge_style(lib, FPS).spacing == 3
    rng = np.random.default_rng(1)
    y = np.cumsum(rng.normal(0, 0.02, 240))
    motion = motion_curve(_dense(y), FPS)
    keys = library_bridge(motion, 0, motion.n - 1, 0.02 * motion.range, style=style)
    t = np.array([k.time for k in keys])
    for k in keys:
        if k.breakdown:
            others = t[t != k.time]
            assert np.min(np.abs(others - k.time)) >= 12


def test_the_pipeline_learns_the_bridge_style_from_the_database_of_the_run():
    take = Take({"jawOpen": _dense(_plateau_take())}, fps=FPS)
    outs = {}
    for name, (w_out, w_in) in {"A": (0.167, 0.5), "B": (0.6, 0.25)}.items():
        out, _ = stylize(take, Database(_library(w_out, w_in)), "bridge", mirror=None)
        outs[name] = [k.out_weight for k in out["jawOpen"].keys[:-1]]
    assert outs["A"] != outs["B"]
    off, _ = stylize(  # overshoot=None: no handle shortened after bridging
        take,
        Database(_library(0.6, 0.25)),
        "bridge",
        bridge_handles="nonweighted",
        hold_tolerance=None,
        overshoot=None,
    )
    inner = off["jawOpen"].keys
    assert all(k.out_weight == NONWEIGHTED and k.in_weight == NONWEIGHTED for k in inner)


@pytest.mark.parametrize(
    "bad",
    [
        {"bridge_handles": "artist"},
        {"bridge_spacing": "wide"},
        {"hold_tolerance": 0.0},
        {"hold_tolerance": float("nan")},
        {"hold_seconds": 0.0},
    ],
)
def test_bridge_style_parameters_are_checked(bad):
    with pytest.raises(ToonfaceError, match=next(iter(bad))):
        Params(**bad).validate()


def test_the_command_line_offers_the_bridge_style_with_the_params_defaults():
    from stylize.cli import build_parser

    base = ["--take", "t.csv", "--out", "o.json"]
    d = Params()
    a = build_parser().parse_args(base)
    assert (a.bridge_handles, a.hold_tolerance, a.hold_seconds, a.bridge_spacing) == (
        d.bridge_handles,
        d.hold_tolerance,
        d.hold_seconds,
        d.bridge_spacing,
    )
    off = ["--bridge-handles", "nonweighted", "--hold-tolerance", "none", "--bridge-spacing", "frames"]
    a = build_parser().parse_args(base + off)
    assert (a.bridge_handles, a.hold_tolerance, a.bridge_spacing) == ("nonweighted", None, "frames")
