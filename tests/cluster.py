"""Dask workers that share no disk with the driver (fixtures of the cluster tests).

Each worker is a ``dask worker`` process of this environment (as on each
machine of a real cluster), started in its own temporary working folder and,
where ``unshare`` may make a mount namespace (as root can), with an empty
tmpfs mounted over the driver's folder, so nothing of the driver's exists
for it.  Used by ``tests/test_render_cluster.py`` and the quick run of
``tests/test_protocol_e2e.py``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def can_hide(folder: Path) -> bool:
    """Whether this process may start a child in a mount namespace with ``folder`` hidden."""
    if shutil.which("unshare") is None:
        return False
    probe = folder / ".toonface-hidden-probe"
    probe.write_text("x", encoding="utf-8")
    try:
        script = f"mount -t tmpfs tmpfs '{folder}' && test ! -e '{probe}'"
        return subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True).returncode == 0
    finally:
        probe.unlink()


@contextmanager
def hidden_workers(address: str, root: Path, hidden: Path, n: int = 2) -> Iterator[bool]:
    """``n`` workers of the scheduler at ``address``, in ``root/worker<i>``, ``hidden`` hidden from them.

    Yields whether the folder could be hidden (else the workers only run in
    folders of their own); the workers are stopped on exit.
    """
    hide = can_hide(hidden)
    procs = []
    try:
        for i in range(n):
            wdir = root / f"worker{i}"
            wdir.mkdir(parents=True)
            dask = [str(Path(sys.executable).with_name("dask")), "worker", address, "--nworkers", "1",
                    "--nthreads", "1", "--no-dashboard", "--local-directory", str(wdir)]  # fmt: skip
            unshared = ["unshare", "-m", "sh", "-c", f"mount -t tmpfs tmpfs '{hidden}' && exec \"$@\"", "sh"]
            env = dict(os.environ, TMPDIR=str(wdir))
            procs.append(subprocess.Popen([*unshared, *dask] if hide else dask, cwd=wdir, env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))  # fmt: skip
        yield hide
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
