"""The embedded example database and its seeded generator."""

from __future__ import annotations

import numpy as np
import pytest

from common.errors import ToonfaceError
from stylize.synthetic import CHANNELS, EMOTIONS, build_database, keyed_take, load_database, performance_take
from stylize.synthetic.generator import ROTATIONS


def test_channels_are_the_live_link_header_in_arkit_names(external):
    csv = external / "livelinkface-jmtechart" / "MySlate_3_Jason_Millers_iPhone.csv"
    header = csv.read_text().splitlines()[0].split(",")[2:]
    assert list(CHANNELS) == [h[:1].lower() + h[1:] for h in header]


def test_shipped_files_are_what_the_generator_makes():
    shipped = load_database()
    assert shipped.emotions == sorted(EMOTIONS)
    for a, b in zip(shipped.takes, build_database(), strict=True):
        assert a.meta["emotion"] == b.meta["emotion"] and a.fps == b.fps == 30
        assert a.duration == pytest.approx(30.0)
        assert list(a.curves) == list(CHANNELS)
        for name in CHANNELS:
            assert a[name].keys == b[name].keys, name


def test_keyed_takes_are_sparse_seeded_and_artist_like():
    a = keyed_take("happiness", 7, 12)
    assert keyed_take("happiness", 7, 12)["jawOpen"].keys == a["jawOpen"].keys
    assert keyed_take("happiness", 8, 12)["jawOpen"].keys != a["jawOpen"].keys
    n_frames = 12 * 30 + 1
    for name, c in a.curves.items():
        t = c.times
        assert np.all(t == np.round(t)) and t[0] == 0 and t[-1] == n_frames - 1  # whole frames
        assert len(c) < n_frames / 3  # sparse
        if name not in ROTATIONS:
            assert c.values.min() >= 0 and c.values.max() <= 1
    # holds: consecutive keys of equal value with flat tangents
    c = a["browInnerUp"]
    holds = sum(
        1 for k0, k1 in zip(c.keys, c.keys[1:], strict=False) if k0.value == k1.value and k0.out_slope == 0
    )
    assert holds >= 3
    # left/right pairs keyed together
    assert abs(len(a["mouthSmileLeft"]) - len(a["mouthSmileRight"])) <= 2


def test_performance_takes_are_dense_and_jittery():
    p = performance_take("anger", 3, 4.0)
    assert p.fps == 60 and list(p.curves) == list(CHANNELS)
    for c in p.curves.values():
        assert len(c) == 241 and np.all(np.diff(c.times) == 1.0)
        assert np.all(np.isfinite(c.values))
    v = p["browDownLeft"].values
    assert np.std(np.diff(v, 2)) > 1e-3  # tracker jitter, not a smooth spline


def test_bad_generator_input():
    with pytest.raises(ToonfaceError, match="emotion"):
        keyed_take("sadness", 0, 5)
    with pytest.raises(ToonfaceError, match="seconds"):
        performance_take("anger", 0, 0.2)
