"""The side-by-side figure of docs/methods.md: one view rendered by every sparkle method.

    python -m usdsparkle.peers.figure [--scene samples/paper/sphere_1light.usda]
        [--resolution 480x270] [--ssaa 2] [-o docs/images/methods_side_by_side.png]

Each panel is the GL renderer's beauty image of the same stage and camera with the materials'
method overridden (`Renderer(method_override=...)`), in `params.METHODS` order without `none`;
the panels are laid out in a row (two rows from five methods on), each labelled with its
method name when OpenImageIO finds a font, and written as one sRGB PNG.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..core import methods as registry
from ..core.params import METHODS

DEFAULT_SCENE = "samples/paper/sphere_1light.usda"
DEFAULT_OUTPUT = "docs/images/methods_side_by_side.png"
LABEL_HEIGHT = 22  # pixels of the caption strip under each panel


def figure_methods() -> tuple[str, ...]:
    """The methods shown: every implemented one except `none`."""
    return tuple(m for m in METHODS if registry.get(m).sparkles)


def render_panels(scene_path: str, width: int, height: int, ssaa: int = 2,
                  methods: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """{method: (H, W, 4) float32 linear beauty} of one stage under every method."""
    from ..render import Renderer
    from ..scene.loader import load_scene
    scene = load_scene(scene_path)
    return {m: Renderer(width, height, ssaa=ssaa, method_override=m).render(scene)["beauty"]
            for m in (methods or figure_methods())}


def _srgb(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def compose(panels: dict[str, np.ndarray], columns: int | None = None) -> np.ndarray:
    """(H', W', 3) sRGB image in [0, 1]: the panels in a grid, a caption strip under each."""
    import OpenImageIO as oiio
    names = list(panels)
    columns = columns or (len(names) if len(names) <= 4 else (len(names) + 1) // 2)
    rows = (len(names) + columns - 1) // columns
    h, w = next(iter(panels.values())).shape[:2]
    cell_h = h + LABEL_HEIGHT
    canvas = np.zeros((rows * cell_h, columns * w, 3), np.float32)
    for index, name in enumerate(names):
        r, c = divmod(index, columns)
        rgba = panels[name]
        alpha = rgba[..., 3:4]
        over_grey = rgba[..., :3] + (1.0 - alpha) * 0.05  # premultiplied over a dark grey
        canvas[r * cell_h:r * cell_h + h, c * w:(c + 1) * w] = _srgb(over_grey)
        strip = oiio.ImageBuf(oiio.ImageSpec(w, LABEL_HEIGHT, 3, oiio.FLOAT))
        drawn = oiio.ImageBufAlgo.render_text(strip, 6, LABEL_HEIGHT - 6, name, 15,
                                              "", (1.0, 1.0, 1.0))
        if drawn:
            canvas[r * cell_h + h:(r + 1) * cell_h, c * w:(c + 1) * w] = \
                strip.get_pixels(oiio.FLOAT).reshape(LABEL_HEIGHT, w, 3)
    return canvas


def write_png(path: str | Path, srgb: np.ndarray) -> None:
    """Write an sRGB [0, 1] image as an 8-bit PNG (atomically: a temp file, then rename)."""
    import OpenImageIO as oiio
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".partial.png")
    out = oiio.ImageOutput.create(str(tmp))
    if out is None:
        raise OSError(f"{path}: OpenImageIO cannot write PNG ({oiio.geterror()})")
    h, w = srgb.shape[:2]
    out.open(str(tmp), oiio.ImageSpec(w, h, 3, oiio.UINT8))
    out.write_image(np.ascontiguousarray(np.round(srgb * 255.0).astype(np.uint8)))
    out.close()
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m usdsparkle.peers.figure",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=DEFAULT_SCENE)
    parser.add_argument("--resolution", default="480x270")
    parser.add_argument("--ssaa", type=int, default=2)
    parser.add_argument("-o", "--output", default=DEFAULT_OUTPUT)
    args = parser.parse_args(argv)
    try:
        width, height = (int(v) for v in args.resolution.lower().split("x"))
    except ValueError:
        print(f"--resolution {args.resolution!r}: expected WIDTHxHEIGHT", file=sys.stderr)
        return 2
    if not Path(args.scene).is_file():
        print(f"{args.scene}: no such file", file=sys.stderr)
        return 2
    write_png(args.output, compose(render_panels(args.scene, width, height, args.ssaa)))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
