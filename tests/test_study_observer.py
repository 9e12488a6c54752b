"""study.observer: the model observer rates what the clip shows, through one ordinal model."""

from __future__ import annotations

import numpy as np
import pytest

from common.errors import ToonfaceError
from data_schema.clip_properties import ClipProperties, PropertiesFile
from data_schema.simulation import RatingModel
from study.observer import Observer, load_observer, sample_ratings, standardize, to_rating


def _file(values: dict[str, dict[str, float | None]]) -> PropertiesFile:
    return PropertiesFile(
        clips=[
            ClipProperties(clip_id=cid, condition=cid.split("-")[1], emotion="anger", example=1, properties=p)
            for cid, p in values.items()
        ]
    )


def test_standardize_gives_z_scores_and_zero_without_spread_or_value():
    f = _file({"anger-a-1": {"range": 1.0, "holds": 0.2}, "anger-b-1": {"range": 3.0, "holds": 0.2},
               "anger-c-1": {"range": None, "holds": 0.2}})  # fmt: skip
    z = standardize(f, ["range", "holds"])
    np.testing.assert_allclose(z["anger-a-1"], [-1.0, 0.0])
    np.testing.assert_allclose(z["anger-b-1"], [1.0, 0.0])
    np.testing.assert_allclose(z["anger-c-1"], [0.0, 0.0])


def test_thresholds_map_the_latent_score_to_1_to_7():
    t = [-2.5, -1.5, -0.5, 0.5, 1.5, 2.5]
    assert [to_rating(x, t) for x in (-9, -2.0, -1.0, 0.0, 1.0, 2.0, 9)] == [1, 2, 3, 4, 5, 6, 7]
    assert to_rating(np.array([0.49, 0.51]), t).tolist() == [4, 5]


def test_ratings_follow_the_clip_not_its_label():
    """Appeal falls with jitter: the jittery clip is rated lower, look-alikes alike whatever their label."""
    model = RatingModel()
    f = _file({"anger-artist-1": {"log_jitter": -4.0}, "anger-mocap-1": {"log_jitter": -2.0},
               "anger-sax-1": {"log_jitter": -4.0}})  # fmt: skip
    obs = Observer.from_properties(model, f)
    assert obs.expected_latent("anger-artist-1", "appealing") == obs.expected_latent(
        "anger-sax-1", "appealing"
    )
    assert obs.expected_latent("anger-mocap-1", "appealing") < obs.expected_latent(
        "anger-artist-1", "appealing"
    )
    assert obs.expected_latent("anger-mocap-1", "message") == obs.expected_latent("anger-artist-1", "message")
    people = [(f"S{p}", t) for p in range(200) for t in (1, 2)]
    mean = {c: np.mean([obs.rating(1, p, "unrefined", t, c, "appealing") for p, t in people])
            for c in ("anger-artist-1", "anger-mocap-1", "anger-sax-1")}  # fmt: skip
    assert mean["anger-mocap-1"] < mean["anger-artist-1"] - 0.5
    assert abs(mean["anger-artist-1"] - mean["anger-sax-1"]) < 0.3
    # reproducible: a person's answer depends on the seed, the person and the answer only
    a = obs.rating(3, "S001", "unrefined", 5, "anger-mocap-1", "appealing")
    assert a == obs.rating(3, "S001", "unrefined", 5, "anger-mocap-1", "appealing")


def test_one_answer_and_the_vectorized_studies_are_the_same_model():
    """Mean and spread of ratings per clip agree between Observer.rating and sample_ratings."""
    model = RatingModel()
    f = _file({f"anger-c{i}-1": {"log_jitter": -4.0 + i, "style_distance": 0.2 + 0.1 * i, "range": 0.1 * i}
               for i in range(4)})  # fmt: skip
    obs = Observer.from_properties(model, f)
    ids = [c.clip_id for c in f.clips]
    z = np.array([obs.z[c] for c in ids])
    vec = sample_ratings(
        model, z, ["appealing", "expressive"], obs.names, 1, 3000, 1, np.random.default_rng(0)
    )
    for qi, q in enumerate(["appealing", "expressive"]):
        for ci, cid in enumerate(ids):
            one = np.array([obs.rating(9, f"S{p}", "unrefined", 1, cid, q) for p in range(3000)])
            v = vec[0, :, qi, ci, 0].astype(float)
            assert abs(one.mean() - v.mean()) < 0.12, (
                q,
                cid,
                one.mean(),
                v.mean(),
            )  # se of the difference ~0.04
            assert abs(one.std() - v.std()) < 0.1


def test_missing_properties_are_one_line(tmp_path):
    with pytest.raises(ToonfaceError, match="needs the clips' properties") as err:
        load_observer(RatingModel(), tmp_path / "properties.json")
    assert "\n" not in str(err.value)
    # a model that weighs nothing needs no file
    assert load_observer(RatingModel(weights={}), None).names == ()
    obs = Observer.from_properties(RatingModel(), _file({"anger-a-1": {"range": 1.0}}))
    with pytest.raises(ToonfaceError, match="'anger-b-1' has no properties"):
        obs.check_covers(["anger-a-1", "anger-b-1"])


def test_study_simulate_without_properties_is_one_line_and_exit_2(tmp_path, capsys):
    from common.errors import run_cli
    from study.cli import main
    from tests.study_clips import make_clip_set, write_short_protocol

    manifest = make_clip_set(tmp_path / "clips", ["artist", "hmm", "hmm-refined"], frames=4)
    (manifest.parent / "properties.json").unlink()
    protocol = write_short_protocol(tmp_path / "protocol.toml")
    argv = ["simulate", "--protocol", str(protocol), "--clips", str(manifest), "--out", str(tmp_path / "out"),
            "--window-participants", "0"]  # fmt: skip
    assert run_cli(main, argv) == 2
    _, err = capsys.readouterr()
    assert err.count("\n") == 1 and "needs the clips' properties" in err and "properties.json" in err
    assert not (tmp_path / "out").exists()
    # with the properties beside the manifest the same command runs
    from data_schema.clips import load_clip_manifest
    from tests.study_clips import write_fixture_properties

    write_fixture_properties(load_clip_manifest(manifest)[0], manifest.parent / "properties.json")
    assert run_cli(main, argv) == 0
    assert len(list((tmp_path / "out" / "data").glob("*_data.csv"))) == 2


def test_the_committed_properties_schema_is_current():
    import json

    from data_schema.clip_properties import SCHEMA_PATH, properties_json_schema

    assert json.loads(SCHEMA_PATH.read_text(encoding="utf-8")) == properties_json_schema()
