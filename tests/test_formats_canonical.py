"""Canonical take JSON: lossless round trip, schema file, bad input, fuzzing."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.errors import ToonfaceError
from curves.formats import read_take, write_take
from curves.formats.canonical import read_canonical, take_to_json
from data_schema.take import SCHEMA_PATH, take_json_schema
from tests.test_model import rich_take


def test_round_trip_is_bit_exact(tmp_path):
    take = rich_take()
    out = write_take(take, tmp_path / "t.json")
    back = read_take(out)
    assert back.fps == take.fps and back.rig == take.rig and back.meta == take.meta
    assert back.channels == take.channels
    for name in take.channels:
        assert back[name].keys == take[name].keys  # dataclass equality: every field, exact floats


def test_committed_schema_equals_regenerated():
    committed = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    assert committed == take_json_schema(), "run: python -m data_schema.take"


def test_defaults_fill_in_for_omitted_fields(tmp_path):
    p = tmp_path / "hand.json"
    p.write_text(
        '{"format": "toonface-take", "fps": 30, "curves": [{"name": "a", "keys": '
        '[{"time": 0, "value": 1}, {"time": 5, "value": 2, "interpolation": "linear"}]}]}'
    )
    tk = read_canonical(p)
    assert tk.fps == 30.0 and [k.time for k in tk["a"]] == [0.0, 5.0]
    assert tk["a"].keys[0].in_weight == 1 / 3 and tk["a"].keys[0].tangent_type == "auto_clamped"


def _doc():
    return take_to_json(rich_take())


@pytest.mark.parametrize(
    "mutate, where",
    [
        (lambda d: d["curves"][0]["keys"][3].update(time=1.0), "channel 'jawOpen': key 3 at time 1 does not"),
        (lambda d: d["curves"][1]["keys"][2].update(value="0.5"), "channel 'headYaw', key 2, value"),
        (lambda d: d["curves"][0]["keys"][1].update(out_weight=-1.0), "key 1, out_weight"),
        (lambda d: d["curves"][0]["keys"][0].update(interpolation="cubic"), "key 0, interpolation"),
        (lambda d: d["curves"][1].update(name="jawOpen"), "appears twice"),
        (lambda d: d.update(fps=0), "fps"),
        (lambda d: d["curves"][0]["keys"][0].update(tangent="x"), "key 0, tangent"),
    ],
)
def test_bad_documents_name_channel_and_key(tmp_path, mutate, where):
    d = _doc()
    mutate(d)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ToonfaceError, match=r"bad\.json") as e:
        read_take(p)
    assert where in str(e.value)


def test_nan_truncated_and_foreign_json(tmp_path):
    text = json.dumps(_doc())
    p = tmp_path / "nan.json"
    p.write_text(text.replace('"value": 0.8', '"value": NaN', 1))
    with pytest.raises(ToonfaceError, match="NaN"):
        read_take(p)
    p.write_text(text[: len(text) // 2])
    with pytest.raises(ToonfaceError, match="not valid JSON at line"):
        read_take(p)
    p.write_text('{"hello": 1}')
    with pytest.raises(ToonfaceError, match="neither a toonface take"):
        read_take(p)
    with pytest.raises(ToonfaceError, match=r"unknown extension '\.xyz'"):
        read_take(tmp_path / "x.xyz")
    with pytest.raises(ToonfaceError, match="file not found"):
        read_take(tmp_path / "missing.json")


def test_failed_write_leaves_nothing(tmp_path):
    take = rich_take()
    take.meta["bad"] = object()
    with pytest.raises(ToonfaceError, match="cannot write"):
        write_take(take, tmp_path / "t.json")
    assert list(tmp_path.iterdir()) == []


_json = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False) | st.integers() | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=12), kids, max_size=5),
    max_leaves=25,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    doc=st.fixed_dictionaries(
        {"format": st.just("toonface-take")},
        optional={"fps": _json, "curves": _json | st.lists(st.fixed_dictionaries(
            {"name": _json, "keys": st.lists(st.dictionaries(
                st.sampled_from(["time", "value", "interpolation", "in_slope", "out_weight", "breakdown"]),
                _json, max_size=6), max_size=4)}), max_size=3), "meta": _json, "rig": _json},
    )
)  # fmt: skip
def test_fuzzed_documents_raise_only_toonface_error(tmp_path, doc):
    p = tmp_path / "f.json"
    p.write_text(json.dumps(doc))
    try:
        read_take(p)
    except ToonfaceError:
        pass


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(min_value=0, max_value=2000), junk=st.binary(max_size=8))
def test_fuzzed_bytes_raise_only_toonface_error(tmp_path, cut, junk):
    text = json.dumps(take_to_json(rich_take())).encode()
    p = tmp_path / "f.json"
    p.write_bytes(text[:cut] + junk + text[cut + len(junk) :])
    try:
        read_take(p)
    except ToonfaceError:
        pass


def test_written_file_has_ordinary_permissions(tmp_path):
    import os
    import stat

    mask = os.umask(0o022)
    os.umask(mask)
    out = write_take(rich_take(), tmp_path / "p.json")
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~mask  # not mkstemp's 0600
