"""The paper's Ward anisotropic specular coefficient s (eq 11) in float64, with its guards.

`s = 0` when N.L <= 0 or N.V <= 0; else `s = alpha beta gamma`,
`alpha = sqrt(k_s (N.L) / (N.V))`, `beta = (N.L) / (4 pi a_x a_y)`,
`gamma = exp(-2 (t1^2 + t2^2) / (1 + H.N))`, `t1 = (H.T)/a_x`, `t2 = (H.B)/a_y`,
`H = (L + V)/|L + V|`, `B = N x T`. alpha beta grows like (N.L)^1.5 / sqrt(N.V): the paper's
formula, kept.

Guards (text for docs/model.md):
- Grazing view: `alpha` uses `max(N.V, 1e-4)` (NV_MIN), so s stays below
  `100 sqrt(k_s N.L) beta` as N.V -> 0+; s = 0 for N.V <= 0.
- Grazing light: s = 0 for N.L <= 0; as N.L -> 0+ s -> 0 like (N.L)^1.5.
- `1 + H.N` is clamped to at least 1e-6 (HN_MIN). For unit vectors with N.L > 0 and N.V > 0,
  H.N > 0, so the clamp never changes a lit value; L = -V gives |L + V| = 0 and H = 0.
- Roughness -> 0: beta overflows while gamma underflows. s is evaluated in log space,
  `log s = log alpha + log beta - 2 (t1^2 + t2^2) / (1 + H.N)`, then exponentiated: an
  overflowing t1^2 gives log s = -inf, s = 0, never inf * 0. a_x and a_y are clamped to
  ROUGHNESS_MIN = 1e-6 (core/params: SparkleParams.alphas, as the renderer) and log s is capped at
  LOG_S_MAX = 40 (s <= 2.4e17), the shader's SPARKLE_LOG_S_MAX: float32 products of s with
  I_total and E then stay finite.
- Tangent: T is made orthogonal to N (Gram-Schmidt) and unit. When T is zero or parallel to N
  (|T - (T.N) N| <= 1e-6 |T|, relative: a scaled instance's tangent is not unit; or below
  1e-18, where float32 squares underflow), as without UVs, the tangent of the orthonormal basis of Duff et al. (JCGT 6(1), 2017) built from N
  alone is used instead. With a_x = a_y the result does not depend on the choice of T.
- N, L, V are normalised here; a zero-length N gives N.L = 0, hence s = 0.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.params import SparkleParams
from ..core.vec import as_vectors, dot, safe_normalize

NV_MIN = 1.0e-4
HN_MIN = 1.0e-6
LOG_S_MAX = 40.0
S_MAX = math.exp(LOG_S_MAX)
TANGENT_MIN = 1.0e-6  # |T - (T.N)N| below this fraction of |T| counts as degenerate
TANGENT_FLOOR = 1.0e-18  # ... and below this length (float32 t.t underflows past 1e-36)
_LOG_4PI = math.log(4.0 * math.pi)


def basis_tangent(n: np.ndarray) -> np.ndarray:
    """A unit tangent orthogonal to the unit normal `n`, from n alone (Duff et al. 2017)."""
    sign = np.where(n[..., 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[..., 2])
    b = n[..., 0] * n[..., 1] * a
    return np.stack([1.0 + sign * n[..., 0] ** 2 * a, sign * b, -sign * n[..., 0]], axis=-1)


def tangent_frame(N: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, T, B) unit and orthogonal (N zero where the input normal is zero), B = N x T."""
    n, _ = safe_normalize(as_vectors(N, "N"))
    T = as_vectors(T, "T")
    n, T = np.broadcast_arrays(n, T)
    t_perp = T - dot(T, n)[..., None] * n
    t_unit, t_len = safe_normalize(t_perp)
    _, full_len = safe_normalize(T)
    usable = (t_len > TANGENT_MIN * full_len) & (t_len > TANGENT_FLOOR)
    t = np.where(usable[..., None], t_unit, basis_tangent(n))
    return n, t, np.cross(n, t)


def ward(N: np.ndarray, T: np.ndarray, L: np.ndarray, V: np.ndarray,
         params: SparkleParams) -> np.ndarray:
    """The specular coefficient s (eq 11) for unit vectors of shape (..., 3); shape (...)."""
    n, t, b = tangent_frame(N, T)
    l_unit, _ = safe_normalize(as_vectors(L, "L"))
    v_unit, _ = safe_normalize(as_vectors(V, "V"))
    n, t, b, l_unit, v_unit = np.broadcast_arrays(n, t, b, l_unit, v_unit)
    nl = dot(n, l_unit)
    nv = dot(n, v_unit)
    lit = (nl > 0.0) & (nv > 0.0)
    h, _ = safe_normalize(l_unit + v_unit)
    hn = dot(h, n)
    ax, ay = (np.float64(a) for a in params.alphas)
    nl_lit = np.where(lit, nl, 1.0)
    nv_lit = np.where(lit, np.maximum(nv, NV_MIN), 1.0)
    with np.errstate(divide="ignore", over="ignore"):
        # log 0 = -inf (k_s = 0) and t^2 -> inf are the exact limits: both give s = 0.
        log_alpha = 0.5 * (np.log(np.float64(params.specular)) + np.log(nl_lit) - np.log(nv_lit))
        log_beta = np.log(nl_lit) - _LOG_4PI - np.log(ax) - np.log(ay)
        t1 = dot(h, t) / ax
        t2 = dot(h, b) / ay
        exponent = -2.0 * (t1 * t1 + t2 * t2) / np.maximum(1.0 + hn, HN_MIN)
    log_s = np.minimum(log_alpha + log_beta + exponent, LOG_S_MAX)
    return np.where(lit, np.exp(log_s), 0.0)
