"""Small float64 vector helpers of the core and the reference (arrays of shape (..., 3))."""
from __future__ import annotations

import numpy as np


def as_vectors(a: np.ndarray | tuple, name: str) -> np.ndarray:
    """`a` as a float64 array of shape (..., 3), refusing other shapes and non-finite values."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape[-1:] != (3,):
        raise ValueError(f"{name} must have shape (..., 3), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component sum of a * b over the last axis."""
    return np.sum(a * b, axis=-1)


def safe_normalize(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit vector, length) of each vector; a zero vector stays zero (length 0).

    Scales by the largest component first, so that vectors of length 1e-200 or 1e200 neither
    underflow to zero nor overflow to inf in the squared sum.
    """
    big = np.max(np.abs(a), axis=-1)
    nonzero = big > 0
    scale = np.where(nonzero, big, 1.0)
    scaled = a / scale[..., None]
    norm_scaled = np.sqrt(dot(scaled, scaled))  # in [1, sqrt(3)] where nonzero
    unit = np.where(nonzero[..., None], scaled / np.where(nonzero, norm_scaled, 1.0)[..., None],
                    0.0)
    return unit, np.where(nonzero, big * norm_scaled, 0.0)
