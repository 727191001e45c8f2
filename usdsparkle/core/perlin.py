"""Noise functions of the jitter step (canonical step 4) in float64, vectorised over points.

- `perlin3`: Ken Perlin's improved noise (SIGGRAPH 2002): his 256-entry permutation, the
  quintic fade 6t^5 - 15t^4 + 10t^3, the 12 cube-edge gradients picked by `hash & 15`
  (16 cases, four of them repeated), the result clamped to [-1, 1]. Period 256 on each axis;
  `perlin3(q, period)` is the same noise with its lattice wrapped to a smaller integer period.
- `texture_noise`: the other noise the shader can use, a 3D texture sampled with trilinear
  filtering and GL_REPEAT wrapping, evaluated here exactly as OpenGL defines it.
- `make_noise_texture`: the texel data of that texture.

Noise texture mapping (the renderer must match it):
  texture coordinate `s = q / period` per component, `period = NOISE_TEXTURE_PERIOD = 16`
  lattice units, `R = NOISE_TEXTURE_RESOLUTION = 128` texels per axis (8 texels per lattice
  unit, 4 MiB as GL_R16F: texel values are rounded to float16, the precision the renderer
  uploads). Texel i has its centre at s = (i + 0.5) / R, i.e. at
  q = (i + 0.5) * period / R, where `make_noise_texture` stores `perlin3(q, period)`: Perlin's
  noise with its lattice wrapped to the texture's period, so the repeat has no seam, and equal
  to Perlin's own noise on [0, period - 1]^3.
  Why not period 256 (Perlin's own): it needs R >= 1024 to resolve the noise, and for R <= 128
  a power of two every texel centre (i + 0.5) * 256 / R is a lattice point, where the noise
  is 0: the texture would be all zeros.
  Filtering (OpenGL 4.5 core, section 8.14.2, GL_LINEAR, GL_REPEAT):
  `u = fract(s) * R - 0.5`, `i0 = floor(u) mod R`, `i1 = (i0 + 1) mod R`, weight `fract(u)`,
  per axis, trilinear over the 8 texels. No mipmaps (GL_TEXTURE_MIN_FILTER = GL_LINEAR).
  Layout: `texels[k, j, i]` is texel (x=i, y=j, z=k): C order with x fastest, which is
  glTexImage3D's order.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

# Ken Perlin's permutation of 0..255 (Improved Noise reference implementation, 2002).
PERMUTATION = np.array([
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225,
    140, 36, 103, 30, 69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148,
    247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117, 35, 11, 32,
    57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175,
    74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122,
    60, 211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54,
    65, 25, 63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169,
    200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173, 186, 3, 64,
    52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212,
    207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213,
    119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9,
    129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104,
    218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241,
    81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157,
    184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93,
    222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
], dtype=np.int64)
PERMUTATION.flags.writeable = False
# Doubled so that p[p[X] + Y + 1] never needs a wrap, as in Perlin's code.
_P = np.concatenate([PERMUTATION, PERMUTATION])

NOISE_TEXTURE_PERIOD = 16  # lattice units covered by one repeat of the noise texture
NOISE_TEXTURE_RESOLUTION = 128  # texels per axis: 8 per lattice unit


def fade(t: np.ndarray) -> np.ndarray:
    """Perlin's quintic fade 6t^5 - 15t^4 + 10t^3 (C2 continuous at the lattice)."""
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def grad(hash_: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Dot product of (x, y, z) with the cube-edge gradient picked by `hash & 15`.

    Perlin's 2002 selection: u = x if h < 8 else y; v = y if h < 4 else (x if h in (12, 14)
    else z); the low two bits flip the signs of u and v.
    """
    h = np.asarray(hash_) & 15
    u = np.where(h < 8, x, y)
    v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
    return np.where(h & 1, -u, u) + np.where(h & 2, -v, v)


def _lattice(c: np.ndarray, period: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell index and next index, both modulo `period`, and the fraction in the cell.

    Exact for every finite float64: floor and the float modulo are exact, and beyond 2^52
    every float is an integer (fraction 0). Non-finite input has no cell: it is refused.
    """
    if not np.all(np.isfinite(c)):
        raise ValueError("perlin3: noise coordinates must be finite")
    cell = np.floor(c)
    index = np.mod(cell, float(period)).astype(np.int64)
    return index, np.mod(index + 1, period), c - cell


def _hash(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Perlin's corner hash p[p[p[X] + Y] + Z] (indices < 256; the doubled table wraps)."""
    return _P[_P[_P[x] + y] + z]


def perlin3(q: np.ndarray, period: int = 256) -> np.ndarray:
    """Perlin's improved noise at points `q` of shape (..., 3); returns shape (...).

    Zero at every integer lattice point, continuous (C2), periodic with `period` on each axis,
    clamped to [-1, 1] (the unclamped function reaches about 1.04). `period` = 256 is Perlin's
    function exactly; a smaller integer period wraps the lattice corners modulo `period`
    (the tiled noise of the noise texture), which equals Perlin's on [0, period - 1]^3.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (3,):
        raise ValueError(f"perlin3 needs points of shape (..., 3), got shape {q.shape}")
    if int(period) != period or not 1 <= period <= 256:
        raise ValueError(f"perlin3: period must be an integer in [1, 256], got {period!r}")
    period = int(period)
    x0, x1, x = _lattice(q[..., 0], period)
    y0, y1, y = _lattice(q[..., 1], period)
    z0, z1, z = _lattice(q[..., 2], period)
    u, v, w = fade(x), fade(y), fade(z)
    xm, ym, zm = x - 1.0, y - 1.0, z - 1.0
    def edge(y_, z_, dy, dz):  # the two corners along x at lattice offset (dy, dz)
        return _lerp(u, grad(_hash(x0, y_, z_), x, dy, dz), grad(_hash(x1, y_, z_), xm, dy, dz))

    near_z = _lerp(v, edge(y0, z0, y, z), edge(y1, z0, ym, z))
    far_z = _lerp(v, edge(y0, z1, y, zm), edge(y1, z1, ym, zm))
    return np.clip(_lerp(w, near_z, far_z), -1.0, 1.0)


def _lerp(t: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a + t * (b - a)


def texture_noise(q: np.ndarray, texels: np.ndarray,
                  period: float = NOISE_TEXTURE_PERIOD) -> np.ndarray:
    """Sample the 3D noise texture `texels` at noise coordinates `q` (..., 3), as OpenGL does.

    `texels` is indexed [z, y, x] (see the module docstring); each axis may have its own size.
    Texture coordinate s = q / period; GL_LINEAR filtering with GL_REPEAT wrap, in float64
    (a GPU interpolates with a few bits of sub-texel precision: compare with a tolerance).
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (3,):
        raise ValueError(f"texture_noise needs points of shape (..., 3), got shape {q.shape}")
    data = np.asarray(texels, dtype=np.float64)
    if data.ndim != 3 or min(data.shape) < 1:
        raise ValueError(f"texture_noise needs a 3-d texel array, got shape {data.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("texture_noise: noise coordinates must be finite")
    idx = []
    weights = []
    for axis in range(3):  # x, y, z
        size = data.shape[2 - axis]
        s = q[..., axis] / period
        u = (s - np.floor(s)) * size - 0.5
        cell = np.floor(u)
        i0 = np.mod(cell, size).astype(np.int64)
        idx.append((i0, np.mod(i0 + 1, size)))
        weights.append(u - cell)
    (x0, x1), (y0, y1), (z0, z1) = idx
    wx, wy, wz = weights

    def tex(zi, yi, xi):
        return data[zi, yi, xi]

    near_z = _lerp(wy, _lerp(wx, tex(z0, y0, x0), tex(z0, y0, x1)),
                   _lerp(wx, tex(z0, y1, x0), tex(z0, y1, x1)))
    far_z = _lerp(wy, _lerp(wx, tex(z1, y0, x0), tex(z1, y0, x1)),
                  _lerp(wx, tex(z1, y1, x0), tex(z1, y1, x1)))
    return _lerp(wz, near_z, far_z)


def make_noise_texture(resolution: int = NOISE_TEXTURE_RESOLUTION,
                       period: int = NOISE_TEXTURE_PERIOD) -> np.ndarray:
    """Texels (R, R, R) float32, indexed [z, y, x]: the tiled noise at the texel centres.

    Texel (i, j, k) holds perlin3(((i, j, k) + 0.5) * period / R, period), rounded to float16
    (stored as float32, exactly) because the renderer uploads these values as GL_R16F;
    `texture_noise` samples the same values. Cached and returned read-only: a constant per (R, period).
    """
    if int(resolution) != resolution or resolution < 1:
        raise ValueError(f"make_noise_texture: resolution must be a positive integer, "
                         f"got {resolution!r}")
    if int(period) != period or not 1 <= period <= 256:
        raise ValueError(f"make_noise_texture: period must be an integer in [1, 256], "
                         f"got {period!r}")
    spacing = period / resolution
    if spacing == int(spacing) and int(spacing) % 2 == 0:
        raise ValueError(f"make_noise_texture: {resolution} texels over period {period} put every "
                         "texel centre on a lattice point, where the noise is 0; use at least "
                         f"{period} texels")
    return _noise_texture(int(resolution), int(period))


@lru_cache(maxsize=4)
def _noise_texture(resolution: int, period: int) -> np.ndarray:
    centres = (np.arange(resolution, dtype=np.float64) + 0.5) * (period / resolution)
    texels = np.empty((resolution,) * 3, dtype=np.float32)
    y, x = np.meshgrid(centres, centres, indexing="ij")
    for k, z in enumerate(centres):  # one z slice at a time keeps the temporaries small
        slab = perlin3(np.stack([x, y, np.full_like(x, z)], axis=-1), period)
        texels[k] = slab.astype(np.float16)
    texels.flags.writeable = False
    return texels
