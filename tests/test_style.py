"""stylize.style: the style distance's properties, and the fast features against tests/naive/style.py."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from curves.formats import read_take
from curves.model import Curve, Take
from stylize.style import FEATURES, ks_statistic, style_distance, style_features
from stylize.synthetic import load_database
from tests.naive import style as naive

LIVELINK = "livelinkface-jmtechart/MySlate_3_Jason_Millers_iPhone.csv"


@pytest.fixture(scope="module")
def noto(external):
    files = sorted((external / "noto-emoji-lottie").glob("*.json"))
    faces = sorted((external / "noto-emoji-lottie-faces").glob("*.json"))[:40]
    return [read_take(f) for f in files + faces]


def test_ks_statistic_is_the_naive_count():
    rng = np.random.default_rng(3)
    for _ in range(30):
        a = np.round(rng.normal(size=rng.integers(1, 30)), 1)  # ties within and across
        b = np.round(rng.normal(0.3, 1.2, size=rng.integers(1, 30)), 1)
        assert ks_statistic(a, b) == pytest.approx(naive.ks_statistic(a.tolist(), b.tolist()), abs=1e-12)


def test_features_are_the_naive_ones(noto):
    takes = [*noto[:6], *load_database().takes[:2]]
    fast = style_features(takes)
    slow: dict[str, list[float]] = {f: [] for f in FEATURES}
    for tk in takes:
        for c in tk.curves.values():
            for f, xs in naive.curve_features(c, tk.fps).items():
                slow[f] += xs
    for f in FEATURES:
        assert np.sort(fast[f]) == pytest.approx(np.sort(slow[f]), abs=1e-12), f
    lib = style_features(noto[6:12])
    assert style_distance(fast, lib)[0] == pytest.approx(
        naive.style_distance(slow, {f: lib[f].tolist() for f in FEATURES}), abs=1e-12
    )


def test_the_library_against_itself_is_zero_and_a_split_half_is_close(noto, external):
    lib = style_features(noto)
    assert style_distance(lib, lib)[0] == 0.0
    half_a, half_b = style_features(noto[0::2]), style_features(noto[1::2])
    close = style_distance(half_a, half_b)[0]
    mocap = style_distance(style_features([read_take(external / LIVELINK)]), lib)[0]
    assert close < 0.15 and mocap > 0.5 and mocap > 4 * close, (close, mocap)


def _dense(take: Take) -> Take:
    """Every curve sampled at every frame with linear keys: how mocap arrives."""
    out = {}
    for name, c in take.curves.items():
        if len(c) < 2:
            out[name] = c
            continue
        n = int(np.floor(c.end - c.start)) + 1
        out[name] = Curve.from_samples(name, c.evaluate(c.start + np.arange(n)), start=c.start)
    return Take(out, take.fps, take.rig, dict(take.meta))


def test_the_distance_grows_as_library_curves_become_mocap_like(noto):
    lib = style_features(noto)
    dense = [_dense(tk) for tk in noto]
    order = np.random.default_rng(0).permutation(len(noto))
    seen = []
    for q in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0):
        swap = set(order[: round(q * len(noto))].tolist())
        mixed = [dense[i] if i in swap else noto[i] for i in range(len(noto))]
        seen.append(style_distance(style_features(mixed), lib)[0])
    assert seen[0] == 0.0
    assert all(b > a for a, b in itertools.pairwise(seen)), seen
    assert seen[-1] > 0.5
