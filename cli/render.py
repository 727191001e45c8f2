"""`usdsparkle render`: render USD frames with the sparkle preview renderer (usdrecord style)."""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import click
import numpy as np

from usdsparkle.params import METHODS

from .errors import InputError, ProblemsFound

AOV_CHOICES = ("beauty", "sparkle", "normal", "depth")
EXTENSIONS = (".exr", ".png")
_HASHES = re.compile(r"#+")


def parse_resolution(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or int(m.group(1)) < 1 or int(m.group(2)) < 1:
        raise InputError(f"--resolution {text!r}: expected WIDTHxHEIGHT, e.g. 960x540")
    return int(m.group(1)), int(m.group(2))


def parse_frames(spec: str) -> list[float]:
    """Time codes of a usdrecord FrameSpec (`101`, `1:24`, `1:24x2`, `1,5,9:12`), parsed and
    bounded by usdsparkle.framespec (never by UsdUtils, which crashes on `1:` and `inf`)."""
    from usdsparkle.framespec import FrameSpecError, parse_frame_spec

    try:
        return parse_frame_spec(spec)
    except FrameSpecError as exc:
        raise InputError(f"--frames {spec!r}: {exc}") from None


def frame_path(output: str, time: float) -> Path:
    """OUTPUT with its run of `#` replaced by the zero-padded frame number (width = run length;
    a fractional time keeps its fraction: `0001.5`)."""
    def number(m: re.Match) -> str:
        width = len(m.group(0))
        whole = int(time // 1)
        text = f"{whole:0{width}d}"
        frac = time - whole
        if frac:
            text += f"{frac:.6f}".rstrip("0")[1:]
        return text

    return Path(_HASHES.sub(number, output, count=1))


def aov_pixels(images: dict, aov: str, exposure: float):
    """The image to write: beauty and sparkle scaled by 2^exposure (alpha kept)."""
    img = images[aov]
    if aov in ("beauty", "sparkle") and exposure:
        img = img.copy()
        img[..., :3] *= 2.0 ** exposure
    return img


@click.command("render")
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True,
              help="Image path (.exr scene-linear, .png sRGB); a run of # is the frame number.")
@click.option("--frames", "frame_spec", help="FrameSpec, e.g. 1:24 or 1:24x2 (default: the "
              "stage's start time code).")
@click.option("--camera", help="Camera prim path or name (default: the primary camera).")
@click.option("--resolution", default="960x540", show_default=True, help="WIDTHxHEIGHT.")
@click.option("--purposes", default="proxy", show_default=True,
              help="Comma-separated purposes drawn besides default (render, proxy, guide).")
@click.option("--method", type=click.Choice(METHODS), help="Override the materials' sparkle method.")
@click.option("--aov", type=click.Choice(AOV_CHOICES), default="beauty", show_default=True)
@click.option("--ssaa", type=click.IntRange(1, 32), default=1, show_default=True,
              help="Supersampling: N x N samples per pixel, box-filtered (GL: up to 8; the "
                   "reference: up to 32, e.g. 16 for a converged image).")
@click.option("--backend", type=click.Choice(("gl", "reference")), default="gl",
              show_default=True,
              help="gl: the real-time renderer. reference: the float64 evaluation of the "
                   "sparkle AOV at the same sample positions (--aov sparkle only).")
@click.option("--noise", type=click.Choice(("runtime", "texture")), default="runtime",
              show_default=True, help="Perlin noise evaluated at run time or from a 3D texture.")
@click.option("--exposure", type=float, default=0.0, show_default=True,
              help="Exposure in stops applied to beauty and sparkle before writing.")
@click.option("--half", is_flag=True, help="EXR: write half floats instead of float.")
@click.option("--resume", is_flag=True, help="Skip frames whose output file already exists.")
def render(scene: str, output: str, frame_spec: str | None, camera: str | None, resolution: str,
           purposes: str, method: str | None, aov: str, ssaa: int, backend: str, noise: str,
           exposure: float, half: bool, resume: bool) -> None:
    """Render SCENE to OUTPUT with the real-time sparkle preview renderer.

    Follows usdrecord: --frames FrameSpec, # in OUTPUT for the frame number, the primary
    camera by default. Images are written atomically (no partial files).

    Exit codes: 0 ok, 1 rendering failed, 2 bad usage or unreadable scene.
    """
    ext = Path(output).suffix.lower()
    if ext not in EXTENSIONS:
        raise InputError(f"-o {output}: unsupported image extension {ext or '(none)'!r}; "
                         f"use {' or '.join(EXTENSIONS)}")
    width, height = parse_resolution(resolution)
    if backend == "reference" and aov != "sparkle":
        raise InputError(f"--backend reference renders the sparkle AOV only (got --aov {aov}); "
                         "pass --aov sparkle")
    if backend == "gl" and ssaa > 8:
        raise InputError(f"--ssaa {ssaa}: the GL backend supersamples up to 8 x 8; "
                         "use --backend reference for a converged image")
    times = parse_frames(frame_spec) if frame_spec else None
    if (times is not None and len(times) > 1) and "#" not in output:
        raise InputError(f"-o {output}: rendering {len(times)} frames needs a # run in the "
                         "output path for the frame number (e.g. out.####.exr)")
    purpose_list = tuple(p.strip() for p in purposes.split(",") if p.strip())

    from usdsparkle.scene import PURPOSES, SceneError, StageScene

    bad = [p for p in purpose_list if p not in PURPOSES]
    if bad:
        raise InputError(f"--purposes: unknown {', '.join(bad)}; choose from {', '.join(PURPOSES)}")
    try:
        stage_scene = StageScene(scene, purposes=purpose_list, camera=camera)
    except SceneError as exc:
        raise InputError(str(exc)) from None
    if times is None:
        times = [stage_scene.frame_range[0]]

    from usdsparkle.render import Renderer
    from usdsparkle.render.context import GLUnavailable
    from usdsparkle.render.imagefile import ImageWriteError, write_image

    try:
        renderer = Renderer(width, height, ssaa=min(ssaa, 8), method_override=method, noise=noise)
    except GLUnavailable as exc:
        raise ProblemsFound(str(exc)) from None
    settings = {"resolution": [width, height], "ssaa": ssaa, "method": method, "aov": aov,
                "backend": backend,
                "noise": noise, "exposure": exposure, "purposes": list(stage_scene.purposes)}
    todo = [(t, frame_path(output, t) if "#" in output else Path(output)) for t in times]
    if resume:
        todo = [(t, p) for t, p in todo if not p.exists()]
    for message in stage_scene.mtlx.warnings:  # unreadable .mtlx: file and line
        click.echo(f"warning: {message}", err=True)
    shading_said: set[str] = set()
    show_bar = len(todo) > 1 and sys.stdout.isatty()
    with click.progressbar(todo, label="rendering", show_pos=True,
                           file=None if show_bar else _NullFile()) as frames:
        for time, path in frames:
            try:
                frame = stage_scene.frame(time)
            except SceneError as exc:
                raise InputError(str(exc)) from None
            if backend == "reference":
                from usdsparkle.reference.image import reference_sparkle
                images = {"sparkle": reference_sparkle(
                    frame, width, height, ssaa, method_override=method,
                    noise="texture" if noise == "texture" else "perlin").astype(np.float32)}
            else:
                images = renderer.render(frame, aovs=(aov,))
                for material, shading in renderer.stats.shading.items():
                    if material not in shading_said:  # once per material
                        shading_said.add(material)
                        click.echo(f"material {material}: {shading}", err=True)
            world_to_camera = np.linalg.inv(frame.camera.camera_to_world)
            metadata = {
                "usdsparkle:camera": stage_scene.camera_path or "<framing camera>",
                "usdsparkle:timeCode": json.dumps(time),
                "usdsparkle:renderSettings": json.dumps(settings, sort_keys=True),
                "usdsparkle:scene": str(scene),
            }
            try:
                write_image(path, aov_pixels(images, aov, exposure), half=half, metadata=metadata,
                            world_to_camera=world_to_camera)
            except (ImageWriteError, OSError) as exc:
                raise ProblemsFound(f"{path}: cannot write the image ({exc})") from None
    for message in renderer.stats.warnings:
        click.echo(f"warning: {message}", err=True)


class _NullFile:
    """A sink for click.progressbar when no bar is wanted (not a terminal, one frame)."""

    def write(self, text: str) -> None:  # noqa: D401 - file protocol
        pass

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False
