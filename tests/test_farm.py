"""Farm rendering (usdsparkle.farm) on one LocalCluster of 2 worker processes shared by the
module: farm frames equal the serial render bit for bit, a frame that always fails is reported
while the others are written, a worker killed mid-range loses no frame, and each worker opens
a scene once for all its chunks."""
from __future__ import annotations

import dataclasses
import os
import re
import signal
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
import distributed
from distributed import Client, LocalCluster

from usdsparkle import farm
from usdsparkle.batch import RenderJob
from usdsparkle_cli.main import cli

from test_render_cli import STAGE

pytestmark = pytest.mark.gl

SIZE = ("--resolution", "40x24")


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as c:
        yield c


@pytest.fixture
def stage_file(tmp_path):
    path = tmp_path / "scene.usda"
    path.write_text(STAGE.replace("endTimeCode = 3", "endTimeCode = 12"))
    return path


def pixels(path: Path) -> np.ndarray:
    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return buf.get_pixels(oiio.FLOAT)


def render(cli_runner, *args):
    return cli_runner.invoke(cli, ["render", *map(str, args)], catch_exceptions=False)


def test_farm_frames_equal_the_serial_render_bit_for_bit(cli_runner, client, stage_file,
                                                         tmp_path):
    serial = render(cli_runner, stage_file, "-o", tmp_path / "serial" / "f.####.exr",
                    "--frames", "1:6", *SIZE, "--mkdir")
    assert serial.exit_code == 0, serial.output
    result = render(cli_runner, stage_file, "-o", tmp_path / "farm" / "f.####.exr",
                    "--frames", "1:6", *SIZE, "--scheduler", client.scheduler.address,
                    "--mkdir")
    assert result.exit_code == 0, result.output
    # One line per finished frame (stdout is not a terminal): frame, file, ms, worker.
    lines = re.findall(r"^frame (\d+) (\S+) ([\d.]+) ms worker (\S+)$", result.output, re.M)
    assert sorted(int(f) for f, *_ in lines) == [1, 2, 3, 4, 5, 6]
    assert {w for *_, w in lines} <= set(client.scheduler_info()["workers"])
    names = sorted(p.name for p in (tmp_path / "farm").iterdir())
    assert names == [f"f.{i:04d}.exr" for i in range(1, 7)]  # no temporary file left
    for name in names:
        a, b = pixels(tmp_path / "serial" / name), pixels(tmp_path / "farm" / name)
        assert a.tobytes() == b.tobytes(), name
    # Not a trivially equal pair: the camera moves, so frames differ from each other.
    assert pixels(tmp_path / "farm" / names[0]).tobytes() != \
        pixels(tmp_path / "farm" / names[-1]).tobytes()


def test_a_frame_that_always_fails_is_reported_and_the_rest_written(cli_runner, client,
                                                                     stage_file, tmp_path):
    out = tmp_path / "out"
    (out / "f.0003.png").mkdir(parents=True)  # frame 3's file cannot be written: a folder
    result = render(cli_runner, stage_file, "-o", out / "f.####.png", "--frames", "1:5",
                    *SIZE, "--scheduler", client.scheduler.address, "--retries", "1")
    assert result.exit_code == 1, result.output
    assert re.search(r"failed: frame 3 \(.*f\.0003\.png\): .*cannot write the image",
                     result.output)
    assert "1 of 5 frames failed: 3" in result.output
    for i in (1, 2, 4, 5):
        assert (out / f"f.{i:04d}.png").is_file()
    assert (out / "f.0003.png").is_dir()
    assert sorted(p.name for p in out.iterdir()) == [f"f.{i:04d}.png" for i in range(1, 6)]


def test_resume_keeps_farm_frames_of_the_same_settings_and_redoes_the_others(
        cli_runner, client, stage_file, tmp_path):
    """Frames the workers wrote carry the metadata a later --resume compares: kept with the
    same settings (here by a serial run), redone on the farm with another resolution."""
    out = tmp_path / "out" / "f.####.exr"
    first = render(cli_runner, stage_file, "-o", out, "--frames", "1:4", *SIZE,
                   "--scheduler", client.scheduler.address, "--mkdir")
    assert first.exit_code == 0, first.output
    same = render(cli_runner, stage_file, "-o", out, "--frames", "1:4", *SIZE, "--resume")
    assert same.exit_code == 0 and "resume: kept 4 frames" in same.output, same.output
    other = render(cli_runner, stage_file, "-o", out, "--frames", "1:4", "--resolution",
                   "32x18", "--resume", "--scheduler", client.scheduler.address)
    assert other.exit_code == 0, other.output
    assert "kept 0 frames; rendering 4 again (4 other resolution (40x24, now 32x18))" in \
        other.output
    assert len(re.findall(r"^frame \d+ ", other.output, re.M)) == 4
    assert oiio.ImageInput.open(str(tmp_path / "out" / "f.0004.exr")).spec().width == 32


def test_every_render_product_on_the_farm_equals_the_serial_render(cli_runner, client,
                                                                   tmp_path):
    """Two RenderProducts (own resolution, camera and AOVs) submitted together."""
    from test_render_settings import RENDER

    outputs = {}
    for mode, extra in (("serial", ()), ("farm", ("--scheduler", client.scheduler.address))):
        folder = tmp_path / mode
        folder.mkdir()
        scene = folder / "scene.usda"
        scene.write_text(STAGE + RENDER.replace("{out}", str(folder / "out")))
        result = render(cli_runner, scene, "--settings", "/Render/Two", "--frames", "1:2",
                        "--mkdir", *extra)
        assert result.exit_code == 0, result.output
        outputs[mode] = folder / "out"
    names = sorted(p.name for p in outputs["farm"].iterdir())
    assert names == ["other.0001.exr", "other.0002.exr", "shot.0001.exr", "shot.0002.exr"]
    for name in names:
        assert pixels(outputs["serial"] / name).tobytes() == \
            pixels(outputs["farm"] / name).tobytes(), name


def test_a_scene_edited_since_the_render_started_is_refused(client, stage_file, tmp_path):
    """A worker that opens the scene checks its modification time against the job's, so a
    range never mixes two versions of the file."""
    job = RenderJob(scene=str(stage_file), scene_mtime_ns=stage_file.stat().st_mtime_ns - 1,
                    width=16, height=9)
    frames = [(1.0, str(tmp_path / "f.1.exr")), (2.0, str(tmp_path / "f.2.exr"))]
    done, failed = farm.run_on_cluster(client, job, frames, chunk_size=2, retries=0)
    assert done == [] and [f.time for f in failed] == [1.0, 2.0]
    assert all("changed after the render started" in f.error for f in failed)
    assert not list(tmp_path.glob("f.*"))


def test_a_worker_killed_mid_range_loses_no_frame(client, stage_file, tmp_path):
    job = RenderJob(scene=str(stage_file), scene_mtime_ns=stage_file.stat().st_mtime_ns,
                    width=40, height=24)
    (tmp_path / "out").mkdir()  # the command makes it (with --mkdir); workers never do
    frames = [(float(t), str(tmp_path / "out" / f"f.{t:04d}.exr")) for t in range(1, 13)]
    pids = client.run(os.getpid)
    killed: dict[str, int] = {}

    def kill_first_worker(done) -> None:
        if not killed:  # the worker of the first finished frame dies with frames to go
            killed[done.worker] = len(list((tmp_path / "out").glob("f.*.exr")))
            os.kill(pids[done.worker], signal.SIGKILL)

    done, failed = farm.run_on_cluster(client, job, frames, chunk_size=2,
                                       on_done=kill_first_worker)
    farm.remove_stale_temporaries([p for _, p in frames])
    assert killed and next(iter(killed.values())) < len(frames)
    assert failed == []
    # Each worker opened this scene once and kept it for its later chunks.
    for worker in {d.worker for d in done}:
        assert sum(d.setup_ms > 0 for d in done if d.worker == worker) == 1
    assert sorted(set(d.time for d in done)) == [t for t, _ in frames]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == \
        sorted(Path(p).name for _, p in frames)
    for _, path in frames:
        assert np.isfinite(pixels(Path(path))).all()


BAD_AT_2 = STAGE.replace(
    'token outputs:surface.connect = </World/Mat/PS.outputs:surface>',
    'token outputs:surface.connect = </World/Mat/PS.outputs:surface>\n'
    '        float inputs:sparkle:scale.timeSamples = { 1: 75, 2: -5, 3: 75 }')


def test_bad_input_is_not_retried_and_a_write_failure_is(client, tmp_path):
    """A task whose frame fails on bad input (the scene invalid at its time, a resolution above
    the worker's GL limits) finishes with the failure as a record: Dask does not retry it. A
    frame that could not be written raises ChunkFailed, so Dask retries it."""
    scene = tmp_path / "scene.usda"
    scene.write_text(BAD_AT_2)
    job = RenderJob(scene=str(scene), scene_mtime_ns=scene.stat().st_mtime_ns, width=16,
                    height=9)
    cases = [
        (job, (2.0, str(tmp_path / "f.2.png")), "inputs:sparkle:scale: must be > 0, got -5"),
        (dataclasses.replace(job, width=20000, height=20000),
         (1.0, str(tmp_path / "big.1.png")), "GL_MAX_"),
    ]
    for one_job, frame, words in cases:
        future = client.submit(farm.render_chunk, one_job, [frame], retries=2, pure=False)
        result = future.result()  # finished, not an error: nothing for Dask to retry
        assert future.status == "finished" and result.done == []
        (failed,) = result.failed
        assert failed.bad_input and words in failed.error, failed.error
    (tmp_path / "w.1.png").mkdir()  # frame 1's file cannot be written: a folder
    future = client.submit(farm.render_chunk, job, [(1.0, str(tmp_path / "w.1.png"))],
                           retries=0, pure=False)
    distributed.wait(future)
    assert future.status == "error" and isinstance(future.exception(), farm.ChunkFailed)
    assert not list(tmp_path.glob("f.*")) and not list(tmp_path.glob("big.*"))


def test_farm_bad_frame_is_listed_once_without_a_traceback(cli_runner, tmp_path):
    """`--workers`: the local cluster's logs are quiet, so a bad frame is one `failed:` line
    (with its time), the exit code is a serial render's (2: the scene's own fault), and the
    loader's warnings of the frames come back from the worker as the serial render prints
    them (a skipped light here)."""
    import subprocess
    import sys
    scene = tmp_path / "scene.usda"
    scene.write_text(BAD_AT_2.replace(
        '    def SphereLight "key" {',
        '    def DistantLight "odd" {\n        float inputs:angle = -2\n    }\n'
        '    def SphereLight "key" {'))
    run = subprocess.run([sys.executable, "-m", "usdsparkle_cli.main", "render", str(scene),
                          "-o", str(tmp_path / "f.#.png"), "--frames", "1:3",
                          "--resolution", "16x9", "--workers", "1"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, run.stderr
    assert len(re.findall(r"^failed: frame 2 \(", run.stderr, re.M)) == 1, run.stderr
    assert "at time 2" in run.stderr and "1 of 3 frames failed: 2" in run.stderr
    assert "Traceback" not in run.stderr and "Compute Failed" not in run.stderr, run.stderr
    assert sorted(p.name for p in tmp_path.glob("f.*.png")) == ["f.1.png", "f.3.png"]
    serial = render(cli_runner, scene, "-o", tmp_path / "s.#.png", "--frames", "1:3",
                    "--resolution", "16x9")
    assert serial.exit_code == 2

    def light_lines(text: str) -> set[str]:
        return {line for line in text.splitlines() if "/World/odd" in line}
    assert light_lines(run.stderr) == light_lines(serial.output)
    assert {line.split(" at time")[0] for line in light_lines(run.stderr)} == \
        {f"warning: {scene}: /World/odd.inputs:angle: -2"}
