"""UsdPreviewSurface inputs fed per vertex by UsdPrimvarReader nodes: which inputs, how a
primvar's components become an input's value, and the packed vertex attribute they share.

It lives below render and validate so both decide the same way which inputs a draw feeds
per vertex (render/renderer.py, validation/render_rules.py).

A primvar that has one value over the whole mesh (constant interpolation, or equal values)
needs no attribute: the renderer sets the input as a uniform. The others are packed, in
PRIMVAR_INPUTS order, into up to four vec4 attributes `in_pv0..3`; `PV_<INPUT>` is the
offset of an input's first component in that packing (-1: not fed per vertex).
"""
from __future__ import annotations

import numpy as np

from .types import MaterialData, MeshItem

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


def primvar_layout(item: MeshItem, material: MaterialData, values: dict,
                   warnings: list[str] | None = None) -> tuple[tuple[str, str], ...]:
    """Inputs fed by primvar readers: a primvar with one value over the mesh sets the
    input's value here, a varying one is returned as (input, primvar) to draw per
    vertex; a primvar the mesh lacks leaves the reader's fallback in `values`. An input
    that cannot vary per vertex (useSpecularWorkflow: the loader warns), or one beyond
    the MAX_PRIMVAR_SLOTS packing (a warning here), takes the primvar's first value."""
    warnings = [] if warnings is None else warnings
    layout = []
    for name, primvar in material.primvar_inputs.items():
        data = item.primvars.get(primvar)
        if data is None or not len(data) or name not in values:
            continue
        width = 3 if isinstance(values[name], tuple) else 1
        column = as_input(data, width)
        constant = constant_value(column)
        if constant is None and name in PRIMVAR_INPUTS:
            layout.append((name, primvar))
            continue
        if constant is None:  # the loader warns (useSpecularWorkflow varying)
            constant = column[0]
        values[name] = tuple(float(c) for c in constant) if width == 3 \
            else float(constant[0])
    order = list(PRIMVAR_INPUTS)
    layout.sort(key=lambda pair: order.index(pair[0]))
    while slot_count(tuple(n for n, _ in layout)) > MAX_PRIMVAR_SLOTS:
        name, primvar = layout.pop()
        column = as_input(item.primvars[primvar], 1)
        values[name] = float(column[0, 0])
        warnings.append(f"{item.prim_path}: more per-vertex primvar inputs than "
                        f"{4 * MAX_PRIMVAR_SLOTS} floats; {name} takes primvar "
                        f"{primvar!r}'s first value")
    return tuple(layout)


# vec4 attributes the inputs may take on a skinned mesh whose sparkle stays on the rest pose
# (its rest position and rotation take others of the 16 vertex attributes)
REST_POSE_MAX_SLOTS = 3


def rest_pose_problem(prim_path: str, fed: tuple[str, ...]) -> str | None:
    """The renderer's words when a skinned draw's per-vertex inputs leave no room for the
    rest pose (None when they fit): its sparkle then follows the deformed mesh."""
    if slot_count(fed) <= REST_POSE_MAX_SLOTS:
        return None
    return (f"{prim_path}: too many per-vertex primvar inputs to also keep the sparkle on the "
            f"rest pose; it follows the skin only as the deformed mesh")
