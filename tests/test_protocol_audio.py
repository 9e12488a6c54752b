"""Audio of the block with sound: espeak-ng speech, the user's WAVs, or silence with a note."""

from __future__ import annotations

import json
import shutil
import subprocess
import wave

import numpy as np
import pytest

from common.errors import ToonfaceError
from data_schema.protocol import AudioConfig
from protocol import audio as audio_mod
from protocol.audio import make_audio

SENTENCES = {"anger": "I told you never to touch my things!", "happiness": "We won the trip to the seaside!"}


def _ffprobe_seconds(path) -> float:
    out = subprocess.run(
        ["ffprobe", "-v", "error", "-show_entries", "format=duration", "-of", "json", str(path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return float(json.loads(out.stdout)["format"]["duration"])


@pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng not installed")
def test_espeak_speaks_each_sentence(tmp_path):
    res = make_audio(AudioConfig(sentences=SENTENCES), ["anger", "happiness"], tmp_path, tmp_path)
    assert [r.source for r in res] == ["espeak-ng", "espeak-ng"]
    for r in res:
        assert 1.0 < r.seconds < 6.0  # a short sentence, not silence, not a runaway
        if shutil.which("ffprobe"):
            assert abs(_ffprobe_seconds(r.path) - r.seconds) < 0.05
        with wave.open(str(r.path)) as w:
            pcm = np.frombuffer(w.readframes(w.getnframes()), dtype=np.int16)
        assert np.abs(pcm).max() > 1000  # there is speech in it
    assert res[0].path.read_bytes() != res[1].path.read_bytes()


def test_missing_espeak_falls_back_to_silence_with_a_note(tmp_path, monkeypatch):
    monkeypatch.setattr(audio_mod.shutil, "which", lambda name: None)
    res = make_audio(AudioConfig(sentences=SENTENCES), ["anger"], tmp_path, tmp_path)
    assert res[0].path is None and res[0].source == "silence" and "espeak-ng is not installed" in res[0].note
    assert list(tmp_path.iterdir()) == []


def _tone(path, seconds=0.5, rate=16000):
    t = np.arange(int(seconds * rate)) / rate
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes((np.sin(2 * np.pi * 440 * t) * 8000).astype(np.int16).tobytes())


def test_user_wavs_are_copied(tmp_path):
    _tone(tmp_path / "a.wav", 0.5)
    _tone(tmp_path / "h.wav", 0.75)
    out = tmp_path / "out"
    out.mkdir()
    cfg = AudioConfig(source="files", files={"anger": "a.wav", "happiness": "h.wav"})
    res = make_audio(cfg, ["anger", "happiness"], tmp_path, out)
    assert [round(r.seconds, 2) for r in res] == [0.5, 0.75]
    assert (out / "anger.wav").read_bytes() == (tmp_path / "a.wav").read_bytes()


def test_bad_user_wavs_name_the_file(tmp_path):
    (tmp_path / "broken.wav").write_bytes(b"RIFF....nope")
    with pytest.raises(ToonfaceError, match=r"broken\.wav"):
        make_audio(AudioConfig(source="files", files={"anger": "broken.wav"}), ["anger"], tmp_path, tmp_path)
    with pytest.raises(ToonfaceError, match="no WAV for emotion 'happiness'"):
        make_audio(AudioConfig(source="files", files={}), ["happiness"], tmp_path, tmp_path)
    with pytest.raises(ToonfaceError, match="no sentence"):
        make_audio(AudioConfig(), ["anger"], tmp_path, tmp_path)
