"""The psych-DS response store, without a window."""

from __future__ import annotations

import json

import pytest

from common.errors import ToonfaceError
from data_schema.responses import RESPONSE_COLUMNS, read_responses
from study.store import ResponseStore, response_path, software_versions


def answer(trial: int, question: str, rating: int = 4) -> dict:
    row = dict.fromkeys(RESPONSE_COLUMNS, "")
    row.update(
        participant="P01", sex="male", age=30, group=1, experiment="unrefined", exp1_participant="P01",
        block=1, trial=trial, repetition=1, clip_id="anger-hmm-1", condition="hmm", emotion="anger",
        example=1, question=question, rating=rating, rt=0.5, onset=1.7e9, response_time=1.7e9 + 0.5,
        dropped_frames=0, software=software_versions(),
    )  # fmt: skip
    return row


def test_rows_are_on_disk_after_each_append(tmp_path):
    store = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    store.append_answer(answer(1, "expressive", 5))
    # readable while the store is still open (SIGKILL survival is tested in test_study_reliability)
    assert len(read_responses(store.path)) == 1
    store.append_answer(answer(1, "appealing", 2))
    store.close()
    df = read_responses(store.path)
    assert list(df.rating) == [5, 2] and list(df.question) == ["expressive", "appealing"]
    assert store.path == response_path(tmp_path / "ds", "toonface", "P01", 1)
    assert store.path.name == "study-toonface_subject-P01_session-1_data.csv"
    desc = json.loads((tmp_path / "ds" / "dataset_description.json").read_text())
    assert desc["@context"] == "https://schema.org/"
    assert [v["name"] for v in desc["variableMeasured"]] == list(RESPONSE_COLUMNS)


def test_existing_session_is_refused_without_resume(tmp_path):
    store = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    store.append_answer(answer(1, "expressive"))
    store.close()
    before = store.path.read_bytes()
    with pytest.raises(ToonfaceError, match="--resume"):
        ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    assert store.path.read_bytes() == before


def test_resume_drops_a_line_cut_by_a_crash(tmp_path):
    store = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    for q in ("expressive", "appealing"):
        store.append_answer(answer(1, q))
    store.close()
    with store.path.open("ab") as fh:  # what a crash in the middle of a write would leave
        fh.write(b"P01,male,30,1,unrefined,P01,1,1,1,anger-hmm-1,hmm,ang")
    again = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=True)
    assert again.cut_bytes > 0
    assert list(again.existing.question) == ["expressive", "appealing"]
    again.append_answer(answer(1, "cartoony", 7))
    again.close()
    df = read_responses(store.path)
    assert list(df.question) == ["expressive", "appealing", "cartoony"]


def test_resume_refuses_a_file_that_is_not_a_response_table(tmp_path):
    path = response_path(tmp_path / "ds", "toonface", "P01", 1)
    path.parent.mkdir(parents=True)
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ToonfaceError, match="cannot resume"):
        ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=True)


def test_one_writer_per_session_and_a_cut_header_is_rewritten(tmp_path):
    store = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    with pytest.raises(ToonfaceError, match="open in another process"):
        ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=True)
    store.close()
    # closed without an answer: nothing is left that could block the next start
    assert not (tmp_path / "ds").exists()
    # a crash while the header was being written leaves half a header line
    path = store.path
    path.parent.mkdir(parents=True)
    path.write_bytes(b"participant,sex,ag")
    again = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=True)
    again.append_answer(answer(1, "expressive", 3))
    again.close()
    assert list(read_responses(path).rating) == [3]


def test_playback_ids_count_each_trials_showings_across_stores(tmp_path):
    store = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    assert store.append_frames(1, "anger-hmm-1", [(0, 1.7e9, 0), (1, 1.7e9 + 0.04, 0)]) == 1
    assert store.append_frames(1, "anger-hmm-1", [(0, 1.7e9 + 1, 0)]) == 2  # shown again (ESC + N)
    assert store.append_frames(2, "anger-artist-1", [(0, 1.7e9 + 2, 0)]) == 1
    assert store.append_frames(3, "anger-artist-1", []) == 0  # nothing shown (headless): no rows
    store.append_answer(answer(1, "expressive"))
    store.close()
    frames = store.frames_path
    with frames.open("ab") as fh:  # a crash in the middle of a frame row
        fh.write(b"2,2,anger-art")
    again = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=True)
    assert again.append_frames(2, "anger-artist-1", [(0, 1.7e9 + 3, 0)]) == 2
    assert again.append_frames(1, "anger-hmm-1", [(0, 1.7e9 + 4, 0)]) == 3
    again.close()
    lines = frames.read_text().splitlines()
    assert lines[0] == "trial,playback,clip_id,clip_frame,flip_time,dropped"
    assert [tuple(ln.split(",")[:2]) for ln in lines[1:]] == [
        ("1", "1"), ("1", "1"), ("1", "2"), ("2", "1"), ("2", "2"), ("1", "3"),
    ]  # fmt: skip


def test_a_frame_log_of_another_layout_is_refused_before_anything_changes(tmp_path):
    store = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    store.append_answer(answer(1, "expressive"))
    store.close()
    store.frames_path.write_text("trial,clip_id,clip_frame,flip_time,dropped\n1,a,0,1.0,0\n")
    before = store.path.read_bytes()
    with pytest.raises(ToonfaceError, match="frame log has columns"):
        ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=True)
    assert store.path.read_bytes() == before


def test_an_answer_without_age_is_written_empty_and_read_back(tmp_path):
    store = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=False)
    row = answer(1, "expressive")
    row["age"] = None
    store.append_answer(row)
    store.close()
    df = read_responses(store.path)
    assert df.age.isna().all() and list(df.rating) == [4]
