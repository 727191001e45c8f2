"""The 3D PCG hash (Jarzynski and Olano, JCGT 9(3), 2020) in wrapping uint32 numpy arithmetic.

Every implementation of the sparkle model draws its per-seed vectors `r_s` and its per-flake
colours from this hash, so that the GLSL shader and this reference see the same random numbers
(docs/model.md, "r_s" and "Per-flake colour variation").
"""
from __future__ import annotations

import numpy as np

_MULTIPLIER = np.uint32(1664525)
_INCREMENT = np.uint32(1013904223)
_SHIFT = np.uint32(16)
TWO_POW_32 = 4294967296.0


def pcg3d(v: np.ndarray) -> np.ndarray:
    """Hash integer vectors `v` of shape (..., 3) to uint32 vectors of the same shape.

    `v = v * 1664525 + 1013904223; v.x += v.y v.z; v.y += v.z v.x; v.z += v.x v.y;
    v ^= v >> 16;` then the three additions again, all modulo 2^32 (the sequential updates use
    the components already changed, as the GLSL original does). Inputs are taken modulo 2^32.
    """
    arr = np.asarray(v)
    if arr.shape[-1:] != (3,):
        raise ValueError(f"pcg3d needs vectors of shape (..., 3), got shape {arr.shape}")
    # Array (not scalar) arithmetic wraps silently; at least 2-d keeps it an array.
    w = np.array(np.mod(arr.astype(np.int64) if arr.dtype.kind in "iub" else arr, 2**32),
                 dtype=np.uint32, ndmin=2)
    w = w * _MULTIPLIER + _INCREMENT
    x, y, z = w[..., 0].copy(), w[..., 1].copy(), w[..., 2].copy()
    x += y * z
    y += z * x
    z += x * y
    x ^= x >> _SHIFT
    y ^= y >> _SHIFT
    z ^= z >> _SHIFT
    x += y * z
    y += z * x
    z += x * y
    return np.stack([x, y, z], axis=-1).reshape(arr.shape)


def seed_vectors(seed: int, count: int) -> np.ndarray:
    """The per-seed vectors `r_s = pcg3d(seed, s, 0) / 2^32 - 0.5` for s = 0..count-1.

    Returns a (count, 3) float64 array with components in [-0.5, 0.5). Constant per material:
    the renderer computes the same vectors once and passes them as a uniform.
    """
    if count < 0:
        raise ValueError(f"seed_vectors: count must be >= 0, got {count}")
    s = np.arange(count, dtype=np.int64)
    keys = np.stack([np.full(count, seed, dtype=np.int64), s, np.zeros(count, dtype=np.int64)],
                    axis=-1)
    return pcg3d(keys).astype(np.float64) / TWO_POW_32 - 0.5


def unit24(h: np.ndarray) -> np.ndarray:
    """The top 24 bits of a uint32 hash as a float in [0, 1) (exact in float32 as well)."""
    return (np.asarray(h, np.uint32) >> np.uint32(8)).astype(np.float64) / 16777216.0


def gaussian(h1: np.ndarray, h2: np.ndarray) -> np.ndarray:
    """A standard normal number from two hashes (Box-Muller; h1's uniform is in (0, 1))."""
    u1 = ((np.asarray(h1, np.uint32) >> np.uint32(8)).astype(np.float64) + 0.5) / 16777216.0
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * unit24(h2))
