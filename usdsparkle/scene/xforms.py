"""USD row-vector matrices in scene units -> column-vector float64 matrices in metres.

A point in metres is p_m = s p (s = metersPerUnit), so a transform M in scene units becomes
S M S^-1 in metres: the 3x3 part is unchanged and only the translation is scaled.
"""
from __future__ import annotations

import numpy as np
from pxr import Usd, UsdGeom


def to_column(matrix, mpu: float) -> np.ndarray:
    """(4, 4) column-vector metres matrix from a Gf.Matrix4d (row-vector, scene units)."""
    m = np.array(matrix, dtype=np.float64).T
    m[:3, 3] *= mpu
    return m


def to_column_array(matrices, mpu: float) -> np.ndarray:
    """(K, 4, 4) version of `to_column` for a VtMatrix4dArray."""
    m = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4).transpose(0, 2, 1).copy()
    m[:, :3, 3] *= mpu
    return m


def instancer_problem(instancer: UsdGeom.PointInstancer, tc: Usd.TimeCode,
                      prototype_count: int) -> str | None:
    """Why a PointInstancer cannot be drawn at `tc` (None when it can): protoIndices outside
    the prototypes, or positions, orientations, scales, velocities shorter or longer than
    protoIndices. USD would print a warning and give no transforms; the loader skips the
    instancer with these words instead, and validate reports them."""
    path = instancer.GetPath()
    when = "" if tc.IsDefault() else f" at time {tc.GetValue():g}"
    proto = np.asarray(instancer.GetProtoIndicesAttr().Get(tc) or [], dtype=np.int64)
    bad = (proto < 0) | (proto >= prototype_count)
    if bad.any():
        return (f"{path}: {int(np.count_nonzero(bad))} of {len(proto)} protoIndices{when} are "
                f"outside the {prototype_count} prototypes (first: {int(proto[bad][0])}); "
                f"instancer skipped")
    for attr in (instancer.GetPositionsAttr(), instancer.GetOrientationsAttr(),
                 instancer.GetScalesAttr(), instancer.GetVelocitiesAttr(),
                 instancer.GetAngularVelocitiesAttr()):
        if not attr or not attr.HasValue():
            continue
        value = attr.Get(tc)
        if value is not None and len(value) != len(proto):
            return (f"{path}: {attr.GetName()} has {len(value)} entries{when} but protoIndices "
                    f"has {len(proto)}; instancer skipped")
    return None


def instance_transforms(instancer: UsdGeom.PointInstancer, tc: Usd.TimeCode, mpu: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Visible instances of a PointInstancer at `tc`: (K, 4, 4) prototype-root-to-instancer
    transforms (the prototype root's own xform included) and their (K,) prototype indices.
    invisibleIds and inactiveIds are applied through the instancer's mask."""
    xforms = instancer.ComputeInstanceTransformsAtTime(
        tc, tc, UsdGeom.PointInstancer.IncludeProtoXform, UsdGeom.PointInstancer.IgnoreMask)
    proto = np.asarray(instancer.GetProtoIndicesAttr().Get(tc) or [], dtype=np.int64)
    if xforms is None or not len(xforms) or len(proto) != len(xforms):
        return np.zeros((0, 4, 4)), np.zeros(0, dtype=np.int64)
    matrices = to_column_array(xforms, mpu)
    mask = instancer.ComputeMaskAtTime(tc)
    if mask:
        keep = np.asarray(mask, dtype=bool)
        matrices, proto = matrices[keep], proto[keep]
    return matrices, proto
