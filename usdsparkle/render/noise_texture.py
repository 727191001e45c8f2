"""The precomputed 3D noise texture of `noise="texture"` (the paper's future-work variant).

Exact mapping, so that a reference can sample the same texels the same way:

- Texture: `RESOLUTION`^3 = 128^3 texels, one channel, R16F (the data below, as float16),
  covering `PERIOD` = 16 lattice units per axis (8 texels per lattice unit).
- Texel `(i, j, k)` (x = i fastest in memory, array index `[k, j, i]`) holds
  `perlin_periodic((i + 0.5) * PERIOD / RESOLUTION, (j + 0.5) ..., (k + 0.5) ..., period=16)`:
  Perlin's improved noise (his permutation, quintic fade, 12 edge gradients, clamped to
  [-1, 1]) with the lattice cell indices taken modulo 16 before hashing, so the field is
  seamless over one texture period. Values are computed in float64, then rounded to float16.
- Lookup of noise at lattice coordinate q (shaders/noise_texture.glsl):
  `qm = q - 16 floor(q / 16)`, texture coordinate `u = qm / 16` in [0, 1), trilinear filtering
  (GL_LINEAR, no mipmaps) with GL_REPEAT: texel space `x = u * 128 - 0.5`, `i0 = floor(x)`,
  weight `x - i0`, indices `i0` and `i0 + 1` modulo 128 (likewise y, z).
  GPUs quantise the filter weights (typically to 8 bits), a reference in float64 will differ
  by up to about 1/256 of a neighbouring-texel difference.

This is a different function from the runtime `perlin3` (period 256): both renderers must use
the same choice. The texels are `usdsparkle.core.perlin.make_noise_texture`'s, the one copy of
the noise the reference samples too.
"""
from __future__ import annotations

import functools

import numpy as np

from ..core.perlin import NOISE_TEXTURE_PERIOD as PERIOD
from ..core.perlin import NOISE_TEXTURE_RESOLUTION as RESOLUTION
from ..core.perlin import make_noise_texture


@functools.lru_cache(maxsize=1)
def noise_texture_data() -> np.ndarray:
    """The (R, R, R) float16 texel array, indexed [k, j, i] (z, y, x); see the module doc."""
    data = make_noise_texture(RESOLUTION, PERIOD).astype(np.float16)
    data.setflags(write=False)
    return data
