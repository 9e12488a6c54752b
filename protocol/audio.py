"""Audio of the blocks with sound: each emotion's sentence as a WAV file.

The paper recorded a professional actor saying one sentence per emotion,
chosen from validated lists of affective sentences.  We speak the config's
sentences with espeak-ng (Debian's speech synthesizer), or take the user's
WAV files; without either, block 3 plays silence and the run says so.
"""

from __future__ import annotations

import shutil
import subprocess
import wave
from dataclasses import dataclass
from pathlib import Path

from common.atomic import atomic_path
from common.errors import ToonfaceError
from data_schema.protocol import AudioConfig


@dataclass(frozen=True)
class AudioResult:
    """One emotion's audio: the WAV (None: silence), where it came from, and its length."""

    emotion: str
    path: Path | None
    source: str  # "espeak-ng" | "file" | "silence"
    seconds: float
    note: str = ""


def wav_seconds(path: Path) -> float:
    """Duration of a PCM WAV file; ToonfaceError if it is not one."""
    try:
        with wave.open(str(path), "rb") as w:
            return w.getnframes() / float(w.getframerate())
    except (wave.Error, EOFError, OSError) as exc:
        raise ToonfaceError(f"not a readable PCM WAV file ({exc})", path=path) from None


def speak(sentence: str, out: Path, voice: str = "en+f3", speed: int = 150) -> Path:
    """Speak ``sentence`` with espeak-ng into the WAV ``out`` (atomically)."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        raise ToonfaceError("espeak-ng is not installed (apt-get install espeak-ng)")
    with atomic_path(out) as tmp:
        proc = subprocess.run(
            [exe, "-v", voice, "-s", str(speed), "-w", str(tmp), sentence],
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode != 0 or tmp.stat().st_size == 0:
            raise ToonfaceError(f"espeak-ng failed for voice {voice!r}: {proc.stderr.strip()[:200]}")
    return out


def make_audio(config: AudioConfig, emotions: list[str], base: Path, out_dir: Path) -> list[AudioResult]:
    """One :class:`AudioResult` per emotion, WAVs written to ``out_dir``.

    ``source = "espeak-ng"`` without espeak-ng installed falls back to silence
    with a note (the run goes on: the study plays silence in block 3).
    A missing sentence or WAV for an emotion is a config error.
    """
    results = []
    for emo in emotions:
        if config.source == "silence":
            results.append(AudioResult(emo, None, "silence", 0.0, "audio source is 'silence'"))
            continue
        if config.source == "files":
            if emo not in config.files:
                raise ToonfaceError(f"[audio] files: no WAV for emotion {emo!r}")
            src = Path(config.files[emo])
            src = src if src.is_absolute() else base / src
            if not src.is_file():
                raise ToonfaceError(f"[audio] files: WAV of {emo!r} not found", path=src)
            seconds = wav_seconds(src)
            dest = out_dir / f"{emo}.wav"
            with atomic_path(dest) as tmp:
                shutil.copyfile(src, tmp)
            results.append(AudioResult(emo, dest, "file", seconds, f"user WAV {src.name}"))
            continue
        if emo not in config.sentences:
            raise ToonfaceError(f"[audio] sentences: no sentence for emotion {emo!r}")
        if shutil.which("espeak-ng") is None:
            results.append(
                AudioResult(emo, None, "silence", 0.0, "espeak-ng is not installed: block 3 plays silence")
            )
            continue
        dest = speak(config.sentences[emo], out_dir / f"{emo}.wav", config.voice, config.speed)
        results.append(
            AudioResult(emo, dest, "espeak-ng", wav_seconds(dest), f"espeak-ng: {config.sentences[emo]!r}")
        )
    return results
