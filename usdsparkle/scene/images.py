"""Texture files as UsdUVTexture reads them: colour channels unassociated from alpha.

OpenImageIO associates (premultiplies) alpha on read by default; a texture with an alpha
channel would then lose its colour wherever it is transparent (a diffuse map with alpha 0
would read black). UsdUVTexture's rgb and a outputs are independent, as in usdview, so the
files are opened with `oiio:UnassociatedAlpha`; the renderer premultiplies only at the blend.
Formats that store associated alpha (OpenEXR) keep it: there is nothing to undo.
"""
from __future__ import annotations

import OpenImageIO as oiio


# UsdPreviewSurface inputs a UsdUVTexture may feed, in the shader's slot order (textures.glsl).
TEXTURE_INPUTS = ("diffuseColor", "emissiveColor", "specularColor", "roughness", "metallic",
                  "clearcoat", "clearcoatRoughness", "opacity", "occlusion", "normal")


def open_texture(path: str) -> oiio.ImageBuf:
    """An ImageBuf of `path` (first subimage, top mip level) with unassociated alpha."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    return oiio.ImageBuf(path, 0, 0, config)


def unreadable_texture_message(material_path: str, input_name: str, why) -> str:
    """The words the renderer warns with when a texture cannot be read, and validate reports."""
    return f"{material_path}: {input_name} texture unreadable ({why}); using its fallback"


def texture_without_uvs_message(prim_path: str, input_name: str) -> str:
    """The words the renderer warns with when a mesh has no texture coordinates for a texture
    its material reads (the texture is ignored), and validate reports."""
    return f"{prim_path}: no primvars:st, texture for {input_name} ignored"


def texture_read_problem(path: str) -> str | None:
    """Why OpenImageIO cannot read the pixels of `path` as the renderer's load_texture does
    (None when it can); for validate, which has no GL context to upload to."""
    buf = oiio.ImageBuf(path)
    if buf.has_error:
        return f"{path}: {buf.geterror()}"
    eight_bit = buf.spec().format.basetype in (oiio.UINT8, oiio.INT8)
    pixels = buf.get_pixels(oiio.UINT8 if eight_bit else oiio.FLOAT)
    if pixels is None or buf.has_error:
        return f"{path}: {buf.geterror() or 'no pixels'}"
    return None
