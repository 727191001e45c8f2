"""Bit-exact goldens of the bundled samples (issue 12): every sample rendered in paper mode
(each sparkle material's quality set to `paper`, the paper's method exactly), every method on
the plane and every quality mode on the sphere, compared float for float with the committed
float32 EXRs in tests/goldens/exact/.

They guard refactors: moving code between modules must not move a single bit of any image. A
change that alters the look on purpose regenerates them (and says so in its commit):

    USDSPARKLE_UPDATE_GOLDENS=1 python -m pytest tests/test_goldens.py

(that run skips every case, naming the file written). On a mismatch the render, the golden
and their difference are written to test-output/ (tests/imagecompare.py).
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

import usdsparkle  # noqa: F401  (registers the schema before any other USD use)

from imagecompare import assert_images_close
from usdsparkle.core.params import METHODS, QUALITIES
from usdsparkle.render import Renderer
from usdsparkle.scene import StageScene

pytestmark = pytest.mark.gl
REPO = Path(__file__).resolve().parents[1]
GOLDENS = Path(__file__).resolve().parent / "goldens" / "exact"
WIDTH, HEIGHT = 80, 45
SAMPLES = sorted(p.relative_to(REPO).as_posix() for p in (REPO / "samples").rglob("*.usda"))
REGENERATE = "USDSPARKLE_UPDATE_GOLDENS=1 python -m pytest tests/test_goldens.py"


@pytest.fixture(scope="module")
def renderer():
    r = Renderer(WIDTH, HEIGHT)
    yield r
    r.release()


def _with_quality(scene, quality: str):
    """The frame with every sparkle material's quality mode replaced."""
    materials = {path: (dataclasses.replace(m, sparkle=m.sparkle.replace(quality=quality))
                        if m.sparkle is not None else m)
                 for path, m in scene.materials.items()}
    return dataclasses.replace(scene, materials=materials)


def _read(path: Path) -> np.ndarray:
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    assert pixels is not None and not buf.has_error, f"{path}: {buf.geterror()}"
    return np.asarray(pixels, np.float32).reshape(HEIGHT, WIDTH, 4)


def _write(path: Path, image: np.ndarray) -> None:
    spec = oiio.ImageSpec(WIDTH, HEIGHT, 4, oiio.FLOAT)
    spec.attribute("compression", "zip")  # lossless: the test compares every bit
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(0, WIDTH, 0, HEIGHT, 0, 1, 0, 4), np.ascontiguousarray(image))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.exr")
    assert buf.write(str(tmp)), buf.geterror()
    os.replace(tmp, path)


def check_exact(name: str, image: np.ndarray) -> None:
    assert image.shape == (HEIGHT, WIDTH, 4) and np.isfinite(image).all()
    assert (image[..., 3] > 0.5).mean() > 0.05, f"{name}: almost nothing in view"
    golden = GOLDENS / f"{name}.exr"
    if os.environ.get("USDSPARKLE_UPDATE_GOLDENS"):
        _write(golden, image)
        pytest.skip(f"golden written: {golden}")
    assert golden.is_file(), f"{golden} missing ({REGENERATE} makes it)"
    try:
        assert_images_close(image, _read(golden), f"exact_{name}", threshold=0.0,
                            max_fraction=0.0)
    except AssertionError as exc:
        raise AssertionError(f"{exc}\nThe image is no longer bit-identical to its golden. If "
                             f"the look changed on purpose: {REGENERATE}") from None


def _stem(sample: str) -> str:
    return sample.removeprefix("samples/").removesuffix(".usda").replace("/", "_")


@pytest.mark.parametrize("sample", SAMPLES, ids=_stem)
def test_sample_in_paper_mode_is_bit_identical(renderer, sample):
    scene = StageScene(str(REPO / sample)).frame(None)
    assert any(m.sparkle is not None for m in scene.materials.values()), sample
    check_exact(f"paper_{_stem(sample)}", renderer.render(_with_quality(scene, "paper"))["beauty"])


@pytest.mark.parametrize("method", METHODS)
def test_every_method_on_the_plane_is_bit_identical(renderer, method):
    scene = StageScene(str(REPO / "samples/paper/plane_1light.usda")).frame(None)
    r = Renderer(WIDTH, HEIGHT, method_override=method, share=renderer)
    try:
        check_exact(f"method_{method}", r.render(scene)["beauty"])
    finally:
        r.release()


@pytest.mark.parametrize("quality", QUALITIES)
def test_every_quality_on_the_sphere_is_bit_identical(renderer, quality):
    scene = StageScene(str(REPO / "samples/paper/sphere_1light.usda")).frame(None)
    check_exact(f"quality_{quality}", renderer.render(_with_quality(scene, quality))["beauty"])


def test_the_goldens_tell_the_methods_apart():
    """The comparison can fail: the method goldens are not all the same image."""
    images = [_read(GOLDENS / f"method_{m}.exr") for m in METHODS]
    assert len({img.tobytes() for img in images}) == len(METHODS)
