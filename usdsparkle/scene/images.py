"""Texture files as UsdUVTexture reads them: colour channels unassociated from alpha.

OpenImageIO associates (premultiplies) alpha on read by default; a texture with an alpha
channel would then lose its colour wherever it is transparent (a diffuse map with alpha 0
would read black). UsdUVTexture's rgb and a outputs are independent, as in usdview, so the
files are opened with `oiio:UnassociatedAlpha`; the renderer premultiplies only at the blend.
Formats that store associated alpha (OpenEXR) keep it: there is nothing to undo.
"""
from __future__ import annotations

import OpenImageIO as oiio


def open_texture(path: str) -> oiio.ImageBuf:
    """An ImageBuf of `path` (first subimage, top mip level) with unassociated alpha."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    return oiio.ImageBuf(path, 0, 0, config)
