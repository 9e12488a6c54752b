"""Where the batches of the stylize and render stages run: here, or on a Dask cluster.

``--executor local`` runs batches in a process pool of ``-j N`` workers (in
this process when N is 1); ``--executor dask://HOST:PORT`` sends them to the
scheduler of an existing Dask distributed cluster.  Both are given to the
stages as a :class:`concurrent.futures.Executor` (Dask's ``Client.get_executor()``
is one), so a stage has one code path: ``submit`` and collect.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, TypeVar

from common.errors import ToonfaceError

T = TypeVar("T")


class InlineExecutor(cf.Executor):
    """Runs each submitted call at once in this process (``-j 1``; easy to debug)."""

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> cf.Future[T]:
        fut: cf.Future[T] = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if isinstance(exc, KeyboardInterrupt | SystemExit):
                raise
            fut.set_exception(exc)
        return fut


def parse_executor(spec: str) -> tuple[str, str | None]:
    """``"local"`` -> ("local", None); ``"dask://HOST:PORT"`` -> ("dask", "tcp://HOST:PORT")."""
    if spec == "local":
        return "local", None
    if spec.startswith("dask://"):
        hostport = spec[len("dask://") :]
        host, sep, port = hostport.rpartition(":")
        if not sep or not host or not port.isdigit():
            raise ToonfaceError(f"--executor {spec!r}: expected dask://HOST:PORT")
        return "dask", f"tcp://{hostport}"
    raise ToonfaceError(f"--executor {spec!r}: expected 'local' or 'dask://HOST:PORT'")


@contextlib.contextmanager
def open_executor(spec: str = "local", jobs: int = 1, timeout: float = 10.0) -> Iterator[cf.Executor]:
    """Yield the executor ``spec`` names; close it (never the cluster itself) afterwards."""
    kind, address = parse_executor(spec)
    if jobs < 1:
        raise ToonfaceError(f"-j {jobs}: the number of jobs must be at least 1")
    if kind == "local":
        if jobs == 1:
            yield InlineExecutor()
            return
        with cf.ProcessPoolExecutor(max_workers=jobs) as pool:
            yield pool
        return
    try:
        from distributed import Client
    except ImportError:
        raise ToonfaceError(
            f"--executor {spec}: dask distributed is not installed (pip install 'toonface[cluster]')"
        ) from None
    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ToonfaceError(f"--executor {spec}: cannot reach the Dask scheduler ({exc})") from None
    try:
        yield client.get_executor()
    finally:
        client.close()


def worker_threads(executor: Any) -> int | None:
    """The threads of every worker of a Dask cluster behind ``executor`` (None for a local executor)."""
    client = getattr(executor, "_client", None)
    if client is None or not hasattr(client, "nthreads"):
        return None
    try:
        return int(sum(client.nthreads().values()))
    except (OSError, TimeoutError):
        return None


def describe_executor(executor: Any) -> str:
    """`` (N workers, M threads)`` for a Dask executor, ``""`` otherwise (for the run's first line)."""
    client = getattr(executor, "_client", None)
    threads = worker_threads(executor)
    if client is None or threads is None:
        return ""
    return f" ({len(client.nthreads())} worker(s), {threads} thread(s))"


def map_ordered(
    executor: cf.Executor,
    fn: Callable[..., T],
    items: Sequence[Any],
    desc: str = "",
    progress: bool = True,
) -> list[T]:
    """Submit ``fn(item)`` for every item; return the results in item order, with a progress bar."""
    from tqdm import tqdm

    futures = [executor.submit(fn, item) for item in items]
    index = {id(f): i for i, f in enumerate(futures)}
    results: list[Any] = [None] * len(futures)
    done: Iterable[cf.Future[T]] = cf.as_completed(futures)
    with tqdm(total=len(futures), desc=desc, unit="job", disable=not progress, leave=False) as bar:
        try:
            for fut in done:
                results[index[id(fut)]] = fut.result()
                bar.update(1)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return results
