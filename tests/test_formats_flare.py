"""Flare: Teddy and Filip load with face channels; cubic eases evaluate as Flare's; holds; errors; fuzzing."""

from __future__ import annotations

import itertools
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.errors import ToonfaceError
from curves.formats.flare import CREDIT, read_flare

FLARE = "flare-2dimensions"
FILES = ["Teddy", "Filip", "Guss", "Chomper", "Joy", "TheJack", "smiley_switch"]
NUMERIC = {1: "posX", 2: "posY", 3: "scaleX", 4: "scaleY", 5: "rotation", 6: "opacity", 8: "length",
           26: "strokeWidth", 33: "strokeStart", 34: "strokeEnd", 35: "strokeOffset"}  # fmt: skip


# -- an independent walk of the binary layout, for the reference values ------------------
def _blocks(b, pos, end):
    while pos < end:
        kind, n = struct.unpack_from("<BI", b, pos)
        yield kind, pos + 5, pos + 5 + n
        pos += 5 + n


def _string(b, p):
    n = struct.unpack_from("<I", b, p)[0]
    return b[p + 4 : p + 4 + n].decode(), p + 4 + n


def raw_animations(path):
    """{animation: (fps, [(component, property name, [(seconds, interp, cubic, value)])])}."""
    b = path.read_bytes()
    out = {}
    for kind, s, e in _blocks(b, 9, len(b)):
        for _, s1, e1 in _blocks(b, s + 2, e) if kind == 115 else ():
            _, p = _string(b, s1)
            for k2, s2, e2 in _blocks(b, p + 41, e1):
                for _, s3, _e3 in _blocks(b, s2 + 2, e2) if k2 == 8 else ():
                    name, p = _string(b, s3)
                    fps, _, _, ncomp = struct.unpack_from("<BfBH", b, p)
                    p += 8
                    props = []
                    for _ in range(ncomp):
                        comp, nprop = struct.unpack_from("<HH", b, p)
                        p += 4
                        for _ in range(nprop):
                            ptype, n = struct.unpack_from("<BI", b, p)
                            q, p = p + 5, p + 5 + n
                            if ptype not in NUMERIC:
                                continue
                            keys = []
                            for _ in range(struct.unpack_from("<H", b, q)[0]):
                                t, interp = struct.unpack_from("<dB", b, q + 2)
                                q += 9
                                cubic = struct.unpack_from("<4f", b, q + 2) if interp == 2 else None
                                q += 16 if interp == 2 else 0
                                keys.append((t, interp, cubic, struct.unpack_from("<f", b, q + 2)[0]))
                                q += 4
                            props.append((comp, NUMERIC[ptype], keys))
                    out[name] = (fps, props)
    return out


def _bez(s, a1, a2):
    return 3 * (1 - s) ** 2 * s * a1 + 3 * (1 - s) * s**2 * a2 + s**3


def flare_ease(cubic, u):
    """Flare's cubic ease at normalized times u, solved directly: x(s) = u by bisection, then y(s)."""
    x1, y1, x2, y2 = cubic
    lo, hi = np.zeros_like(u), np.ones_like(u)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        below = _bez(mid, x1, x2) < u
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return _bez(0.5 * (lo + hi), y1, y2)


# -- synthetic files ----------------------------------------------------------------
def _blk(kind, payload):
    return struct.pack("<BI", kind, len(payload)) + payload


def _str(s):
    return struct.pack("<I", len(s.encode())) + s.encode()


def _key(t, value, interp=1, cubic=None, fmt="<f"):
    return (
        struct.pack("<dB", t, interp)
        + (struct.pack("<4f", *cubic) if interp == 2 else b"")
        + struct.pack(fmt, value)
    )


def _prop(kind, keys):
    return _blk(kind, struct.pack("<H", len(keys)) + b"".join(keys))


def make_flr(keyed, names=("mouth", "brow_L"), version=21, fps=60, animations=True):
    """A one-artboard file: nodes ``names`` (index 1...), one animation 'talk' keying ``keyed``."""
    comps = struct.pack("<H", len(names)) + b"".join(_blk(2, _str(n) + bytes(2 + 30)) for n in names)
    body = struct.pack("<H", len(keyed)) + b"".join(
        struct.pack("<HH", c, len(props)) + b"".join(props) for c, props in keyed
    )
    anim = _str("talk") + struct.pack("<BfB", fps, 1.5, 0) + body + struct.pack("<ff", 0, 1.5)
    board = _str("Artboard") + bytes(41) + _blk(1, comps)
    if animations:
        board += _blk(8, struct.pack("<H", 1) + _blk(7, anim))
    return b"FLARE" + struct.pack("<I", version) + _blk(115, struct.pack("<H", 1) + _blk(114, board))


# -- the shared characters -------------------------------------------------------------
def test_teddy_face_channels_and_key_counts(external):
    path = external / FLARE / "Teddy.flr"
    take = read_flare(path)
    counts = {"hands_down": 96, "hands_up": 167, "fail": 236, "test": 8, "success": 437, "idle": 262}
    assert take.meta["animations"] == list(counts) and take.meta["animation"] == "hands_down"
    assert take.fps == 60.0 and take.meta["format"] == "flare" and take.meta["version"] == 19
    assert take.meta["file"] == "Teddy.flr" and take.meta["credit"] == CREDIT
    merged = 0
    for name, n in counts.items():
        tk = read_flare(path, animation=name)
        assert tk.meta["animation"] == name and tk.key_count == n, name
        merged += tk.meta["flare"]["duplicate_keys_merged"]
    assert sum(counts.values()) + merged == 1215  # keys in the file; 9 repeat a key 2e-16 s later
    idle = read_flare(path, animation="idle")
    face = ("eyelid_top_left.posX", "eyelid_bottom_right.posY", "root_eyebrow_left.rotation",
            "root_eyebrow_right.posY", "eye_left.scaleY", "root_lib_bottom.posX", "tongue.posX")  # fmt: skip
    for ch in face:
        assert ch in idle.curves, ch
    assert {"pupil_left.posX", "pupil_right.posY"} <= set(read_flare(path, animation=4).curves)
    assert {"mouth.posY", "eyelid_bottom_left#207.posX"} <= set(read_flare(path, animation="fail").curves)
    # the idle blink: the lid closes in 3 frames (0.05 s), stays shut 10 frames and eases open
    lid = idle["eyelid_top_left.posX"]
    assert [k.time for k in lid.keys[1:5]] == [31.0, 34.0, 44.0, 50.0]
    assert [k.interpolation for k in lid.keys[1:4]] == ["bezier", "linear", "bezier"]
    np.testing.assert_allclose(lid.evaluate([31, 34, 39, 44, 50]), [7.265, -12.368, -12.368, -12.368, 7.265],
                               atol=1e-3)  # fmt: skip


def test_filip_face_channels(external):
    path = external / FLARE / "Filip.flr"
    take = read_flare(path, animation="idle")
    assert take.meta["animations"] == ["move_phone", "idle"] and take.meta["version"] == 18
    assert read_flare(path).key_count == 235 and take.key_count == 506
    for ch in ("eyebrow_left.rotation", "eyebrow_right.posY", "eye_right.scaleY", "pupil_left.posX",
               "pupil_right.posY", "mouth.posX", "eye_left.activeChild"):  # fmt: skip
        assert ch in take.curves, ch
    swap = take["eye_left.activeChild"]  # blinks swap the eye's solo child: held integer keys
    assert len(swap) == 14 and all(k.interpolation == "constant" for k in swap.keys)
    assert set(swap.values) <= {0.0, 1.0, 2.0, 3.0} and len(set(swap.values)) > 1


@pytest.mark.parametrize("name", FILES)
def test_cubic_eases_evaluate_as_flare(external, name):
    path = external / FLARE / f"{name}.flr"
    raw = raw_animations(path)
    assert list(raw) == read_flare(path).meta["animations"]
    checked = {"hold": 0, "linear": 0, "cubic": 0, "crossing": 0}
    u = np.linspace(0.0, 1.0, 41)[1:-1]
    for anim, (fps, props) in raw.items():
        take = read_flare(path, animation=anim)
        by_comp = {(c, lab.rsplit(".", 1)[1]): lab for lab, c in take.meta["flare"]["components"].items()}
        for comp, prop, keys in props:
            curve = take[by_comp[comp, prop]]
            for (t0, interp, cubic, v0), (t1, _, _, v1) in itertools.pairwise(keys):
                f0, f1 = t0 * fps, t1 * fps
                if f1 - f0 < 1e-6:
                    continue  # a repeated key
                if interp == 0:
                    ref, kind = np.full_like(u, v0), "hold"
                elif interp == 1 or (cubic[0] == cubic[1] and cubic[2] == cubic[3]):
                    ref, kind = v0 + (v1 - v0) * u, "linear"
                else:
                    ref, kind = v0 + (v1 - v0) * flare_ease(cubic, u), "cubic"
                    checked["crossing"] += cubic[0] > cubic[2]  # handles overlapping in time
                # exact (to rounding) but where a handle has no time length: its weight is 1e-9
                tol = 1e-8 if kind == "cubic" and (cubic[0] == 0 or cubic[2] == 1) else 1e-12
                got = curve.evaluate(f0 + u * (f1 - f0))
                np.testing.assert_allclose(
                    got, ref, rtol=0, atol=tol * (1 + abs(v1 - v0)), err_msg=curve.name
                )
                checked[kind] += 1
    assert checked["cubic"] > 5 and checked["crossing"] > 0, checked


def test_easing_mapping_is_exact(tmp_path):
    ease, overlap, vertical = (0.42, 0.0, 0.58, 1.0), (0.8, 0.1, 0.2, 0.9), (0.0, 0.5, 0.3, 1.0)
    keys = [_key(0.0, 1.0, 2, ease), _key(0.5, 3.0, 2, overlap), _key(1.0, -2.0, 2, vertical),
            _key(1.5, 0.0, 2, (0.25, 0.25, 0.75, 0.75)), _key(2.0, 4.0)]  # fmt: skip
    path = tmp_path / "ease.flr"
    path.write_bytes(make_flr([(2, [_prop(5, keys)])]))
    curve = read_flare(path)["brow_L.rotation"]
    f32 = [np.float32(c) for c in ease + overlap + vertical]
    k = curve.keys
    assert [x.time for x in k] == [0.0, 30.0, 60.0, 90.0, 120.0]
    # out tangent: weight x1, slope y1 dv / (x1 D);
    # the next key's in tangent: weight 1 - x2, slope (1 - y2) dv / ((1 - x2) D)
    for j, (x1, y1, x2, y2) in enumerate((f32[0:4], f32[4:8], f32[8:12])):
        dv = k[j + 1].value - k[j].value
        assert k[j].interpolation == "bezier" and k[j + 1].in_weight == pytest.approx(1 - x2, abs=1e-15)
        assert k[j + 1].in_slope == pytest.approx((1 - y2) * dv / ((1 - x2) * 30), rel=1e-12)
        if x1 > 0:
            assert k[j].out_weight == pytest.approx(x1, abs=1e-15)
            assert k[j].out_slope == pytest.approx(y1 * dv / (x1 * 30), rel=1e-12, abs=1e-15)
        else:  # a vertical handle: weight 1e-9, the same value offset y1 dv
            assert k[j].out_weight == 1e-9 and k[j].out_slope * 1e-9 * 30 == pytest.approx(y1 * dv)
    assert k[3].interpolation == "linear"  # x1 == y1 and x2 == y2: the runtime's linear ease
    u = np.linspace(0, 1, 201)
    for j, c in enumerate((f32[0:4], f32[4:8], f32[8:12])):
        ref = k[j].value + (k[j + 1].value - k[j].value) * flare_ease(c, u)
        tol = 1e-12 if c[0] > 0 else 1e-8  # the vertical handle's 1e-9 weight
        np.testing.assert_allclose(curve.evaluate(30 * j + 30 * u), ref, rtol=0, atol=tol)
    np.testing.assert_allclose(curve.evaluate(90 + 30 * u), 4 * u, atol=1e-12)


def test_hold_keys_stay_constant(tmp_path, external):
    keys = [_key(0.0, 5.0, 0), _key(0.5, 9.0, 1), _key(1.0, 1.0, 0), _key(1.25, 2.0, 2, (0.4, 0, 0.6, 1))]
    swaps = [struct.pack("<df", t, v) for t, v in ((0.0, 0.0), (0.2, 2.0), (0.3, 0.0))]
    path = tmp_path / "hold.flr"
    path.write_bytes(make_flr([(1, [_prop(2, keys), _prop(18, swaps)])]))
    take = read_flare(path)
    c = take["mouth.posY"]
    assert [k.interpolation for k in c.keys] == ["constant", "linear", "constant", "bezier"]
    t = np.linspace(0, 29.999, 50)
    assert np.all(c.evaluate(t) == 5.0) and c.evaluate(30.0) == 9.0 and c.evaluate(45.0) == 5.0
    assert np.all(c.evaluate(np.linspace(60, 74.999, 20)) == 1.0) and c.evaluate(75.0) == 2.0
    swap = take["mouth.activeChild"]
    assert np.all(swap.evaluate([0, 6, 11.9]) == 0) and swap.evaluate(12) == 2 and swap.evaluate(17) == 2
    # smiley_switch's mouth holds -0.5 for 23 frames, then 0.715
    mouth = read_flare(external / FLARE / "smiley_switch.flr")["Mouth.scaleY"]
    assert mouth.keys[0].interpolation == "constant"
    np.testing.assert_array_equal(mouth.evaluate(np.linspace(5, 27.99, 30)), np.float32(-0.5))


# -- errors ------------------------------------------------------------------------------
def _write(tmp_path, name, data):
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


GOOD = make_flr([(1, [_prop(1, [_key(0.0, 1.0), _key(1.0, 2.0)])])])


@pytest.mark.parametrize(
    "data, what",
    [
        (GOOD[:7], "truncated: header: version"),
        (GOOD[:12], "truncated"),
        (GOOD[: len(GOOD) // 2], "truncated"),
        (GOOD[:-1], "truncated"),
        (make_flr([(1, [_blk(1, struct.pack("<H", 3) + _key(0.0, 1.0))])]), "damaged: mouth.posX key 1"),
        (GOOD[:5] + struct.pack("<I", 99) + GOOD[9:], "unknown Flare version 99"),
        (GOOD[:5] + struct.pack("<I", 0) + GOOD[9:], "unknown Flare version 0"),
        (
            make_flr([(1, [_prop(7, [struct.pack("<dH", 0.0, 0)])])]),
            "keys no scalar property (only drawOrder)",
        ),
        (make_flr([]), "keys no scalar property"),
        (make_flr([], animations=False), "has no animations"),
        (make_flr([(5, [_prop(1, [_key(0.0, 1.0)])])]), "refers to component 5, the artboard has 2"),
        (make_flr([(1, [_prop(1, [_key(0.5, 1.0), _key(0.5, 2.0)])])]), "mouth.posX key 1: time 0.5 s"),
        (make_flr([(1, [_prop(1, [_key(0.0, 1.0)])])], fps=0), "has fps 0"),
        ('{"layers": [], "fr": 30}', "JSON that is not a Flare document"),
        ('{"version": 21, "artboards": []}', "Flare JSON export"),
        (b"PK\x03\x04 zip", "not a Flare file"),
    ],
)
def test_errors_name_the_file(tmp_path, data, what):
    path = _write(tmp_path, "bad.flr", data)
    with pytest.raises(ToonfaceError) as exc:
        read_flare(path)
    assert str(exc.value).startswith(str(path)) and what in str(exc.value)


def test_missing_animation_and_file(tmp_path, external):
    teddy = external / FLARE / "Teddy.flr"
    for bad in ("blink", 6, -1):
        with pytest.raises(ToonfaceError, match=r"Teddy\.flr: no animation .*'hands_down', 'hands_up'"):
            read_flare(teddy, animation=bad)
    with pytest.raises(ToonfaceError, match="file not found"):
        read_flare(tmp_path / "nope.flr")
    for n in (5, 9, 200, 40_000):  # the real file cut short
        with pytest.raises(ToonfaceError, match=r"Teddy\.flr: truncated"):
            read_flare(_write(tmp_path, "Teddy.flr", teddy.read_bytes()[:n]))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(0, len(GOOD)), pos=st.integers(0, len(GOOD) - 1), byte=st.integers(0, 255))
def test_fuzzed_flare_raises_only_toonface_error(tmp_path, cut, pos, byte):
    data = bytearray(make_flr([(1, [_prop(1, [_key(0.0, 1.0, 2, (0.4, 0, 0.6, 1)), _key(1.0, 2.0, 0)])]),
                               (2, [_prop(18, [struct.pack("<df", 0.0, 1.0)])])]))  # fmt: skip
    data[pos % len(data)] = byte
    path = _write(tmp_path, "fuzz.flr", bytes(data[: max(cut, 1)]) if cut < len(data) else bytes(data))
    try:
        take = read_flare(path)
    except ToonfaceError as exc:
        assert str(exc).startswith(str(path))
    else:
        assert take.curves and all(np.isfinite(c.values).all() for c in take.curves.values())
