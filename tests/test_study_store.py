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
    # a crash while the header was being written leaves half a header line
    path = store.path
    path.write_bytes(b"participant,sex,ag")
    again = ResponseStore(tmp_path / "ds", "toonface", "P01", 1, resume=True)
    again.append_answer(answer(1, "expressive", 3))
    again.close()
    assert list(read_responses(path).rating) == [3]
