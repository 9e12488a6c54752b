"""Lottie: every Noto emoji loads; eases evaluate as After Effects does; holds; bad input; fuzzing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.errors import ToonfaceError
from curves.formats import read_take
from curves.formats.lottie import (
    MIN_WEIGHT,
    eased_curve,
    is_expression,
    lottie_layers,
    read_lottie,
    transform_curves,
)

NOTO = "noto-emoji-lottie"


def ae_value(kfs, t, d):
    """After Effects / lottie-web ease, written out: solve x(u) = tau densely, value = v0 + y(u) dv."""
    ts = [k["t"] for k in kfs]
    j = max(0, min(int(np.searchsorted(ts, t, side="right")) - 1, len(kfs) - 2))
    k0, k1 = kfs[j], kfs[j + 1]
    v0, v1 = k0["s"][d], k1["s"][d]
    if t <= ts[0]:
        return kfs[0]["s"][d]
    if t >= ts[-1]:
        return kfs[-1]["s"][d]
    if k0.get("h") == 1:
        return v0

    def comp(e, axis):
        a = e[axis]
        return a[d] if isinstance(a, list) and d < len(a) else (a[0] if isinstance(a, list) else a)

    ox, oy, ix, iy = comp(k0["o"], "x"), comp(k0["o"], "y"), comp(k0["i"], "x"), comp(k0["i"], "y")
    u = np.linspace(0, 1, 100001)
    x = 3 * (1 - u) ** 2 * u * ox + 3 * (1 - u) * u**2 * ix + u**3
    y = 3 * (1 - u) ** 2 * u * oy + 3 * (1 - u) * u**2 * iy + u**3
    tau = (t - ts[j]) / (ts[j + 1] - ts[j])
    return v0 + (v1 - v0) * np.interp(tau, x, y)


def test_every_noto_file_loads(external):
    files = sorted((external / NOTO).glob("*.json"))
    assert len(files) == 11
    for f in files:
        tk = read_take(f)
        assert tk.fps == 60.0 and len(tk.channels) >= 8 and tk.key_count >= 40, f.name
        assert tk.meta["lottie"]["properties"] >= 4
        kinds = {k.interpolation for c in tk.curves.values() for k in c.keys[:-1]}
        assert "bezier" in kinds, f.name


@pytest.mark.parametrize("name", ["1f600.json", "1f620.json"])
def test_eases_evaluate_as_after_effects(external, name):
    path = external / NOTO / name
    doc = json.loads(path.read_text())
    take = read_lottie(path)
    layer = next(
        ly for ly in doc["layers"] if ly["ks"]["p"].get("a") == 1 and "x" in ly["ks"]["p"]["k"][0]["o"]
    )
    kfs = layer["ks"]["p"]["k"]
    label = f"{layer['nm']}/transform/position.y"
    rng = np.random.default_rng(0)
    ts = rng.uniform(kfs[0]["t"], kfs[-1]["t"], 30)
    ref = np.array([ae_value(kfs, t, 1) for t in ts])
    np.testing.assert_allclose(take[label].evaluate(ts), ref, atol=1e-5 * (1 + np.abs(ref).max()))
    # 1f600 has eases whose handles overlap in time (o.x > i.x): the fold-free case that matters
    crossing = [k for k in kfs[:-1] if "o" in k and _x(k["o"]) > _x(k["i"])]
    assert crossing or name != "1f600.json"


def _x(e):
    x = e["x"]
    x = x[1] if isinstance(x, list) and len(x) > 1 else x
    return x[0] if isinstance(x, list) else x


def _doc(**kf_extra):
    kf = [
        {"t": 0, "s": [0, 10], "o": {"x": [0.3], "y": [0.0]}, "i": {"x": [0.7], "y": [1.0]}},
        {"t": 12, "s": [5, 20], "h": 1},
        {"t": 20, "s": [1, 0]},
    ]
    kf[0].update(kf_extra)
    return {"v": "5.8.1", "fr": 30, "ip": 0, "op": 30, "layers": [
        {"nm": "eyes", "ty": 4, "ks": {"p": {"a": 1, "k": kf}, "o": {"a": 0, "k": 100}}}]}  # fmt: skip


def test_hold_keys_ease_weights_and_names(tmp_path):
    p = tmp_path / "l.json"
    p.write_text(json.dumps(_doc()))
    tk = read_take(p)
    assert tk.channels == ["eyes/transform/position.x", "eyes/transform/position.y"] and tk.fps == 30
    x = tk["eyes/transform/position.x"]
    assert [k.interpolation for k in x] == ["bezier", "constant", "bezier"]
    assert x.keys[0].out_weight == pytest.approx(0.3) and x.keys[1].in_weight == pytest.approx(0.3)
    assert x.keys[0].out_slope == 0.0 and x.keys[1].in_slope == 0.0  # ease-in/ease-out: flat handles
    assert x.evaluate(16.0) == 5.0  # held
    assert x.evaluate(6.0) == pytest.approx(2.5)  # symmetric ease passes the middle at half time


def _one(k):
    return {"fr": 30, "layers": [{"nm": "a", "ks": {"r": {"a": 1, "k": k}}}]}


@pytest.mark.parametrize(
    "doc, what",
    [
        (
            _one([{"t": 5, "s": [0]}, {"t": 5, "s": [1]}]),
            "a/transform/rotation key 1: time 5 does not come after 5",
        ),
        (_one([{"t": 0, "s": ["x"]}]), "a/transform/rotation key 0: value 'x' is not a finite number"),
        (_one([{"s": [1]}]), "key 0: keyframe has no time"),
        (_one([{"t": 0, "s": [1]}, {"t": 2}]), "key 1: keyframe has no value"),
        (
            _one([{"t": 0, "s": [1], "o": {"x": []}, "i": {"x": 1, "y": 1}}, {"t": 2, "s": [0]}]),
            "ease o.x is empty",
        ),
        ({"fr": -1, "layers": []}, "frame rate fr -1 must be positive"),
        ({"fr": 30, "layers": {}}, "layers must be a list"),
    ],
)
def test_bad_lottie_names_property_and_key(tmp_path, doc, what):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(ToonfaceError, match=r"bad\.json") as e:
        read_take(p)
    assert what in str(e.value)


_leaf = (
    st.none()
    | st.booleans()
    | st.floats(allow_nan=False, width=32)
    | st.integers(-5, 50)
    | st.text(max_size=4)
)
_json = st.recursive(
    _leaf,
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.sampled_from([*"tsiohxyek", "a"]), kids, max_size=5)
    ),
    max_leaves=30,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(k=_json, fr=st.one_of(st.just(30), _json))
def test_fuzzed_lottie_raises_only_toonface_error(tmp_path, k, fr):
    doc = {"fr": fr, "layers": [{"nm": "a", "ks": {"p": {"a": 1, "k": k}, "r": k}, "shapes": [k]}]}
    p = tmp_path / "f.json"
    p.write_text(json.dumps(doc))
    try:
        read_take(p)
    except ToonfaceError:
        pass


def _bisect_ease(ox, oy, ix, iy, tau):
    """Lottie's time ease written out: solve x(u) = tau by bisection, return y(u)."""
    lo, hi = 0.0, 1.0
    for _ in range(100):
        u = 0.5 * (lo + hi)
        x = 3 * (1 - u) ** 2 * u * ox + 3 * (1 - u) * u**2 * ix + u**3
        lo, hi = (u, hi) if x < tau else (lo, u)
    u = 0.5 * (lo + hi)
    return 3 * (1 - u) ** 2 * u * oy + 3 * (1 - u) * u**2 * iy + u**3


def test_every_ease_becomes_the_exact_tangent():
    """o/i handles become weights o.x and 1 - i.x and slopes that put the handles where Lottie has them."""
    rng = np.random.default_rng(13)
    n = 60
    times = np.cumsum(rng.uniform(0.5, 30, n)).round(2)
    vals = rng.normal(0, 50, n)
    eases = [
        (rng.uniform(0, 1), rng.uniform(-0.6, 1.6), rng.uniform(0, 1), rng.uniform(-0.6, 1.6)) for _ in vals
    ]
    eases[3] = (0.0, 0.4, 1.0, 0.6)  # zero-length handles with a value offset (AE's vertical ease)
    eases[4] = (1.0, 0.0, 0.0, 1.0)  # handles reaching the far key
    kfs = [{"t": float(t), "s": [float(v)], "o": {"x": [e[0]], "y": [e[1]]}, "i": {"x": [e[2]], "y": [e[3]]}}
           for t, v, e in zip(times, vals, eases, strict=True)]  # fmt: skip
    curve = eased_curve("c", kfs, times.tolist(), vals.tolist(), "x.json")
    left, right = curve.handles()
    for j in range(n - 1):
        ox, oy, ix, iy = eases[j]
        d, dv = times[j + 1] - times[j], vals[j + 1] - vals[j]
        k0, k1 = curve.keys[j], curve.keys[j + 1]
        assert k0.interpolation == "bezier"
        assert k0.out_weight == max(ox, MIN_WEIGHT) and k1.in_weight == max(1.0 - ix, MIN_WEIGHT)
        # the handles sit at Lottie's control points (t + o.x D, v + o.y dv) and (t + i.x D, v + i.y dv)
        np.testing.assert_allclose(
            right[j], (times[j] + ox * d, vals[j] + oy * dv), rtol=0, atol=1e-9 * (1 + abs(dv))
        )
        np.testing.assert_allclose(
            left[j + 1], (times[j] + ix * d, vals[j] + iy * dv), rtol=0, atol=1e-9 * (1 + abs(dv))
        )
        taus = np.linspace(0.01, 0.99, 9)
        ref = [vals[j] + dv * _bisect_ease(ox, oy, ix, iy, tau) for tau in taus]
        # with o.x = 1, i.x = 0 the time curve is flat mid-segment (x ~ (u - 1/2)^3): the rounding of
        # frame times (~1e-14) moves u by its cube root there, so that segment gets a looser bound
        tol = 1e-4 if j == 4 else 1e-7
        np.testing.assert_allclose(curve.evaluate(times[j] + taus * d), ref, rtol=0, atol=tol * (1 + abs(dv)))


def test_lottie_layers_resolve_parents_precompositions_and_time():
    doc = {"fr": 30, "layers": [
        {"nm": "Null", "ind": 1, "ks": {}},
        {"nm": "face", "ind": 2, "parent": 1, "ty": 0, "refId": "pre", "st": 10, "sr": 2, "ks": {}},
    ], "assets": [{"id": "pre", "layers": [
        {"nm": "eyes", "ind": 1, "ks": {"o": {"a": 1, "k": [{"t": 0, "s": [100], "h": 1}, {"t": 5, "s": [0]}]}}},  # noqa: E501
        {"nm": "eyes", "ind": 2, "parent": 1, "ks": {}},
    ]}]}  # fmt: skip
    layers = lottie_layers(doc, "p.json")
    assert [ly.label for ly in layers] == ["Null", "face", "face/eyes", "face/eyes#2"]
    assert [ly.parent for ly in layers] == [None, 0, None, 2]
    assert [ly.container for ly in layers] == [None, None, 1, 1]
    assert (layers[2].offset, layers[2].stretch) == (10.0, 2.0)
    curves = transform_curves(layers[2], "p.json")
    assert list(curves) == ["transform/opacity"]
    assert curves["transform/opacity"].times.tolist() == [10.0, 20.0]  # 10 + 2 t
    assert read_lottie_dict(doc)["face/eyes/transform/opacity"].keys == curves["transform/opacity"].keys


def read_lottie_dict(doc):
    return read_lottie("p.json", data=doc).curves


def test_transform_curves_are_read_lotties(external):
    for name in ("1f620.json", "1f624.json"):
        path = external / NOTO / name
        doc = json.loads(path.read_text())
        full = read_lottie(path, data=doc).curves
        for layer in lottie_layers(doc, path):
            for sub, c in transform_curves(layer, path).items():
                assert full[f"{layer.label}/{sub}"].keys == c.keys


def test_expressions_are_counted_not_run(tmp_path):
    doc = _one([{"t": 0, "s": [0]}, {"t": 4, "s": [10]}])
    doc["layers"][0]["ks"]["r"]["x"] = "var $bm_rt; $bm_rt = time * 10;"
    p = tmp_path / "e.json"
    p.write_text(json.dumps(doc))
    tk = read_take(p)
    assert tk.meta["lottie"]["expressions_ignored"] == 1
    assert tk["a/transform/rotation"].values.tolist() == [0.0, 10.0]
    assert is_expression(doc["layers"][0]["ks"]["r"]) and not is_expression({"a": 0, "k": 1})
