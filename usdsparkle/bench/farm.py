"""The farm study (`usdsparkle bench --study farm SCENE`): frames per second of
`usdsparkle render` for 1 and 2 Dask workers, and what each worker pays before its first frame.

    LP_NUM_THREADS=1 usdsparkle bench --study farm samples/paper/animated.usda \\
        --frames 1:24 --resolution 320x180 --repeat 2 --markdown docs/benchmarks_farm.md

Each configuration (serial in one process without Dask, a LocalCluster of each `--workers`
size) runs `--repeat` times, interleaved (serial, 1, 2, serial, 1, 2, ...), each into a fresh
folder, once with Mesa's on-disk shader cache off (MESA_SHADER_CACHE_DISABLE=true: every
process compiles its shaders, as on a fresh machine) and once with it on (a machine that has
rendered the scene before). The serial render runs in a spawned child process so it gets its
own environment too.

Measured per run: the cluster start (worker processes up), each worker's set-up (opening the
stage, creating the renderer's GL context: `FrameDone.setup_ms`), its first frame against its
later ones (the difference is mostly shader compilation), the wall time from submitting the
frames to the last one written, and the steady rate once every worker has drawn its first
frame. LP_NUM_THREADS is read from the environment and inherited by every worker process
(Mesa llvmpipe's rasteriser threads); with 1, each worker uses one core, so process-level
scaling shows on a small machine. This is a throughput measure of whole renders, not the
bench's interleaved frame timing: each run is one `usdsparkle render` of the range.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import os
import platform
import shutil
import statistics
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Callable

from ..batch import FrameDone, RenderJob, make_renderer, open_scene, render_frame, scene_mtime_ns
from .report import generated_at


class FarmRunFailed(RuntimeError):
    """A frame of a timed run failed to render: the run has no throughput to report."""


def _frames(out_dir: Path, times: list[float]) -> list[tuple[float, str]]:
    return [(t, str(out_dir / f"f.{int(t):04d}.exr")) for t in times]


@contextlib.contextmanager
def _shader_cache(cache: str):
    """This process's environment, for the block, with Mesa's shader cache on or off: the
    processes started inside it inherit it (a GL context reads it once, when created)."""
    saved = dict(os.environ)
    os.environ.pop("MESA_SHADER_CACHE_DISABLE", None)
    if cache == "off":
        os.environ["MESA_SHADER_CACHE_DISABLE"] = "true"
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def run_serial_child(job: RenderJob, times: list[float], out_dir: Path, cache: str) -> dict:
    """run_serial in a fresh (spawned) process with the shader cache setting."""
    with _shader_cache(cache), ProcessPoolExecutor(
            1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(run_serial, job, times, out_dir).result()


def run_serial(job: RenderJob, times: list[float], out_dir: Path) -> dict:
    """The single in-process render (no Dask), for reference."""
    start = time.perf_counter()
    scene = open_scene(job)
    renderer = make_renderer(job)
    setup_ms = (time.perf_counter() - start) * 1000.0
    stamps, ms = [], []
    first_submit = time.perf_counter()
    for t, path in _frames(out_dir, times):
        ms.append(render_frame(job, scene, renderer, t, path))
        stamps.append(time.perf_counter())
    renderer.release()
    return _summary("serial (no Dask)", 1, times, first_submit, stamps,
                    [FrameDone(t, "", m, "local", setup_ms=setup_ms if i == 0 else 0.0)
                     for i, (t, m) in enumerate(zip(times, ms))], cluster_s=0.0)


def run_cluster(job: RenderJob, times: list[float], out_dir: Path, workers: int,
                cache: str = "on") -> dict:
    """A LocalCluster of `workers` processes rendering one frame per task (the worker
    processes inherit this process's environment, with the shader cache setting)."""
    from ..farm import farm_client, run_on_cluster

    start = time.perf_counter()
    with _shader_cache(cache), farm_client(workers=workers) as client:
        client.wait_for_workers(workers)
        cluster_s = time.perf_counter() - start
        stamps: list[float] = []
        first_submit = time.perf_counter()
        done, failed = run_on_cluster(client, job, _frames(out_dir, times),
                                      on_done=lambda d: stamps.append(time.perf_counter()))
    if failed:
        raise FarmRunFailed(f"{len(failed)} frames failed: {failed[0].error}")
    return _summary(f"{workers} worker{'s' * (workers > 1)}", workers, times, first_submit,
                    stamps, done, cluster_s)


def _summary(label: str, workers: int, times, first_submit: float, stamps: list[float],
             done: list[FrameDone], cluster_s: float) -> dict:
    wall = stamps[-1] - first_submit
    by_worker: dict[str, list[FrameDone]] = {}
    for d in done:
        by_worker.setdefault(d.worker, []).append(d)
    # Steady state: from the moment every worker has finished its first frame.
    firsts = []
    for frames in by_worker.values():
        firsts.append(min(stamps[done.index(f)] for f in frames[:1]))
    steady_from = max(firsts)
    later = [s for s in stamps if s > steady_from]
    per_worker = []
    for name, frames in sorted(by_worker.items()):
        rest = [f.ms for f in frames[1:]]
        per_worker.append({
            "worker": name, "frames": len(frames),
            "setup_ms": sum(f.setup_ms for f in frames),
            "first_ms": frames[0].ms,
            "median_ms": statistics.median(rest) if rest else float("nan"),
        })
    return {
        "label": label, "workers": workers, "frames": len(times), "cluster_s": cluster_s,
        "wall_s": wall, "fps": len(times) / wall,
        "steady_fps": len(later) / (stamps[-1] - steady_from) if len(later) > 1 else float("nan"),
        "per_worker": per_worker,
    }


def markdown(report: dict) -> str:
    """The report (farm_study's): one row per run, the medians per configuration, each
    worker's start-up."""
    results, command = report["runs"], report["command"]
    lines = [
        "# Farm rendering: frames per second for "
        + " and ".join(dict.fromkeys(str(r["workers"]) for r in results if r["cluster_s"] > 0))
        + " Dask workers",
        "",
        f"Generated by `{command}` on {report['date']}.",
        "",
        f"Machine: {report['machine']}, {report['cpu_count']} CPU cores, Mesa llvmpipe through "
        f"EGL (no GPU), LP_NUM_THREADS={report['lp_num_threads']} in every "
        "worker. **The machine was shared with other engineers' work while this ran** (the "
        "load average column: above 2, the two cores were already busy before the run "
        "started): compare the rows of this one interleaved run with each other, not with "
        "other reports.",
        "",
        f"Scene `{report['scene']}`, frames `{report['frames']}` ({results[0]['frames']} "
        f"frames), {report['resolution']}, float EXR output, one frame per task, each "
        f"configuration {report['repeats']} times, interleaved. Shader cache off: MESA_SHADER_CACHE_DISABLE=true, "
        "every process compiles its shaders (a fresh machine); on: Mesa's on-disk cache, "
        "already filled by the previous runs (a machine that has rendered the scene before).",
        "",
        "| run | shader cache | configuration | load average at start (1 min) | cluster start s "
        "| wall s (submit to last frame) | frames/s | steady frames/s (after every worker's "
        "first frame) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, r in enumerate(results, 1):
        lines.append(f"| {i} | {r['cache']} | {r['label']} | {r['load']:.1f} | "
                     f"{r['cluster_s']:.2f} | {r['wall_s']:.2f} | {r['fps']:.3f} | "
                     f"{r['steady_fps']:.3f} |")
    med = _medians(results)
    lines += ["", "Medians over the repeats (ratios to 1 worker with the same shader cache "
              "setting):", "",
              "| shader cache | configuration | frames/s | steady frames/s | frames/s ratio | "
              "steady ratio |", "|---|---|---|---|---|---|"]
    for (cache, label), (fps, steady) in med.items():
        one = med.get((cache, "1 worker"), (float("nan"),) * 2)
        lines.append(f"| {cache} | {label} | {fps:.3f} | {steady:.3f} | {fps / one[0]:.2f}x | "
                     f"{steady / one[1]:.2f}x |")
    lines += ["", "Start-up cost of each worker (set-up: opening the stage and creating the "
              "renderer and its GL context; first frame against the median of its later "
              "frames: the excess is shader compilation, with the cache off, and the first "
              "uploads):", "",
              "| run | shader cache | configuration | worker | frames | set-up ms | "
              "first frame ms | median later frame ms |", "|---|---|---|---|---|---|---|---|"]
    for i, r in enumerate(results, 1):
        for w in r["per_worker"]:
            lines.append(f"| {i} | {r['cache']} | {r['label']} | {w['worker']} | {w['frames']} "
                         f"| {w['setup_ms']:.0f} | {w['first_ms']:.0f} | "
                         f"{w['median_ms']:.0f} |")
    lines += ["", _reading(results, med), "", MODEL]
    return "\n".join(lines) + "\n"


def _medians(results: list[dict]) -> dict:
    keys = list(dict.fromkeys((r["cache"], r["label"]) for r in results))
    return {k: (statistics.median(r["fps"] for r in results if (r["cache"], r["label"]) == k),
                statistics.median(r["steady_fps"] for r in results
                                  if (r["cache"], r["label"]) == k)) for k in keys}


def _reading(results: list[dict], med: dict) -> str:
    """What this run's numbers say, computed from them."""
    parts = []
    for cache in dict.fromkeys(r["cache"] for r in results):
        one, two = med.get((cache, "1 worker")), med.get((cache, "2 workers"))
        if one and two:
            parts.append(f"Shader cache {cache}: 2 workers drew {two[1] / one[1]:.2f}x the "
                         "frames per second of 1 worker once warm (median steady rates), "
                         f"{two[0] / one[0]:.2f}x over the whole range with start-up.")
        starts = [w["setup_ms"] + w["first_ms"] - w["median_ms"] for r in results
                  if r["cache"] == cache for w in r["per_worker"]
                  if w["median_ms"] == w["median_ms"]]
        if starts:
            parts.append(f"A process paid {min(starts) / 1000:.1f} to {max(starts) / 1000:.1f} s "
                         "before drawing at its steady rate (set-up plus the first frame's "
                         "excess over its later ones).")
    steady = [w["median_ms"] for r in results for w in r["per_worker"]
              if w["median_ms"] == w["median_ms"]]
    if steady:
        parts.append(f"A steady frame took {min(steady) / 1000:.2f} to "
                     f"{max(steady) / 1000:.2f} s (median per worker and run).")
    return " ".join(parts)


MODEL = """## How this extends to N machines

- **Per worker process** (paid once, then cached for every later task of the same scene file,
  modification time and settings; `usdsparkle.farm._WorkerCache`): starting the process and
  importing USD, moderngl and OpenImageIO (the cluster start above), creating its EGL context,
  opening and walking the stage, compiling the shader variants the scene needs (most of the
  first frame here) and uploading meshes and textures. This cost grows with the number of
  workers, not frames: a farm should give each worker many frames of one scene (consecutive
  tasks of one `usdsparkle render`), and a worker that renders several scenes keeps the two
  most recent.
- **Per frame**: evaluating the stage at the time code, drawing, reading back and writing the
  EXR. Workers share nothing while they do it, so the steady rate grows with the number of
  workers until the shared filesystem or the scheduler is the limit. Only small records cross
  the network: the task (the `RenderJob` settings and a few time codes and paths) and the
  reply (time, file, ms, worker); pixels never go through Dask.
- **The shared filesystem** must give every worker the scene at the same absolute path with
  the same modification time (a worker refuses to render a scene that changed since the
  command started), every layer, geometry file, texture and `.mtlx` it references, and a
  writable output folder where a rename is atomic (each frame is written to a temporary file
  beside its target, then renamed). It carries one read of the scene per worker and one image
  write per frame (`resolution x channels x 4 bytes`, zip-compressed, for float EXR).
- **The scheduler** is any Dask scheduler (`--scheduler ADDRESS`: dask-jobqueue on SLURM or PBS,
  dask-kubernetes); its workers need `usdsparkle[farm]`, an EGL driver and one thread each
  (`--nthreads 1`: a GL context draws from one thread). On GPU machines, one worker per GPU;
  on CPU-only machines with llvmpipe, `LP_NUM_THREADS` sets how many cores each worker's
  rasteriser uses, so workers x LP_NUM_THREADS should match the cores.
"""


def farm_study(scene: str, frames: str, times: list[float], resolution: tuple[int, int],
               repeats: int, workers: tuple[int, ...], caches: tuple[str, ...], command: str,
               on_run: Callable[[dict], None] = lambda run: None) -> dict:
    """Every run (module doc), interleaved, each into a fresh folder removed after it; the
    JSON-ready report `markdown` writes. `frames`: the FrameSpec of `times`, as given.
    `on_run(run)` after each run (progress)."""
    path = str(Path(scene).resolve())
    job = RenderJob(scene=path, scene_mtime_ns=scene_mtime_ns(path), width=resolution[0],
                    height=resolution[1])
    results = []
    root = Path(tempfile.mkdtemp(prefix="usdsparkle-farm-bench-"))
    try:
        for cache in caches:
            for repeat in range(repeats):
                for config in ["serial", *workers]:
                    out = root / f"{cache}-{config}-{repeat}"
                    out.mkdir()
                    load = os.getloadavg()[0]
                    r = run_serial_child(job, times, out, cache) if config == "serial" else \
                        run_cluster(job, times, out, config, cache)
                    r["cache"], r["load"] = cache, load
                    on_run(r)
                    results.append(r)
                    shutil.rmtree(out)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return {"scene": scene, "frames": frames, "resolution":
            "x".join(map(str, resolution)), "repeats": repeats, "runs": results,
            "command": command, "date": generated_at(),
            "machine": platform.machine(), "cpu_count": os.cpu_count(),
            "lp_num_threads": os.environ.get("LP_NUM_THREADS", "unset")}
