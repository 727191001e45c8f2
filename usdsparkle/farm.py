"""Farm rendering on Dask: chunks of frames as `dask.distributed` tasks.

Dask schedules, retries and reschedules; this module only says what a task is and collects
what comes back.

- A task is `render_chunk(job, frames)`: a few (time code, path) pairs of one `RenderJob`.
  The worker renders and writes each frame itself (atomically, `usdsparkle.batch`), so only
  small records travel back to the client, never pixels.
- Each worker process keeps its opened stage and its Renderer (GL context, compiled programs,
  GPU meshes and textures) in `_WorkerCache`, keyed by the scene file, its modification time
  and the settings, so every later chunk of the same scene starts drawing at once.
- GL work runs on one thread per process that owns the EGL context (a GL context is current
  on one thread only; Dask may run tasks on several threads).
- A chunk whose frames fail raises `ChunkFailed` after trying all of them, so Dask retries it
  (`retries`); what still fails comes back as `FrameFailed` records. A frame that fails on bad
  input (the scene is invalid at its time, or the image is too large for the worker's GL
  limits) is not retried: the task returns its record in a `ChunkResult`, as retrying cannot
  help, and Dask never logs it as an error. A worker that dies has its
  tasks rescheduled by the scheduler (a task that kills `allowed-failures` workers in a row
  comes back as KilledWorker and its frames are reported failed).

`distributed` is the optional extra `usdsparkle[farm]`; only the client side
(`farm_client`, `run_on_cluster`, `run_many_on_cluster`) imports it.
"""
from __future__ import annotations

import contextlib
import dataclasses
import glob
import logging
import os
import threading
import time as _time
import uuid
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Iterator

from .batch import (FrameDone, FrameError, FrameFailed, RenderJob, make_renderer, open_scene,
                    render_frame, render_size_problem, shading_notes)

Frame = tuple[float, str]            # (time code, output path)


class FarmUnavailable(RuntimeError):
    """`distributed` is not installed, or the scheduler cannot be reached."""


@dataclasses.dataclass(frozen=True)
class ChunkResult:
    """What a task returns: the frames it wrote, and those that failed on bad input (which a
    retry would fail again)."""

    done: list[FrameDone]
    failed: list[FrameFailed]


class ChunkFailed(Exception):
    """Some frames of a chunk failed (after the others were written): Dask retries the task.
    Carries what was written and what failed, as plain records."""

    def __init__(self, done: list[FrameDone], failed: list[FrameFailed]):
        super().__init__(done, failed)
        self.done = done
        self.failed = failed

    def __str__(self) -> str:
        return "; ".join(f"frame {f.time:.12g}: {f.error}" for f in self.failed)


# ------------------------------------------------------------------------- worker side
class _WorkerCache:
    """One process's opened stages and renderers, most recent last, a few of each kept.

    The stage is keyed by RenderJob.scene_key (file, mtime, purposes, camera): editing the
    file between runs reopens it. The renderer by RenderJob.renderer_key; an evicted one is
    released (moderngl does not free GL objects on garbage collection)."""

    def __init__(self, keep: int = 2):
        self.keep = keep
        self.scenes: OrderedDict[tuple, object] = OrderedDict()
        self.renderers: OrderedDict[tuple, object] = OrderedDict()

    def get(self, job: RenderJob) -> tuple[object, object, float]:
        """(stage scene, renderer, ms spent opening/creating what was not cached: 0 when both
        were)."""
        start = _time.perf_counter()
        cached = job.scene_key() in self.scenes and job.renderer_key() in self.renderers
        scene = self._lookup(self.scenes, job.scene_key(), lambda: open_scene(job), None)
        renderer = self._lookup(self.renderers, job.renderer_key(), lambda: make_renderer(job),
                                lambda r: r.release())
        return scene, renderer, 0.0 if cached else (_time.perf_counter() - start) * 1000.0

    def _lookup(self, table: OrderedDict, key: tuple, make, release):
        if key in table:
            table.move_to_end(key)
            return table[key]
        value = table[key] = make()
        while len(table) > self.keep:
            _, old = table.popitem(last=False)
            if release is not None:
                release(old)
        return value


_CACHE = _WorkerCache()
_GL_THREAD: ThreadPoolExecutor | None = None
_GL_THREAD_LOCK = threading.Lock()


def _gl_thread() -> ThreadPoolExecutor:
    """The process's one GL thread (created on first use; it owns the EGL context)."""
    global _GL_THREAD
    with _GL_THREAD_LOCK:
        if _GL_THREAD is None:
            _GL_THREAD = ThreadPoolExecutor(max_workers=1, thread_name_prefix="usdsparkle-gl")
        return _GL_THREAD


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def render_chunk(job: RenderJob, frames: list[Frame]) -> ChunkResult:
    """The Dask task: render and write `frames` of `job` on this worker; returns a ChunkResult
    (every frame written, or failed on bad input), or raises ChunkFailed when a frame failed
    in a way a retry may mend (after trying every one)."""
    worker = _worker_name()
    return _gl_thread().submit(_render_chunk_here, job, list(frames), worker).result()


def _outcome(done: list[FrameDone], failed: list[FrameFailed]) -> ChunkResult:
    """Return the records when retrying cannot help (no failure, or each is bad input); else
    raise ChunkFailed so that Dask retries the task."""
    if any(not f.bad_input for f in failed):
        raise ChunkFailed(done, failed)
    return ChunkResult(done, failed)


def _render_chunk_here(job: RenderJob, frames: list[Frame], worker: str) -> ChunkResult:
    """The chunk on this worker's GL thread. The loader's warnings travel back in each
    FrameDone (the client prints them once each, as a serial render does) instead of going to
    the worker's log, which the client's terminal never sees (or sees without `warning:`)."""
    from .scene.errors import LOG
    disabled, LOG.disabled = LOG.disabled, True
    try:
        return _render_chunk_logged_off(job, frames, worker)
    finally:
        LOG.disabled = disabled


def _render_chunk_logged_off(job: RenderJob, frames: list[Frame], worker: str) -> ChunkResult:
    done: list[FrameDone] = []
    failed: list[FrameFailed] = []
    try:
        scene, renderer, setup_ms = _CACHE.get(job)
    except Exception as exc:  # noqa: BLE001 - reported per frame (retried unless bad input)
        from .scene import SceneError
        known = isinstance(exc, (SceneError, FrameError))
        bad = isinstance(exc, SceneError) or getattr(exc, "bad_input", False)
        message = str(exc) if known else f"{type(exc).__name__}: {exc}"
        return _outcome([], [FrameFailed(t, p, message, bad_input=bad) for t, p in frames])
    too_large = render_size_problem(job, renderer) if job.backend == "gl" else None
    if too_large:  # this worker's GL limits, checked before any target is allocated
        return _outcome([], [FrameFailed(t, p, too_large, bad_input=True) for t, p in frames])
    for time, path in frames:
        scene_warnings: list[str] = []
        try:
            ms = render_frame(job, scene, renderer, time, path, scene_warnings)
        except FrameError as exc:
            failed.append(FrameFailed(time, path, str(exc), bad_input=exc.bad_input))
            continue
        except Exception as exc:  # noqa: BLE001 - any failure of one frame is that frame's
            failed.append(FrameFailed(time, path, f"{type(exc).__name__}: {exc}"))
            continue
        warnings = tuple(dict.fromkeys(scene_warnings + list(renderer.stats.warnings)))
        done.append(FrameDone(time, str(path), ms, worker, warnings,
                              setup_ms=setup_ms, shading=shading_notes(job, renderer)))
        setup_ms = 0.0
    return _outcome(done, failed)


# ------------------------------------------------------------------------- client side
def _distributed():
    try:
        import distributed
    except ImportError:
        raise FarmUnavailable("farm rendering needs Dask's distributed package: "
                              "pip install 'usdsparkle[farm]'") from None
    return distributed


@contextlib.contextmanager
def farm_client(workers: int | None = None, scheduler: str | None = None,
                connect_timeout: float = 20.0) -> Iterator[object]:
    """A dask.distributed Client: to the scheduler at `scheduler`, or to a LocalCluster of
    `workers` processes (one thread each) that lives as long as the block."""
    distributed = _distributed()
    if scheduler:
        try:
            client = distributed.Client(scheduler, timeout=connect_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise FarmUnavailable(f"--scheduler {scheduler}: cannot connect to a Dask "
                                  f"scheduler ({exc})") from None
        try:
            yield client
        finally:
            client.close()
        return
    # The scheduler's HTTP server on any free port: a fixed one (8787) clashes with any other
    # cluster on the machine and warns. Worker logs stay quiet below CRITICAL: a frame that
    # fails is listed by the client with its error, not as a Dask "Compute Failed" traceback.
    cluster = distributed.LocalCluster(
        n_workers=int(workers or 1), threads_per_worker=1, processes=True,
        dashboard_address=":0", silence_logs=logging.CRITICAL)
    try:
        client = distributed.Client(cluster)
        try:
            yield client
        finally:
            with _quiet_teardown():
                client.close()
    finally:
        with _quiet_teardown():
            cluster.close()


@contextlib.contextmanager
def _quiet_teardown():
    """Silence distributed's loggers while a local cluster shuts down. Its scheduler runs in
    this process and can log a CRITICAL "Closed comm" traceback when the client's comm closes
    under a write (seen after Ctrl-C): that is Dask tearing down, not an error of the user's."""
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        logger.setLevel(level)


def chunks(frames: list[Frame], size: int) -> list[list[Frame]]:
    """Consecutive runs of `size` frames (the last one shorter)."""
    size = max(1, int(size))
    return [frames[i:i + size] for i in range(0, len(frames), size)]


def run_on_cluster(client, job: RenderJob, frames: list[Frame], **options
                   ) -> tuple[list[FrameDone], list[FrameFailed]]:
    """Render `frames` of `job` on the cluster behind `client` (see run_many_on_cluster)."""
    return run_many_on_cluster(client, [(job, frames)], **options)


def run_many_on_cluster(client, work: list[tuple[RenderJob, list[Frame]]], *,
                        chunk_size: int = 1, retries: int = 2,
                        on_done: Callable[[FrameDone], None] = lambda d: None,
                        on_failed: Callable[[FrameFailed], None] = lambda f: None
                        ) -> tuple[list[FrameDone], list[FrameFailed]]:
    """Render the frames of each (job, frames) pair (e.g. one per RenderProduct) on the
    cluster behind `client`, all submitted at once, chunk_size frames a task, each task
    retried up to `retries` times. Calls on_done / on_failed as frames come back (in
    completion order) and returns everything. Outstanding tasks are cancelled when this
    returns or raises (an interrupt included)."""
    distributed = _distributed()
    run = uuid.uuid4().hex[:8]
    futures = {}
    for index, (job, frames) in enumerate(work):
        for chunk in chunks(frames, chunk_size):
            key = f"usdsparkle-frames-{chunk[0][0]:.12g}-{chunk[-1][0]:.12g}-{index}-{run}"
            futures[client.submit(render_chunk, job, chunk, key=key, retries=retries,
                                  pure=False)] = chunk
    done: list[FrameDone] = []
    failed: list[FrameFailed] = []
    try:
        for future in distributed.as_completed(list(futures)):
            chunk = futures[future]
            if future.status == "finished":
                result = future.result()
                got, lost = result.done, result.failed
            else:
                exc = future.exception()
                if isinstance(exc, ChunkFailed):
                    got, lost = exc.done, exc.failed
                else:  # KilledWorker, a worker that could not unpickle the task, ...
                    got, lost = [], [FrameFailed(t, p, f"{type(exc).__name__}: {exc}")
                                     for t, p in chunk]
            for record in got:
                done.append(record)
                on_done(record)
            for record in lost:
                failed.append(record)
                on_failed(record)
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending, force=True)
    return done, failed


def remove_stale_temporaries(paths: list[str]) -> int:
    """Remove the temporary files `usdsparkle.atomic.atomic_path` leaves beside `paths` when
    a worker is killed in the middle of a write (`.STEM.XXXX.tmpEXT`); returns how many.
    Called once no task of the run is writing any more."""
    removed = 0
    for target in dict.fromkeys(Path(p) for p in paths):
        pattern = os.path.join(glob.escape(str(target.parent)),
                               f".{glob.escape(target.stem)}.*.tmp{glob.escape(target.suffix)}")
        for stale in glob.glob(pattern):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(stale)
                removed += 1
    return removed
