"""Render every clip of a stimulus manifest to MP4 (parent side, no bpy).

:func:`render_clips` splits the clips into ``jobs`` batches, renders each
batch in its own child Blender process (:mod:`render.batch`), shows clips
and frames on progress bars, and writes the clip manifest
(``data_schema/clips.py``) of the clips that rendered.  A failing clip does
not stop the others unless ``fail_fast``; the summary lists it.  Every MP4
is written under a temporary name and renamed when complete.
"""

from __future__ import annotations

import json
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from common.atomic import atomic_write
from common.errors import ToonfaceError
from data_schema.clips import ClipEntry, ClipManifest
from data_schema.stimuli import RenderOptions, load_stimuli, resolve
from render.child import run_job
from render.timing import clip_frame_count


@dataclass(frozen=True)
class ClipFailure:
    """A clip that did not render, and why (the message names the clip)."""

    clip_id: str
    error: str


@dataclass
class RenderSummary:
    """What :func:`render_clips` did.

    Attributes
    ----------
    clips : list of dict
        One result per rendered clip (clip_id, path, frames, fps, duration,
        sha256, width, height, audio, missing_channels, seconds).
    failed : list of ClipFailure
    missing : dict
        clip_id -> take channels the rig lacks (rendered without them).
    manifest : Path or None
        The clip manifest written (None if no clip rendered).
    seconds : float
        Wall time.
    """

    clips: list[dict[str, Any]] = field(default_factory=list)
    failed: list[ClipFailure] = field(default_factory=list)
    missing: dict[str, list[str]] = field(default_factory=dict)
    manifest: Path | None = None
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failed


def _frames_hint(take_path: Path, fps: float | None) -> int:
    """Frames a clip will have, for the progress bar (0 if the parent cannot tell)."""
    if take_path.suffix.lower() == ".blend" or not take_path.is_file():
        return 0
    try:
        from curves.formats import read_take

        return clip_frame_count(read_take(take_path), fps)
    except Exception:  # the child reports the real error for this clip
        return 0


def _batches(specs: list[dict[str, Any]], jobs: int) -> list[list[dict[str, Any]]]:
    """Longest clips first into the emptiest batch (balanced wall time)."""
    bins: list[list[dict[str, Any]]] = [[] for _ in range(max(1, min(jobs, len(specs))))]
    load = [0] * len(bins)
    for s in sorted(specs, key=lambda s: -s["_frames"]):
        i = load.index(min(load))
        bins[i].append(s)
        load[i] += max(s["_frames"], 1)
    return [b for b in bins if b]


def _prepare_out(out_dir: Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ToonfaceError(f"cannot create the output folder ({exc.strerror})", path=out_dir) from None
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise ToonfaceError("output folder is not writable", path=out_dir)


def render_clips(
    manifest: str | Path,
    out_dir: str | Path,
    jobs: int = 1,
    progress: bool = True,
    executor: Any = None,
    fail_fast: bool = False,
    keep_frames: bool = False,
    overrides: dict[str, Any] | None = None,
) -> RenderSummary:
    """Render every clip of the stimulus manifest ``manifest`` into ``out_dir``.

    Parameters
    ----------
    manifest : path
        Stimulus manifest (``data_schema/stimuli.py``).
    out_dir : path
        Folder for ``<clip_id>.mp4`` and ``manifest.json`` (created if needed).
    jobs : int
        Batches rendered side by side, each in its own Blender process.
    progress : bool
        Show tqdm bars for clips and frames.
    executor : optional
        Anything with ``.submit(fn, *args)`` returning futures (a
        ``concurrent.futures`` executor, a dask ``distributed.Client``);
        each batch is still a child process where it runs.  Frame progress
        is shown only for local runs.
    fail_fast : bool
        Stop a batch at its first failing clip.
    keep_frames : bool
        Also keep each clip's PNG frames in ``out_dir/<clip_id>.frames/``.
    overrides : dict, optional
        Replace fields of the manifest's ``render`` block (engine, width,
        height, samples, fps), validated like the manifest.

    Returns
    -------
    RenderSummary
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    stim, base = load_stimuli(manifest)
    out_dir = Path(out_dir).resolve()
    _prepare_out(out_dir)
    if overrides:
        try:
            stim.render = RenderOptions.model_validate({**stim.render.model_dump(), **overrides})
        except ValidationError as exc:
            err = exc.errors()[0]
            where = ".".join(str(p) for p in err["loc"])
            raise ToonfaceError(f"render option {where}: {err['msg']}") from None
    render_opts = stim.render.model_dump()
    specs = []
    for c in stim.clips:
        take = resolve(base, c.take)
        rig = c.rig if c.rig == "toonface-head" else str(resolve(base, c.rig))
        specs.append(
            {
                "clip_id": c.clip_id,
                "take": str(take),
                "rig": rig,
                "audio": None if c.audio is None else str(resolve(base, c.audio)),
                "channel_map": c.channel_map,
                "condition": c.condition,
                "emotion": c.emotion,
                "example": c.example,
                "out": str(out_dir / f"{c.clip_id}.mp4"),
                "keep_frames": str(out_dir / f"{c.clip_id}.frames") if keep_frames else None,
                "_frames": _frames_hint(take, stim.render.fps),
            }
        )
    batches = _batches(specs, jobs)
    total_frames = sum(s["_frames"] for s in specs)
    bar_clips = tqdm(total=len(specs), desc="clips", unit="clip", disable=not progress, position=0)
    bar_frames = tqdm(total=total_frames or None, desc="frames", unit="frame", disable=not progress,
                      position=1)  # fmt: skip
    lock = threading.Lock()
    hints = {s["clip_id"]: s["_frames"] for s in specs}

    def on_event(ev: dict[str, Any]) -> None:
        with lock:
            if ev.get("event") == "frame":
                bar_frames.update(1)
            elif ev.get("event") == "clip":
                bar_clips.update(1)
                if not ev.get("ok"):
                    bar_clips.write(f"toonface: {ev.get('error')}")
                    hint = hints.get(ev.get("clip_id"), 0)
                    if bar_frames.total:  # the frames this clip will not render
                        bar_frames.total = max(bar_frames.n, bar_frames.total - hint)
                        bar_frames.refresh()

    job_dicts = [
        {"mode": "clips", "render": render_opts, "fail_fast": fail_fast,
         "clips": [{k: v for k, v in s.items() if not k.startswith("_")} for s in b]}
        for b in batches
    ]  # fmt: skip
    results: list[dict[str, Any]] = []
    try:
        if executor is None:
            with ThreadPoolExecutor(max_workers=len(job_dicts)) as pool:
                futures = [pool.submit(run_job, j, on_event) for j in job_dicts]
                for f in futures:
                    results += f.result()
        else:
            futures = [executor.submit(run_job, j) for j in job_dicts]
            for f in futures:
                batch = f.result()
                results += batch
                for r in batch:
                    on_event({"event": "clip", **r})
    finally:
        bar_frames.close()
        bar_clips.close()
    return _summarize(results, specs, out_dir, t0)


def _summarize(results: list[dict[str, Any]], specs: list[dict[str, Any]], out_dir: Path,
               t0: float) -> RenderSummary:  # fmt: skip
    stim_by_id = {s["clip_id"]: s for s in specs}
    summary = RenderSummary()
    got = set()
    for r in results:
        cid = r.get("clip_id", "?")
        got.add(cid)
        if r.get("missing_channels"):
            summary.missing[cid] = list(r["missing_channels"])
        if r.get("ok"):
            summary.clips.append(r)
        else:
            summary.failed.append(ClipFailure(cid, str(r.get("error", "unknown error"))))
    for cid in stim_by_id:
        if cid not in got:
            summary.failed.append(ClipFailure(cid, f"clip {cid!r}: not rendered (an earlier clip failed)"))
    order = {c: i for i, c in enumerate(stim_by_id)}
    summary.clips.sort(key=lambda r: order.get(r["clip_id"], 0))
    summary.manifest = write_clip_manifest(summary.clips, out_dir, stim_by_id)
    summary.seconds = time.perf_counter() - t0
    with atomic_write(out_dir / "render-summary.json") as fh:
        json.dump(
            {
                "rendered": [r["clip_id"] for r in summary.clips],
                "failed": [{"clip_id": f.clip_id, "error": f.error} for f in summary.failed],
                "missing_channels": summary.missing,
                "seconds": round(summary.seconds, 3),
            },
            fh,
            indent=2,
        )
    return summary


def write_clip_manifest(results: list[dict[str, Any]], out_dir: Path,
                        labels: dict[str, dict[str, Any]] | None = None) -> Path:  # fmt: skip
    """Write ``out_dir/manifest.json`` (``data_schema/clips.py``) for the rendered clips."""
    entries = []
    for r in results:
        lab = (labels or {}).get(r["clip_id"], {})
        entries.append(
            ClipEntry(
                clip_id=r["clip_id"],
                condition=r.get("condition") or lab.get("condition", "unknown"),
                emotion=r.get("emotion") or lab.get("emotion", "unknown"),
                example=int(r.get("example") or lab.get("example", 1)),
                path=Path(r["path"]).name,
                frames=int(r["frames"]),
                fps=float(r["fps"]),
                duration=float(r["duration"]),
                sha256=r["sha256"],
                width=int(r["width"]),
                height=int(r["height"]),
                audio=bool(r["audio"]),
            )
        )
    doc = ClipManifest(clips=entries).model_dump(by_alias=True)
    path = out_dir / "manifest.json"
    with atomic_write(path) as fh:
        json.dump(doc, fh, indent=2)
        fh.write("\n")
    return path
