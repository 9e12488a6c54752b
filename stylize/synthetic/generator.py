"""A seeded generator of artist-style keyed takes and mocap-like performances.

This is a *stand-in* for a studio's library of hand-keyed facial animation
(the paper commissioned one minute of it for about 6,000 EUR); it exists so
that ``toonface stylize`` runs with no user files and so that tests and the
protocol have held-out material.  Every random choice comes from
``numpy.random.default_rng(seed)``.

The keying model (:func:`keyed_take`), per channel
    The channel rests at its rest value, then performs *moves* separated by
    *holds*.  A hold is two keys of equal value with flat tangents (6-24
    frames at 30 fps).  A move goes to a target drawn from the emotion's
    activity for that channel, in 3-12 frames, eased in and out (flat Bezier
    tangents at the extremes, handle weights 0.35-0.6: a strong ease).  With
    probability 0.5 the move starts with an *anticipation* key (10-25 % of
    the move in the opposite direction, 2-4 frames before), and with
    probability 0.6 it ends with an *overshoot* key (8-20 % past the target)
    and a settle key 3-6 frames later.  Long moves get a breakdown key with
    a tangent along the move.  Blinks are fast closes (2-3 frames), a short
    hold and a slower open, every 1.5-5 s.  Left/right pairs share the timing
    of the left channel (within a frame) with slightly different amplitude,
    as an animator keys both sides together.  Keys sit on whole frames.

The performance model (:func:`performance_take`)
    An underlying keyed take of the same emotion (its own seed), with the
    exaggeration an actor does not have (amplitude 0.75, no overshoot or
    anticipation), evaluated at every frame of ``fps``, smoothed with a
    Gaussian of 2.5 frames (muscles do not step), time-warped by a slow
    random drift, plus tracker jitter (white noise, 0.6 % of full scale) and
    a slow drift (1 %).  One linear key per frame: what a Live Link take is.
"""

from __future__ import annotations

import zlib
from dataclasses import replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from common.errors import ToonfaceError
from curves.model import Curve, Key, Take
from data_schema.names import EMOTIONS

# The ARKit channel names of a Live Link Face take (its CSV header, lower camel case).
CHANNELS: tuple[str, ...] = tuple(
    "eyeBlinkLeft eyeLookDownLeft eyeLookInLeft eyeLookOutLeft eyeLookUpLeft eyeSquintLeft eyeWideLeft "
    "eyeBlinkRight eyeLookDownRight eyeLookInRight eyeLookOutRight eyeLookUpRight eyeSquintRight "
    "eyeWideRight jawForward jawRight jawLeft jawOpen mouthClose mouthFunnel mouthPucker mouthRight "
    "mouthLeft mouthSmileLeft mouthSmileRight mouthFrownLeft mouthFrownRight mouthDimpleLeft "
    "mouthDimpleRight mouthStretchLeft mouthStretchRight mouthRollLower mouthRollUpper mouthShrugLower "
    "mouthShrugUpper mouthPressLeft mouthPressRight mouthLowerDownLeft mouthLowerDownRight "
    "mouthUpperUpLeft mouthUpperUpRight browDownLeft browDownRight browInnerUp browOuterUpLeft "
    "browOuterUpRight cheekPuff cheekSquintLeft cheekSquintRight noseSneerLeft noseSneerRight tongueOut "
    "headYaw headPitch headRoll leftEyeYaw leftEyePitch leftEyeRoll rightEyeYaw rightEyePitch "
    "rightEyeRoll".split()
)
ROTATIONS = {
    "headYaw",
    "headPitch",
    "headRoll",
    "leftEyeYaw",
    "leftEyePitch",
    "leftEyeRoll",
    "rightEyeYaw",
    "rightEyePitch",
    "rightEyeRoll",
}

# (rest, activity) per channel name fragment and emotion; first fragment that matches wins.
_ACTIVITY: dict[str, list[tuple[str, float, float]]] = {
    "anger": [
        ("browDown", 0.25, 0.65),
        ("noseSneer", 0.15, 0.6),
        ("eyeSquint", 0.1, 0.4),
        ("jawOpen", 0.05, 0.55),
        ("mouthPress", 0.05, 0.45),
        ("mouthFrown", 0.05, 0.35),
        ("mouthUpperUp", 0.05, 0.5),
        ("mouthStretch", 0.05, 0.4),
        ("mouthLowerDown", 0.03, 0.45),
        ("mouthShrug", 0.1, 0.4),
        ("cheekSquint", 0.1, 0.35),
        ("mouthFunnel", 0.05, 0.4),
        ("eyeBlink", 0.0, 1.0),
        ("headPitch", 0.0, 0.18),
        ("headYaw", 0.0, 0.15),
        ("headRoll", 0.0, 0.08),
        ("Eye", 0.0, 0.12),
        ("browInnerUp", 0.02, 0.15),
        ("eyeWide", 0.0, 0.1),
    ],
    "happiness": [
        ("mouthSmile", 0.05, 0.75),
        ("cheekSquint", 0.1, 0.6),
        ("browInnerUp", 0.05, 0.45),
        ("browOuterUp", 0.0, 0.5),
        ("eyeSquint", 0.1, 0.45),
        ("jawOpen", 0.05, 0.5),
        ("mouthDimple", 0.05, 0.3),
        ("mouthUpperUp", 0.05, 0.35),
        ("mouthLowerDown", 0.03, 0.4),
        ("mouthStretch", 0.05, 0.25),
        ("eyeWide", 0.0, 0.25),
        ("eyeBlink", 0.0, 1.0),
        ("headRoll", 0.0, 0.15),
        ("headYaw", 0.0, 0.18),
        ("headPitch", 0.0, 0.12),
        ("Eye", 0.0, 0.12),
        ("mouthFunnel", 0.05, 0.35),
    ],
}
_DEFAULT = (0.02, 0.18)


def _activity(channel: str, emotion: str) -> tuple[float, float]:
    for frag, rest, act in _ACTIVITY[emotion]:
        if frag in channel:
            return rest, act
    return _DEFAULT


def _partner(channel: str) -> str | None:
    """The left channel a right channel copies its timing from."""
    if channel.endswith("Right"):
        return channel[: -len("Right")] + "Left"
    if channel.startswith("rightEye"):
        return "leftEye" + channel[len("rightEye") :]
    return None


def _bounds(channel: str, rest: float, act: float) -> tuple[float, float]:
    if channel in ROTATIONS:
        return -act, act
    return 0.0, 1.0


def _flat(t: float, v: float, w_in: float, w_out: float, ttype: str = "flat") -> Key:
    return Key(float(t), float(v), "bezier", 0.0, 0.0, w_in, w_out, ttype)


def _channel_keys(
    rng: np.random.Generator, channel: str, emotion: str, n_frames: int, exaggeration: float = 1.0
) -> list[Key]:
    rest, act = _activity(channel, emotion)
    lo, hi = _bounds(channel, rest, act)
    if "eyeBlink" in channel:
        return _blink_keys(rng, n_frames, act)
    keys = [_flat(0, rest, 0.33, 0.33)]
    t, v = 0, rest
    while True:
        hold = int(rng.integers(6, 25))
        if t + hold + 16 >= n_frames:
            break
        t += hold
        keys.append(_flat(t, v, 0.45, 0.45))  # end of hold
        if channel in ROTATIONS:
            target = rng.uniform(-1, 1) * act
        else:
            target = rest if rng.random() < 0.3 else rest + act * rng.uniform(0.25, 1.0)
        move = target - v
        if exaggeration >= 1.0 and abs(move) > 0.02 and rng.random() < 0.5:
            t += int(rng.integers(2, 5))
            keys.append(_flat(t, np.clip(v - move * rng.uniform(0.1, 0.25), lo, hi), 0.4, 0.4))
        dur = int(rng.integers(3, 13))
        if dur >= 9:  # breakdown with a tangent along the move
            tb = t + dur // 2
            slope = 1.2 * move / dur
            keys.append(
                Key(
                    float(tb),
                    float(np.clip(v + 0.55 * move, lo, hi)),
                    "bezier",
                    slope,
                    slope,
                    0.33,
                    0.33,
                    "aligned",
                    True,
                )
            )
        t += dur
        w = float(rng.uniform(0.35, 0.6))
        if exaggeration >= 1.0 and abs(move) > 0.02 and rng.random() < 0.6:
            t += 0
            keys.append(_flat(t, np.clip(target + move * rng.uniform(0.08, 0.2), lo, hi), w, 0.4))
            t += int(rng.integers(3, 7))
            keys.append(_flat(t, np.clip(target, lo, hi), 0.4, 0.45))
        else:
            keys.append(_flat(t, np.clip(target, lo, hi), w, 0.45))
        v = float(np.clip(target, lo, hi))
    keys.append(_flat(n_frames - 1, v, 0.33, 0.33))
    return _dedupe(keys)


def _blink_keys(rng: np.random.Generator, n_frames: int, act: float) -> list[Key]:
    keys = [_flat(0, 0.0, 0.33, 0.33)]
    t = int(rng.integers(10, 40))
    while t + 14 < n_frames:
        keys.append(_flat(t, 0.0, 0.33, 0.5))
        t += int(rng.integers(2, 4))
        keys.append(_flat(t, act * rng.uniform(0.85, 1.0), 0.3, 0.3))
        t += int(rng.integers(1, 3))
        keys.append(_flat(t, act * rng.uniform(0.8, 0.95), 0.3, 0.4))
        t += int(rng.integers(4, 8))
        keys.append(_flat(t, 0.0, 0.5, 0.33))
        t += int(rng.integers(45, 150))
    keys.append(_flat(n_frames - 1, 0.0, 0.33, 0.33))
    return _dedupe(keys)


def _dedupe(keys: list[Key]) -> list[Key]:
    """Keys in time order, one per frame, and no interval whose two handles overlap in time.

    Overlapping handles (out weight + in weight > 1) make x(u) fold back,
    which Blender 5 draws as a jump; an animator never leaves one, so both
    handles are shortened in proportion to 0.95 of the interval.
    """
    out: list[Key] = []
    for k in sorted(keys, key=lambda k: k.time):
        if out and k.time <= out[-1].time:
            continue
        out.append(k)
    for i in range(len(out) - 1):
        total = out[i].out_weight + out[i + 1].in_weight
        if total > 0.95:
            f = 0.95 / total
            out[i] = replace(out[i], out_weight=out[i].out_weight * f)
            out[i + 1] = replace(out[i + 1], in_weight=out[i + 1].in_weight * f)
    return out


def _copy_timing(rng: np.random.Generator, left: list[Key], channel: str, emotion: str) -> list[Key]:
    rest, act = _activity(channel, emotion)
    lo, hi = _bounds(channel, rest, act)
    gain = rng.uniform(0.85, 1.1)
    out = []
    for i, k in enumerate(left):
        dt = 0 if i in (0, len(left) - 1) else int(rng.integers(-1, 2)) * (rng.random() < 0.25)
        v = np.clip(rest + (k.value - rest) * gain, lo, hi) if "eyeBlink" not in channel else k.value
        out.append(
            Key(
                k.time + dt,
                float(v),
                k.interpolation,
                k.in_slope * gain,
                k.out_slope * gain,
                k.in_weight,
                k.out_weight,
                k.tangent_type,
                k.breakdown,
            )
        )
    return _dedupe(out)


def _seed(emotion: str, seed: int, kind: str) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(f"{kind}:{emotion}".encode()), int(seed)])


def _check(emotion: str, seconds: float, fps: float) -> None:
    if emotion not in EMOTIONS:
        raise ToonfaceError(f"unknown emotion {emotion!r} (use {' or '.join(EMOTIONS)})")
    if not (seconds >= 1.0 and fps > 0):
        raise ToonfaceError(f"need seconds >= 1 and fps > 0, got seconds={seconds!r}, fps={fps!r}")


def keyed_take(
    emotion: str, seed: int, seconds: float, fps: float = 30, *, exaggeration: float = 1.0
) -> Take:
    """Sparse artist-style keys on every ARKit channel (module docstring).

    Parameters
    ----------
    emotion : {"anger", "happiness"}
    seed : int
    seconds : float
        Length of the take.
    fps : float
        Key times are whole frames at this rate.
    exaggeration : float
        1 for an animator's take; below 1 drops anticipation and overshoot
        and scales the moves (the performance model's underlying motion).
    """
    _check(emotion, seconds, fps)
    rng = _seed(emotion, seed, "keyed")
    n = round(seconds * fps) + 1
    keyed: dict[str, list[Key]] = {}
    curves = []
    for ch in CHANNELS:
        partner = _partner(ch)
        if partner is not None and partner in keyed:
            keys = _copy_timing(rng, keyed[partner], ch, emotion)
        else:
            keys = _channel_keys(rng, ch, emotion, n, exaggeration)
        if exaggeration != 1.0:
            rest, _ = _activity(ch, emotion)
            keys = [
                Key(
                    k.time,
                    rest + (k.value - rest) * exaggeration,
                    k.interpolation,
                    k.in_slope * exaggeration,
                    k.out_slope * exaggeration,
                    k.in_weight,
                    k.out_weight,
                    k.tangent_type,
                    k.breakdown,
                )
                for k in keys
            ]
        keyed[ch] = keys
        curves.append(Curve(ch, keys))
    meta = {
        "emotion": emotion,
        "name": f"example-{emotion}-{seed}",
        "generator": "stylize.synthetic",
        "seed": int(seed),
        "kind": "keyed",
    }
    return Take.from_curves(curves, fps=float(fps), rig="arkit", meta=meta)


def performance_take(emotion: str, seed: int, seconds: float, fps: float = 60) -> Take:
    """A dense, human-like mocap stand-in: a key per frame (module docstring)."""
    _check(emotion, seconds, fps)
    base = keyed_take(emotion, seed + 7919, seconds, 30, exaggeration=0.75)
    rng = _seed(emotion, seed, "performance")
    n = round(seconds * fps) + 1
    frames = np.arange(n)
    drift = gaussian_filter1d(rng.normal(0, 1, n), 0.8 * fps)
    drift = drift / max(np.abs(drift).max(), 1e-9) * 0.3 * 30  # up to +-0.3 s, in base frames
    src = np.clip(frames * (30 / fps) + drift * np.sin(np.pi * frames / max(n - 1, 1)), 0, (n - 1) * 30 / fps)
    curves = []
    for ch in CHANNELS:
        v = gaussian_filter1d(base[ch].evaluate(src), 2.5)
        scale = 0.3 if ch in ROTATIONS else 1.0
        v = v + scale * (
            rng.normal(0, 0.006, n) + 0.01 * gaussian_filter1d(rng.normal(0, 1, n), fps) * np.sqrt(fps)
        )
        if ch not in ROTATIONS:
            v = np.clip(v, 0.0, 1.0)
        curves.append(Curve.from_samples(ch, v, start=0.0, step=1.0))
    meta = {
        "emotion": emotion,
        "name": f"performance-{emotion}-{seed}",
        "generator": "stylize.synthetic",
        "seed": int(seed),
        "kind": "performance",
    }
    return Take.from_curves(curves, fps=float(fps), rig="arkit", meta=meta)
