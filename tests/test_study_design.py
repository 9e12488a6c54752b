"""The trial schedule and the study config, without a window (plain Python)."""

from __future__ import annotations

import csv
import itertools
from collections import Counter
from pathlib import Path

import pytest

from common.errors import ToonfaceError
from data_schema.clips import ClipEntry, ClipManifest
from study.config import (
    StudyConfig,
    load_rating_model,
    load_study_config,
    study_protocol_from_dict,
)
from study.design import build_schedule, expected_answers, find_clips, write_conditions_csv

CONDITIONS = ["artist", "mocap", "distance", "sax", "hmm"]
REFINED = ["distance-refined", "hmm-refined"]


@pytest.fixture(scope="module")
def paper_clips(tmp_path_factory) -> tuple[ClipManifest, Path]:
    """The paper's 20 clips + refined ones; files are empty (the schedule only needs them to exist)."""
    folder = tmp_path_factory.mktemp("clips")
    entries = []
    for emotion in ("anger", "happiness"):
        for condition in CONDITIONS + REFINED:
            for example in (1, 2):
                cid = f"{emotion}-{condition}-{example}"
                (folder / f"{cid}.mp4").write_bytes(b"")
                entries.append(
                    ClipEntry(
                        clip_id=cid,
                        condition=condition,
                        emotion=emotion,
                        example=example,
                        path=f"{cid}.mp4",
                        frames=120,
                        fps=30.0,
                        duration=4.0,
                        sha256="0" * 64,
                    )
                )
    return ClipManifest(clips=entries), folder


def schedule_for(config, paper_clips, participant="P01", group=1, experiment="unrefined"):
    manifest, base = paper_clips
    clips = find_clips(config, manifest, base, experiment)
    return build_schedule(config, clips, participant, group, experiment)


def test_paper_schedule_has_240_answers(paper_clips):
    config = StudyConfig()
    # the paper: 5 types x 2 examples per emotion block, 3 repetitions, 3 questions;
    # block 3: 20 clips x 3, 1 question
    per_emotion = len(config.conditions) * config.examples
    muted_q = [q.id for q in config.questions if 1 in q.blocks]
    final_q = [q.id for q in config.questions if 3 in q.blocks]
    derived = len(config.emotions) * per_emotion * config.repetitions * len(muted_q)
    derived += len(config.emotions) * per_emotion * config.repetitions * len(final_q)
    assert derived == 2 * 30 * 3 + 60 * 1 == 240
    schedule = schedule_for(config, paper_clips)
    assert schedule.n_answers == expected_answers(config) == derived
    assert len(schedule.answers) == len(set(schedule.answers)) == 240
    assert [t.trial for t in schedule.trials] == list(range(1, 121))
    assert Counter(t.block for t in schedule.trials) == {1: 30, 2: 30, 3: 60}
    assert muted_q == ["expressive", "appealing", "cartoony"] and final_q == ["message"]


@pytest.mark.parametrize(("group", "first"), [(1, "anger"), (2, "happiness")])
def test_block_order_per_group(paper_clips, group, first):
    config = StudyConfig()
    schedule = schedule_for(config, paper_clips, group=group)
    second = "happiness" if first == "anger" else "anger"
    for block, emotion in ((1, first), (2, second)):
        trials = [t for t in schedule.trials if t.block == block]
        assert {t.emotion for t in trials} == {emotion}
        assert not any(t.audio for t in trials)
        assert all(t.questions == ("expressive", "appealing", "cartoony") for t in trials)
        # each clip of the emotion, 3 times
        assert Counter((t.condition, t.example) for t in trials) == {
            (c, x): 3 for c in CONDITIONS for x in (1, 2)
        }
    final = [t for t in schedule.trials if t.block == 3]
    assert all(t.audio and t.questions == ("message",) for t in final)
    assert Counter(t.clip_id for t in final) == {
        f"{e}-{c}-{x}": 3 for e in ("anger", "happiness") for c in CONDITIONS for x in (1, 2)
    }
    # blocks come in order
    assert [t.block for t in schedule.trials] == sorted(t.block for t in schedule.trials)


def test_repetitions_are_permutations_without_back_to_back(paper_clips):
    schedule = schedule_for(StudyConfig(), paper_clips, participant="P02")
    for block in (1, 2, 3):
        trials = [t for t in schedule.trials if t.block == block]
        n = len(trials) // 3
        for rep in (1, 2, 3):
            chunk = trials[(rep - 1) * n : rep * n]
            assert {t.repetition for t in chunk} == {rep}
            assert len({t.clip_id for t in chunk}) == n
        ids = [t.clip_id for t in trials]
        assert all(a != b for a, b in itertools.pairwise(ids))


def test_randomized_per_participant_and_reproducible(paper_clips):
    config = StudyConfig(seed=11)
    order = [t.clip_id for t in schedule_for(config, paper_clips, "P01").trials]
    again = [t.clip_id for t in schedule_for(config, paper_clips, "P01").trials]
    other = [t.clip_id for t in schedule_for(config, paper_clips, "P02").trials]
    reseeded = [t.clip_id for t in schedule_for(StudyConfig(seed=12), paper_clips, "P01").trials]
    assert order == again
    assert order != other
    assert order != reseeded
    # the order really is shuffled: block 3 is not in manifest order
    final = [t.clip_id for t in schedule_for(config, paper_clips, "P01").trials if t.block == 3][:20]
    assert final != sorted(final)


def test_refined_experiment_shows_the_papers_five_clips(paper_clips):
    config = StudyConfig()
    schedule = schedule_for(config, paper_clips, experiment="refined")
    shown = {(t.condition, t.emotion, t.example) for t in schedule.trials}
    assert shown == {
        ("distance-refined", "anger", 1),
        ("hmm-refined", "anger", 1),
        ("hmm-refined", "anger", 2),
        ("distance-refined", "happiness", 1),
        ("hmm-refined", "happiness", 1),
    }
    assert schedule.n_answers == expected_answers(config, "refined") == (3 + 2) * 3 * 3 + 5 * 3 * 1


def test_conditions_csv_reads_back_in_psychopy(paper_clips, tmp_path):
    schedule = schedule_for(StudyConfig(), paper_clips)
    path = write_conditions_csv(schedule, tmp_path / "conditions.csv")
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["clip_id"] for r in rows] == [t.clip_id for t in schedule.trials]
    from psychopy.data import importConditions

    conds = importConditions(str(path))
    assert len(conds) == len(schedule.trials)
    assert conds[0]["questions"] == ";".join(schedule.trials[0].questions)
    assert int(conds[-1]["block"]) == 3


def test_missing_clip_and_file_are_errors(paper_clips, tmp_path):
    manifest, base = paper_clips
    config = StudyConfig()
    without = ClipManifest(clips=[c for c in manifest.clips if c.clip_id != "happiness-sax-2"])
    with pytest.raises(ToonfaceError, match="'sax', emotion 'happiness', example 2"):
        find_clips(config, without, base)
    with pytest.raises(ToonfaceError, match="does not exist"):
        find_clips(config, manifest, tmp_path)  # right manifest, wrong folder


@pytest.mark.parametrize("bad", ["../P01", "P/01", "", "P 01", "-P01", "P01\n"])
def test_participant_ids_cannot_smuggle_paths(paper_clips, bad):
    with pytest.raises(ToonfaceError, match="participant id"):
        schedule_for(StudyConfig(), paper_clips, participant=bad)


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"study": {"repetitons": 3}}, "repetitons"),
        ({"study": {"repetitions": 0}}, "repetitions"),
        ({"study": {"emotions": ["anger", "fear"]}}, "emotions"),
        ({"study": {"audio_blocks": [4]}}, "audio_blocks"),
        ({"study": {"emotion_order": [["anger", "anger"]]}}, "emotion_order"),
        (
            {
                "study": {
                    "questions": [{"id": "message", "text": "t", "low": "l", "high": "h", "blocks": [3]}]
                }
            },
            "block 1",
        ),
        ({"simulation": {"participants": 5, "female": 6}}, "female"),
        (
            {"simulation": {"model": {"weights": {"appealing": {"smoothness": 1.0}}}}},
            "cannot measure 'smoothness'",
        ),
        ({"simulation": {"model": {"thresholds": [0, 1, 2, 2, 3, 4]}}}, "increasing"),
        ({"simulation": {"model": {"thresholds": [0, 1, 2]}}}, "needs 6"),
        ({"simulation": {"model": {"noise": 1}}}, "noise"),
        ({"seed": "x"}, "seed"),
    ],
)
def test_bad_config_is_a_project_error(raw, message):
    with pytest.raises(ToonfaceError, match=message):
        study_protocol_from_dict(raw, "protocol.toml")


def test_load_from_toml_checks_other_tables_as_protocol_run_does(tmp_path):
    path = tmp_path / "protocol.toml"
    path.write_text("seed = 5\n[render]\nwidth = 320\n[study]\nrepetitions = 2\n", encoding="utf-8")
    spec = load_study_config(path)
    assert spec.study.seed == 5 and spec.study.repetitions == 2
    # the whole file is checked: an unknown key in another table, or at the top, is refused
    for body, where in (("[render]\nwhatever = 1\n", "render.whatever"), ("repetitons = 3\n", "repetitons")):
        (tmp_path / "typo.toml").write_text(body, encoding="utf-8")
        with pytest.raises(ToonfaceError, match=rf"typo\.toml: protocol config: {where}: unknown key"):
            load_study_config(tmp_path / "typo.toml")
    # the protocol engineer's entry point validates only the study's two tables of a parsed dict
    assert (
        study_protocol_from_dict({"render": {"whatever": 1}, "study": {"repetitions": 2}}).study.repetitions
        == 2
    )
    assert spec.simulation.participants == 18 and spec.simulation.female == 7
    assert spec.simulation.refined_participants == 14 and spec.simulation.refined_female == 6
    (tmp_path / "broken.toml").write_text("[study\n", encoding="utf-8")
    with pytest.raises(ToonfaceError, match=r"broken\.toml"):
        load_study_config(tmp_path / "broken.toml")
    model = tmp_path / "ratings.toml"
    model.write_text("noise_sd = 0.0\nparticipant_sd = 0.0\n", encoding="utf-8")
    assert load_rating_model(model).noise_sd == 0.0


def test_the_default_model_holds_no_rating_means():
    """The model observer's defaults are weights on clip properties, never a rating per condition."""
    from data_schema.clip_properties import PROPERTY_NAMES
    from data_schema.simulation import RatingModel

    m = RatingModel()
    assert set(m.weights) == {"expressive", "appealing", "cartoony", "message"}
    assert set(m.properties_used()) <= set(PROPERTY_NAMES)
    keys = set(m.model_dump()) | {k for per in m.weights.values() for k in per} | set(m.intercepts)
    assert not keys & {*CONDITIONS, *REFINED, "anger", "happiness"}


def test_schedule_cli_writes_the_conditions_file(paper_clips, tmp_path, capsys):
    import json

    from common.errors import run_cli
    from study.cli import main

    manifest, base = paper_clips
    mpath = base / "manifest.json"
    mpath.write_text(json.dumps(manifest.model_dump(by_alias=True)), encoding="utf-8")
    protocol = tmp_path / "protocol.toml"
    protocol.write_text("seed = 3\n", encoding="utf-8")
    out = tmp_path / "conditions.csv"
    argv = [
        "schedule",
        "--protocol",
        str(protocol),
        "--clips",
        str(mpath),
        "--participant",
        "P05",
        "--group",
        "2",
    ]
    assert run_cli(main, [*argv, "--out", str(out)]) == 0
    assert "120 trials, 240 answers" in capsys.readouterr().out
    rows = list(csv.DictReader(out.open(newline="")))
    expected = schedule_for(StudyConfig(seed=3), paper_clips, "P05", 2)
    assert [r["clip_id"] for r in rows] == [t.clip_id for t in expected.trials]
    assert run_cli(main, [*argv[:-1], "3"]) == 2  # group 3 does not exist
    assert "group must be 1..2" in capsys.readouterr().err
