"""Run a job in a child Blender process and collect its results (parent side, no bpy).

bpy is not re-entrant, so every batch of clips gets its own
``python -m render batch JOB.json`` process.  :func:`run_job` is a plain
module-level function, so it can also be sent to a ``concurrent.futures``
executor or a dask ``distributed.Client`` (``.submit(run_job, job)``).
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

PREFIX = "@@toonface "
REPO = Path(__file__).resolve().parents[1]


def run_job(job: dict[str, Any], on_event: Callable[[dict[str, Any]], None] | None = None) -> list[dict]:
    """Run ``job`` (see :mod:`render.batch`) in a child process; return its result list.

    ``on_event`` receives each progress event (``frame``, ``clip``,
    ``missing``) as it arrives.  If the child dies, every clip of the job
    that has no result comes back failed, with the child's last words.
    """
    with tempfile.TemporaryDirectory(prefix="toonface-job-") as tmp:
        job = dict(job, results=str(Path(tmp) / "results.json"))
        job_path = Path(tmp) / "job.json"
        job_path.write_text(json.dumps(job), encoding="utf-8")
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
        proc = subprocess.Popen(
            [sys.executable, "-m", "render", "batch", str(job_path)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp,
        )  # fmt: skip
        tail: collections.deque[str] = collections.deque(maxlen=30)
        drain = threading.Thread(target=lambda: tail.extend(proc.stderr), daemon=True)  # type: ignore[arg-type]
        drain.start()
        seen: list[dict[str, Any]] = []
        assert proc.stdout is not None
        for line in proc.stdout:
            if not line.startswith(PREFIX):
                continue
            try:
                event = json.loads(line[len(PREFIX) :])
            except json.JSONDecodeError:
                continue
            if event.get("event") == "clip":
                seen.append(event)
            if on_event is not None:
                on_event(event)
        rc = proc.wait()
        drain.join(timeout=5)
        results_file = Path(job["results"])
        if rc == 0 and results_file.is_file():
            return json.loads(results_file.read_text(encoding="utf-8"))
        last = next((ln.strip() for ln in reversed(tail) if ln.strip() and "EGL" not in ln), "no message")
        done = {e["clip_id"] for e in seen}
        why = f"render process exited with status {rc}: {last}"
        lost = [
            {"clip_id": c["clip_id"], "ok": False, "error": f"clip {c['clip_id']!r}: {why}"}
            for c in job.get("clips", [])
            if c["clip_id"] not in done
        ]
        if not job.get("clips"):
            lost = [{"ok": False, "error": why}]
        return [{k: v for k, v in e.items() if k != "event"} for e in seen] + lost
