"""Lottie: every Noto emoji loads; eases evaluate as After Effects does; holds; bad input; fuzzing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.errors import ToonfaceError
from curves.formats import read_take
from curves.formats.lottie import read_lottie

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
