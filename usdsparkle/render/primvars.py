"""UsdPreviewSurface inputs fed per vertex by UsdPrimvarReader nodes: which inputs, how a
primvar's components become an input's value, and the packed vertex attribute they share.

A primvar that has one value over the whole mesh (constant interpolation, or equal values)
needs no attribute: the renderer sets the input as a uniform. The others are packed, in
PRIMVAR_INPUTS order, into up to four vec4 attributes `in_pv0..3`; `PV_<INPUT>` is the
offset of an input's first component in that packing (-1: not fed per vertex).
"""
from __future__ import annotations

import numpy as np

# Inputs a primvar may feed per vertex, with their widths (shader order). useSpecularWorkflow
# switches the whole surface model: it takes a primvar's value only when it is constant.
PRIMVAR_INPUTS = {"diffuseColor": 3, "emissiveColor": 3, "specularColor": 3, "roughness": 1,
                  "metallic": 1, "clearcoat": 1, "clearcoatRoughness": 1, "opacity": 1,
                  "occlusion": 1, "ior": 1, "opacityThreshold": 1}
MAX_PRIMVAR_SLOTS = 4  # vec4 attributes: 16 floats, one fewer than every input above at once


def as_input(values: np.ndarray, width: int) -> np.ndarray:
    """(V, C) primvar values -> (V, width): a scalar fills a colour, a colour gives a scalar
    its first component, missing components are 0 (UsdPrimvarReader's own conversions).
    NaN and infinite values become 0 (the renderer warns about them)."""
    values = np.asarray(values, dtype=np.float32).reshape(len(values), -1)
    if not np.isfinite(values).all():
        values = np.where(np.isfinite(values), values, np.float32(0.0))
    if width == 1:
        return values[:, :1]
    if values.shape[1] == 1:
        return np.repeat(values, width, axis=1)
    out = np.zeros((len(values), width), np.float32)
    n = min(width, values.shape[1])
    out[:, :n] = values[:, :n]
    return out


def constant_value(values: np.ndarray) -> np.ndarray | None:
    """The one row of `values` when every vertex has it, else None."""
    if not len(values):
        return None
    first = values[0]
    return first if bool(np.all(values == first[None])) else None


def offsets(inputs: tuple[str, ...]) -> dict[str, int]:
    """Component offset of each per-vertex input in the packed attribute."""
    out, at = {}, 0
    for name in PRIMVAR_INPUTS:
        if name in inputs:
            out[name] = at
            at += PRIMVAR_INPUTS[name]
    return out


def slot_count(inputs: tuple[str, ...]) -> int:
    """vec4 attributes the packing of `inputs` needs."""
    return -(-sum(PRIMVAR_INPUTS[n] for n in inputs) // 4)


def pack(columns: dict[str, np.ndarray], vertex_count: int) -> np.ndarray:
    """(V, 4 * slots) float32: each input's (V, width) values at its offset."""
    inputs = tuple(n for n in PRIMVAR_INPUTS if n in columns)
    out = np.zeros((vertex_count, 4 * max(slot_count(inputs), 1)), np.float32)
    for name, at in offsets(inputs).items():
        out[:, at:at + PRIMVAR_INPUTS[name]] = columns[name]
    return out
