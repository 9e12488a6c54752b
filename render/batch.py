"""The child process: one Blender session renders a batch of clips (bpy).

Run as ``python -m render batch JOB.json`` by :mod:`render.child`; never
imported by the parent (bpy is not re-entrant, so each batch gets its own
process).  The job file says what to do (``mode``):

- ``clips``: render each clip to MP4 (frames to PNG, ffmpeg to H.264);
- ``export-blend``: write a take onto a rig and save a .blend for an animator;
- ``import-blend``: read a .blend's action back into a take file.

Progress goes to stdout as lines ``@@toonface {json}`` (Blender's own chatter
is ignored by the parent); the results go to ``job["results"]`` as JSON.  A
clip that fails is reported and the batch goes on (unless ``fail_fast``); no
partial MP4 is left: frames render into a temporary folder, the MP4 is
encoded under a temporary name and renamed only when complete.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

import bpy

from common.atomic import atomic_path
from common.errors import ToonfaceError
from curves.model import Take
from render import action as A
from render import scene as S
from render.encode import check_wav, encode_mp4, readable
from render.rig import Rig, load_rig
from render.timing import clip_frame_times

PREFIX = "@@toonface "


def emit(event: str, **data: Any) -> None:
    """One progress line for the parent."""
    print(PREFIX + json.dumps({"event": event, **data}), flush=True)


def read_blend_take(path: str | Path, action_name: str | None = None) -> Take:
    """The take held by a .blend's action (toonface's own, or the first with face channels)."""
    path = Path(path)
    if not path.is_file():
        raise ToonfaceError("take .blend does not exist", path=path)
    try:
        with bpy.data.libraries.load(str(path), link=False) as (src, dst):
            dst.actions = list(src.actions)
            dst.scenes = list(src.scenes)[:1]
    except (OSError, RuntimeError, ValueError) as exc:
        raise ToonfaceError(f"cannot read .blend ({str(exc).strip()})", path=path) from None
    actions = [a for a in dst.actions if a is not None]
    if action_name is not None:
        actions = [a for a in actions if a.name == action_name]
    if not actions:
        what = f"no action named {action_name!r}" if action_name else "no action"
        raise ToonfaceError(f".blend has {what}", path=path)
    actions.sort(key=lambda a: "toonface_keys" not in a)
    fps = None
    if dst.scenes and dst.scenes[0] is not None:
        r = dst.scenes[0].render
        fps = r.fps / r.fps_base
    last: ToonfaceError | None = None
    for act in actions:
        try:
            take = A.take_from_action(act, fps=None if "toonface_fps" in act else fps)
        except ToonfaceError as exc:
            last = exc
            continue
        take.meta["source"] = str(path)
        # the .blend's scene came along (for its fps) with its objects: drop it all, so
        # that the rig built next gets its own names (ToonHead, not ToonHead.001)
        S.reset_scene()
        return take
    raise ToonfaceError(f"no action with face channels ({last})", path=path)


def read_any_take(path: str | Path) -> Take:
    p = Path(path)
    if p.suffix.lower() == ".blend":
        return read_blend_take(p)
    if not p.is_file():
        raise ToonfaceError("take file does not exist", path=p)
    from curves.formats import read_take

    return read_take(p)


def setup(spec: dict[str, Any], settings: S.RenderSettings) -> tuple[Take, Rig, dict[str, Any]]:
    """Fresh scene, take, rig, action, camera: everything but the frames."""
    take = read_any_take(spec["take"])  # a .blend take is loaded and dropped again
    scene = S.reset_scene()
    rig = load_rig(spec.get("rig") or "toonface-head")
    S.configure(scene, settings)
    name = f"toonface:{spec.get('clip_id', 'take')}"
    _, cmap = A.apply_take(take, rig, spec.get("channel_map") or None, name=name)
    if rig.procedural:
        S.head_camera(scene)
    else:
        bpy.context.view_layer.update()
        lo, hi = rig.face_box()
        S.frame_camera(scene, lo, hi, margin=1.25, plane="centre")
    return take, rig, {"missing_channels": cmap.missing, "mapped": cmap.pairs}


def render_frames(take: Take, folder: Path, fps: float | None, clip_id: str) -> int:
    """Render every clip frame of ``take`` to ``folder/f_00000.png`` ...; return the count."""
    scene = bpy.context.scene
    times = clip_frame_times(take, fps)
    for i, t in enumerate(times):
        whole = math.floor(t + 1e-9)
        scene.frame_set(int(whole), subframe=float(max(t - whole, 0.0)))
        scene.render.filepath = str(folder / f"f_{i:05d}.png")
        bpy.ops.render.render(write_still=True)
        emit("frame", clip_id=clip_id, frame=i, frames=len(times))
    return len(times)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def render_clip(spec: dict[str, Any], settings: S.RenderSettings) -> dict[str, Any]:
    """Render one clip; every failure becomes ``{"ok": False, "error": ...}`` naming the clip."""
    clip_id = spec["clip_id"]
    out = Path(spec["out"])
    result: dict[str, Any] = {"clip_id": clip_id, "ok": False, "path": str(out)}
    frames_dir: Path | None = None
    t0 = time.perf_counter()
    try:
        if not out.parent.is_dir():
            raise ToonfaceError("output folder does not exist", path=out.parent)
        if spec.get("audio"):
            check_wav(spec["audio"])
        take, _, info = setup(spec, settings)
        result.update(info)
        if info["missing_channels"]:
            emit("missing", clip_id=clip_id, channels=info["missing_channels"])
        try:
            frames_dir = Path(tempfile.mkdtemp(prefix=f".{clip_id}.frames.", dir=out.parent))
        except OSError as exc:
            raise ToonfaceError(f"output folder is not writable ({exc.strerror})", path=out.parent) from None
        n = render_frames(take, frames_dir, settings.fps, clip_id)
        fps = settings.fps or take.fps
        with atomic_path(out) as tmp:
            encode_mp4(frames_dir / "f_%05d.png", n, fps, tmp, spec.get("audio"))
        readable(out)
        if spec.get("keep_frames"):
            keep = Path(spec["keep_frames"])
            keep.mkdir(parents=True, exist_ok=True)
            for f in sorted(frames_dir.glob("f_*.png")):
                shutil.copy2(f, keep / f.name)
        result.update(ok=True, frames=n, fps=fps, duration=n / fps, sha256=_sha256(out))
        result.update(width=settings.width, height=settings.height, audio=bool(spec.get("audio")))
    except ToonfaceError as exc:
        result["error"] = f"clip {clip_id!r}: {exc}"
    except Exception as exc:  # a Blender/ffmpeg surprise must not stop the batch
        result["error"] = f"clip {clip_id!r}: {type(exc).__name__}: {exc}"
        result["traceback"] = traceback.format_exc()
    finally:
        if frames_dir is not None:
            shutil.rmtree(frames_dir, ignore_errors=True)
    result["seconds"] = time.perf_counter() - t0
    emit("clip", **{k: v for k, v in result.items() if k != "traceback"})
    return result


def _settings(raw: dict[str, Any]) -> S.RenderSettings:
    return S.RenderSettings(
        engine=raw.get("engine", "workbench"),
        width=int(raw.get("width", 640)),
        height=int(raw.get("height", 480)),
        samples=int(raw.get("samples", 16)),
        fps=raw.get("fps"),
    )


def run_clips(job: dict[str, Any]) -> list[dict[str, Any]]:
    settings = _settings(job.get("render", {}))
    results = []
    for spec in job["clips"]:
        r = render_clip(spec, settings)
        results.append(r)
        if not r["ok"] and job.get("fail_fast"):
            break
    return results


def run_export(job: dict[str, Any]) -> list[dict[str, Any]]:
    """Take + rig -> .blend (the take as an action, scene fps and range set, camera in place)."""
    out = Path(job["out"])
    try:
        _, _, info = setup(job, _settings(job.get("render", {})))
        with atomic_path(out) as tmp:
            bpy.ops.wm.save_as_mainfile(filepath=str(tmp), copy=True, compress=False)
        readable(out)
        return [{"ok": True, "path": str(out), **info}]
    except ToonfaceError as exc:
        return [{"ok": False, "error": str(exc)}]


def run_import(job: dict[str, Any]) -> list[dict[str, Any]]:
    """.blend -> take file (any format ``curves.formats.write_take`` writes)."""
    from curves.formats import write_take

    try:
        S.reset_scene()
        take = read_blend_take(job["blend"], job.get("action"))
        write_take(take, job["out"])
        return [{"ok": True, "path": job["out"], "channels": take.channels, "keys": take.key_count}]
    except ToonfaceError as exc:
        return [{"ok": False, "error": str(exc)}]


MODES = {"clips": run_clips, "export-blend": run_export, "import-blend": run_import}


def main(job_path: str) -> int:
    job = json.loads(Path(job_path).read_text(encoding="utf-8"))
    results = MODES[job.get("mode", "clips")](job)
    Path(job["results"]).write_text(json.dumps(results), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
