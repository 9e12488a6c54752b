"""The sound of the blocks with audio: backend, device by name, checked before the window opens.

PsychoPy plays the clips' sound through one of its audio libraries.  Its
default, PTB (PsychPortAudio), fails on a stock Debian machine: with no
sound card "PortAudio can't detect any supported sound device", and on an
ALSA null or multi-channel device "Number of columns of audio data matrix
doesn't match number of output channels" (the device has 128 channels, a
clip 2).  ``sounddevice`` (PortAudio through its Python binding) plays on
both, so the study always uses it (:data:`AUDIO_LIB`), whatever PsychoPy's
user preferences say; :func:`use_audio_output` sets PsychoPy's
``audioLib`` and ``audioDevice`` preferences for this process before
``psychopy.sound`` is imported.

:func:`check_audio` runs before anything is written or shown: the backend
imports (libportaudio2, libsndfile1), the device named by ``--audio-device``
(exact name, else a unique part of one; default: PortAudio's default
output) exists, and a 2-channel 44.1 kHz stream opens and starts on it --
the stream the player's sounds use.  Its errors list the output devices
found.  ``tests/test_study_preflight.py`` checks it against ALSA
configurations made for the test (no device; a null device by name).
"""

from __future__ import annotations

from dataclasses import dataclass

from common.errors import ToonfaceError

__all__ = ["AUDIO_LIB", "AudioOutput", "check_audio", "output_devices", "use_audio_output"]

AUDIO_LIB = "sounddevice"
SAMPLE_RATE = 44100  # what study.clipdecode.extract_wav writes
README = "see study/README.md, 'Sound'"


@dataclass(frozen=True)
class AudioOutput:
    """The output device a session plays its sound on."""

    index: int  # PortAudio device index
    name: str
    hostapi: str


def _sounddevice():
    try:
        import sounddevice
    except OSError as exc:  # the binding loads libportaudio when imported
        raise ToonfaceError(
            f"no audio backend: PortAudio cannot be loaded ({exc}); apt-get install libportaudio2"
        ) from None
    try:
        import soundfile  # noqa: F401  (psychopy's sounddevice backend reads the WAVs with it)
    except OSError as exc:
        raise ToonfaceError(
            f"no audio backend: libsndfile cannot be loaded ({exc}); apt-get install libsndfile1"
        ) from None
    return sounddevice


def output_devices() -> list[AudioOutput]:
    """Every PortAudio device with an output channel, in PortAudio's order."""
    sd = _sounddevice()
    apis = sd.query_hostapis()
    return [
        AudioOutput(int(d["index"]), str(d["name"]), str(apis[d["hostapi"]]["name"]))
        for d in sd.query_devices()
        if d["max_output_channels"] > 0
    ]


def _listing(devices: list[AudioOutput]) -> str:
    return ", ".join(f"{d.name!r} ({d.hostapi})" for d in devices) or "none"


def _choose(devices: list[AudioOutput], wanted: str | None) -> AudioOutput:
    if wanted is None:
        sd = _sounddevice()
        default = sd.default.device[1]
        if default is None or int(default) < 0:
            try:
                default = sd.query_devices(kind="output")["index"]
            except Exception:
                default = devices[0].index
        return next((d for d in devices if d.index == int(default)), devices[0])
    exact = [d for d in devices if d.name == wanted]
    if exact:
        return exact[0]
    part = [d for d in devices if wanted.lower() in d.name.lower()]
    if len(part) == 1:
        return part[0]
    if part:
        raise ToonfaceError(
            f"--audio-device {wanted!r} matches {len(part)} output devices ({_listing(part)}); "
            "give more of the name"
        )
    raise ToonfaceError(f"no audio output device named {wanted!r}; output devices found: {_listing(devices)}")


def check_audio(device: str | None, why: str) -> AudioOutput:
    """Check the audio backend and the output device, and that it plays; return the device.

    Parameters
    ----------
    device
        ``--audio-device``: the device's name or a unique part of it; None for
        PortAudio's default output.
    why
        What needs the sound, for the messages ("block 3 is played with sound").
    """
    devices = output_devices()
    if not devices:
        raise ToonfaceError(
            f"no audio output device: PortAudio finds none, but {why} (connect or enable a sound "
            f"card, or check ALSA's configuration; {README})"
        )
    out = _choose(devices, device)
    sd = _sounddevice()
    try:
        stream = sd.OutputStream(
            device=out.index, samplerate=SAMPLE_RATE, channels=2, dtype="float32", latency="low"
        )
        try:
            stream.start()
            stream.stop()
        finally:
            stream.close()
    except Exception as exc:
        raise ToonfaceError(
            f"audio device {out.name!r} cannot play 2-channel {SAMPLE_RATE} Hz sound ({exc}); "
            f"output devices found: {_listing(devices)}; choose one with --audio-device"
        ) from None
    return out


def use_audio_output(out: AudioOutput) -> None:
    """Make this process's PsychoPy play through :data:`AUDIO_LIB` on ``out`` (before ``psychopy.sound``).

    PsychoPy's sounddevice backend opens its streams on sounddevice's default
    output device, so that default is set to ``out`` too.
    """
    from psychopy import prefs

    prefs.hardware["audioLib"] = [AUDIO_LIB]
    prefs.hardware["audioDevice"] = out.name
    sd = _sounddevice()
    sd.default.device = (sd.default.device[0], out.index)
