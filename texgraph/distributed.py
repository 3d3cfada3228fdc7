"""Where a render's strips come from: this process, or a Dask distributed cluster.

A *strip* is a row of the interpreter's tiles (:func:`texgraph.backends.interp.strips`): the unit
that is rendered, sent back and written (:mod:`texgraph.io.streaming`).  :func:`local_strips`
renders them here, tile by tile.  :class:`Cluster` sends them to a Dask cluster, a running one
(``--scheduler ADDRESS``) or one it starts on this machine (``--workers N``):

* each file's graph (with its textures, its params and a scene's mesh records) is scattered to the
  workers once; each strip is one task, ``evaluate_strip`` of that graph;
* at most :attr:`Cluster.window` strips are in flight, over all files of a batch together (the
  next file's strips start while the last of this one's finish); the results are taken in order,
  written, and dropped, so the client holds a bounded number of strips whatever the image size;
* a worker lost mid-bake has its strips re-run elsewhere by Dask's scheduler (a task that raises is
  retried :data:`RETRIES` times);
* a strip's pixels are those the single-process render gives, bit for bit: the same tiles, the
  same numpy code.

``distributed`` is an optional dependency (``pip install texgraph[dask]``), imported only here and
only when a cluster is asked for.
"""
from __future__ import annotations

import collections
import contextlib
import itertools
import secrets
from typing import Any, Callable, Iterator

import numpy as np

from .backends import interp
from .diagnostics import Diagnostic

RETRIES = 3
CONNECT_TIMEOUT = 10.0  # seconds to reach a --scheduler


class ClusterError(Exception):
    """The cluster cannot be reached or used (exit 2: this machine cannot do what was asked)."""

    def __init__(self, message: str, hint: str | None = None):
        super().__init__(message)
        self.diagnostic = Diagnostic(message, None, hint=hint)


def local_strips(graph, width: int, height: int, *, params=None, extra=None, precision: str = "f32",
                 tile_pixels: int = interp.DEFAULT_TILE,
                 progress: Callable[[int, int], None] | None = None,
                 uv_offset: tuple[int, int] | None = None,
                 jobs: int = 1) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    """The strips of ``graph``'s outputs rendered in this process, top to bottom, from the tiles
    :func:`interp.evaluate_tiles` yields (``jobs`` of them evaluated at once)."""
    dtype = interp.PRECISIONS[precision]
    names = list(graph.outputs)
    rows: dict[str, np.ndarray] | None = None
    for x0, y0, w, h, values in interp.evaluate_tiles(graph, width, height, precision=precision, params=params,
                                                      tile_pixels=tile_pixels, extra=extra, progress=progress,
                                                      uv_offset=uv_offset, jobs=jobs):
        if x0 == 0:
            rows = {n: np.empty((h, width, v.shape[2]), dtype=dtype) for n, v in values.items()}
        for n in names:
            rows[n][:, x0:x0 + w] = values[n]
        if x0 + w == width:
            yield y0, rows
            rows = None


def whole_strips(pixels: dict[str, np.ndarray], strip_rows: int) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    """Strips of images already rendered whole (the GL backend), for the same writer."""
    height = next(iter(pixels.values())).shape[0] if pixels else 0
    for y0 in range(0, height, strip_rows):
        yield y0, {n: p[y0:y0 + strip_rows] for n, p in pixels.items()}


def _render_strip(job: dict, y0: int, h: int) -> dict[str, np.ndarray]:
    """A worker's task: one strip of one job (see :meth:`Cluster.job`)."""
    return interp.evaluate_strip(job["graph"], job["width"], job["height"], y0, h, precision=job["precision"],
                                 params=job["params"], tile_pixels=job["tile_pixels"], extra=job["extra"],
                                 uv_offset=job["uv_offset"])


class Cluster:
    """A Dask client (and, with ``workers``, the local cluster it started); a context manager."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 timeout: float = CONNECT_TIMEOUT):
        try:
            import distributed
        except ImportError:
            raise ClusterError("--scheduler and --workers need Dask's 'distributed' package",
                               hint="pip install 'texgraph[dask]'") from None
        self._distributed = distributed
        self._stack = contextlib.ExitStack()
        self._jobs: list[dict] = []
        self._queue: collections.deque = collections.deque()  # (job index, y0, future), submission order
        self._todo: Iterator[tuple[int, int, int]] = iter(())
        self._dropped: set[int] = set()
        self._scattered: dict[int, Any] = {}
        self._token = secrets.token_hex(4)
        self._stack.enter_context(_quiet_dask())  # for the cluster's whole life: its threads log too
        try:
            if scheduler is None:
                cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                   dashboard_address=None, silence_logs=50)
                self._stack.enter_context(cluster)
                self.client = self._stack.enter_context(distributed.Client(cluster, timeout=timeout))
                self.where = f"a local cluster of {workers} worker{'s' if workers != 1 else ''}"
            else:
                self.client = self._stack.enter_context(distributed.Client(scheduler, timeout=timeout))
                self.where = f"the Dask scheduler at {scheduler}"
        except (OSError, TimeoutError, ValueError) as e:  # ValueError: a malformed address
            self._stack.close()
            what = f"cannot reach the Dask scheduler at '{scheduler}'" if scheduler else \
                "cannot start a local Dask cluster"
            raise ClusterError(f"{what}: {_reason(e)}",
                               hint="start one with 'dask scheduler' and 'dask worker ADDRESS', and give the "
                                    "address it prints (tcp://HOST:PORT)" if scheduler else None) from None
        n = len(self.client.scheduler_info(n_workers=-1).get("workers", {}))
        self.window = max(4, 2 * n + 2)

    def __enter__(self) -> "Cluster":
        return self

    def __exit__(self, *exc) -> None:
        self._queue.clear()
        with _quiet_dask(), contextlib.suppress(Exception):
            self._stack.close()

    def job(self, graph, width: int, height: int, *, params=None, extra=None, precision: str = "f32",
            tile_pixels: int = interp.DEFAULT_TILE, uv_offset: tuple[int, int] | None = None) -> int:
        """Add a render to the queue (its strips are sent as the window allows); its index for
        :meth:`strips`.  Jobs are read in the order they were added."""
        index = len(self._jobs)
        self._jobs.append(dict(graph=graph, width=width, height=height, params=params, extra=extra,
                               precision=precision, tile_pixels=tile_pixels, uv_offset=uv_offset))
        todo = [(index, y0, h) for y0, h in interp.strips(width, height, tile_pixels)]
        self._jobs[index]["count"] = len(todo)
        self._todo = itertools.chain(self._todo, todo)
        return index

    def _fill(self) -> None:
        while len(self._queue) < self.window:
            nxt = next((t for t in self._todo if t[0] not in self._dropped), None)
            if nxt is None:
                return
            index, y0, h = nxt
            if index not in self._scattered:
                # in a list: a dict given alone would be scattered value by value, under its own keys
                self._scattered[index] = self.client.scatter([self._jobs[index]], broadcast=True, hash=False)[0]
            future = self.client.submit(_render_strip, self._scattered[index], y0, h, retries=RETRIES, pure=False,
                                        key=f"texgraph-strip-{self._token}-{index}-{y0}")
            self._queue.append((index, y0, future))

    def strips(self, index: int, progress: Callable[[int, int], None] | None = None
               ) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        """Job ``index``'s strips, top to bottom, as the cluster renders them.  Closing the iterator
        early (a failed write) drops the job's remaining strips."""
        total, done = self._jobs[index]["count"], 0
        try:
            while done < total:
                self._fill()
                if not self._queue or self._queue[0][0] != index:
                    raise RuntimeError(f"strips of job {index} read out of order")
                _, y0, future = self._queue.popleft()
                try:
                    with _quiet_dask():
                        rows = future.result()
                except (OSError, TimeoutError, self._distributed.comm.CommClosedError) as e:
                    raise ClusterError(f"lost the connection to {self.where}: {_reason(e)}") from None
                except self._distributed.client.FutureCancelledError as e:
                    raise ClusterError(f"{self.where} cancelled the render: {_reason(e)}") from None
                except Exception as e:  # KilledWorker: the strip's workers died too often
                    if type(e).__name__ == "KilledWorker":
                        raise ClusterError(f"{self.where}: workers died rendering rows {y0}.. "
                                           f"({RETRIES} tries)") from None
                    raise
                del future
                done += 1
                if progress:
                    progress(done, total)
                yield y0, rows
        finally:
            if done < total:
                self._dropped.add(index)
                self._queue = collections.deque(q for q in self._queue if q[0] != index)
            self._scattered.pop(index, None)
            self._jobs[index]["extra"] = self._jobs[index]["graph"] = None


def _reason(e: BaseException) -> str:
    text = str(e).splitlines()[0] if str(e) else type(e).__name__
    return text[:300]


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's own log lines (a lost connection, a worker's restart) off stderr, which carries
    texgraph's diagnostics and progress."""
    import logging

    loggers = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


__all__ = ["Cluster", "ClusterError", "local_strips", "whole_strips"]
