"""glTF key counts: a sparse take stays sparse in the file, and the file's own count is what is reported."""

from __future__ import annotations

import json

import numpy as np
import pygltflib
import pytest

from curves.formats import read_take, write_take
from curves.formats._gltf_spline import BAKE_TOL, GROUP_SLACK, group_by_times, sampler_times
from curves.formats.gltf import read_gltf
from curves.model import Curve, Key, Take
from protocol.cli import main as toonface

TAKE = "livelinkface-jmtechart/MySlate_3_Jason_Millers_iPhone.csv"


def file_keys(path) -> tuple[int, int]:
    """(keys the file stores, meshes): every sampler's key times x the curves it drives, read directly."""
    g = pygltflib.GLTF2().load(str(path))
    total = 0
    for ch in g.animations[0].channels:
        n = g.accessors[g.animations[0].samplers[ch.sampler].input].count
        if ch.target.path == "weights":
            total += n * len(g.meshes[g.nodes[ch.target.node].mesh].primitives[0].targets)
        else:
            total += n * {"translation": 3, "rotation": 4, "scale": 3}[ch.target.path]
    return total, len(g.meshes)


def sparse_take(n_channels=12, seed=5) -> Take:
    """Channels keyed at different times, half of them with weighted tangents (as stylized takes are)."""
    rng = np.random.default_rng(seed)
    curves = []
    for j in range(n_channels):
        times = np.unique(np.concatenate([[0, 120], rng.choice(np.arange(1, 120), 9, replace=False)]))
        w_in, w_out = (0.15, 0.45) if j % 2 else (1 / 3, 1 / 3)
        keys = [
            Key(float(t), float(rng.uniform(0, 1)), "bezier", *rng.normal(0, 0.02, 2).tolist(), w_in, w_out)
            for t in times
        ]
        curves.append(Curve(f"shape{j}", keys))
    curves.append(curves[0].copy(name="twin"))  # same key times as shape0: shares its mesh
    return Take.from_curves(curves, fps=60.0)


@pytest.fixture(scope="module")
def stylized(tmp_path_factory, external):
    """The real Live Link take stylized as the README says (distance matcher), and its glTF."""
    d = tmp_path_factory.mktemp("styled")
    assert toonface(["stylize", "--take", str(external / TAKE), "--method", "distance",
                     "--out", str(d / "styled.json")]) == 0  # fmt: skip
    assert toonface(["curves", "convert", str(d / "styled.json"), str(d / "styled.gltf")]) == 0
    return read_take(d / "styled.json"), d / "styled.gltf"


@pytest.mark.slow
def test_stylized_take_keeps_its_key_count(stylized):
    take, path = stylized
    stored, meshes = file_keys(path)
    # before: all 61 channels on one sampler and weighted segments baked per frame, 2786 x 61 keys
    assert stored <= 2 * take.key_count, (stored, take.key_count)
    assert 1 < meshes < len(take.curves)  # channels that share key times share a mesh
    assert path.stat().st_size < 1_000_000  # was 3.2 MB
    back = read_take(path)
    assert back.meta["gltf"]["stored_keys"] == stored
    assert back.channels == take.channels  # in the take's order, though grouped by key times in the file
    for name in take.channels:
        assert back[name].keys == take[name].keys  # exact keys from the extras
    plain = read_gltf(path, use_extras=False)
    assert set(plain.channels) == set(take.channels)  # mesh names do not leak into channel names
    t = np.linspace(0, take.end, 6561)
    for name in take.channels:
        err = np.abs(plain[name].evaluate(t) - take[name].evaluate(t)).max()
        assert err < 1.5 * BAKE_TOL * max(1.0, float(np.ptp(take[name].values))) + 2e-6, name


def test_grouping_stays_within_its_slack(tmp_path):
    take = sparse_take()
    curves = list(take.curves.values())
    groups = group_by_times(curves)
    assert sorted(i for g in groups for i in g) == list(range(len(curves)))
    assert any({0, len(curves) - 1} <= set(g) for g in groups)  # shape0 and its twin share
    own = sum(len(sampler_times(c)) for c in curves)  # one sampler per curve
    stored, meshes = file_keys(write_take(take, tmp_path / "s.glb"))
    assert own <= stored <= (1 + GROUP_SLACK) * own and meshes == len(groups)
    one, _ = file_keys(write_take(Take.from_curves(curves[:1] + curves[-1:], fps=60.0), tmp_path / "o.glb"))
    assert one == 2 * len(sampler_times(curves[0]))
    mocap = Take.from_curves([Curve.from_samples(f"m{j}", np.sin(np.arange(50) / (j + 3))) for j in range(4)])
    assert file_keys(write_take(mocap, tmp_path / "m.glb")) == (200, 1)  # dense mocap: one mesh, as before


def test_info_and_json_report_the_files_own_keys(tmp_path, capsys):
    take = sparse_take()
    p = write_take(take, tmp_path / "s.gltf")
    stored, _ = file_keys(p)
    assert toonface(["curves", "info", "--json", str(p)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["keys"] == stored and s["keys_read"] == take.key_count and stored != take.key_count
    assert sum(c["keys"] for c in s["per_channel"]) == stored
    assert toonface(["curves", "info", str(p)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert f"{stored} keys in the file ({take.key_count} exact keys" in first


def test_meshes_sharing_a_target_name_are_told_apart(tmp_path):
    p = write_take(sparse_take(4), tmp_path / "two.gltf")
    doc = json.loads(p.read_text())
    assert len(doc["meshes"]) >= 2
    for m in doc["meshes"]:  # a foreign file: every mesh calls its first target "smile"
        m["extras"]["targetNames"][0] = "smile"
    del doc["animations"][0]["extras"]
    p.write_text(json.dumps(doc))
    back = read_take(p)
    nodes = [n["name"] for n in doc["nodes"]]
    assert {f"{n}.smile" for n in nodes} <= set(back.channels) and "smile" not in back.channels
