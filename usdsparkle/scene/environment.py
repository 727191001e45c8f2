"""A DomeLight's latlong texture as image-based lighting data (plain numpy, no GL).

`environment_map(path)` reads the image once per file (cached by path, size and mtime) and
returns an `EnvironmentMap`:

- `radiance`: the prefiltered radiance chain. Level 0 is the image resampled to BASE_WIDTH x
  BASE_HEIGHT; level k (1 .. LEVELS-1, half the size of level k-1) holds the radiance seen
  by a GGX lobe of roughness alpha_k = `level_alpha(k)` around each texel's direction (N = V =
  R, the split-sum approximation), integrated with GGX importance samples whose lookups are
  taken from a box-filtered copy of level 0 at the level their solid angle covers (filtered
  importance sampling). The level-to-alpha mapping is MaterialX's (mx_latlong_alpha_to_lod),
  so the same chain feeds MaterialX's prefiltered environment functions and the project's
  UsdPreviewSurface path.
- `irradiance`: E(N) / pi on an IRRADIANCE_WIDTH x IRRADIANCE_HEIGHT latlong map: the cosine-
  weighted sum of a box-filtered copy of level 0 over the whole sphere, computed directly (no
  spherical-harmonic truncation, so it never rings negative under a bright sun). For a constant
  environment of radiance L both maps hold L, which is what an untextured dome of radiance L
  gives.

Layout (UsdLux DomeLight, the OpenEXR latitude-longitude convention): row 0 is the top
(+Y, latitude +pi/2); column u runs from longitude +pi at u = 0 to -pi at u = 1; longitude 0
is +Z and longitude +pi/2 is +X, in the dome's own frame (`dome_from_world` of the light).
Lookups (`sample`) are bilinear, periodic in u and clamped in v, like the GL sampler.

8-bit images are sRGB-encoded and decoded here; float images are linear (UsdLux's
`auto` colour space). Alpha is ignored.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass

import numpy as np
import OpenImageIO as oiio

BASE_WIDTH, BASE_HEIGHT = 512, 256
LEVELS = 7                    # 512x256 down to 8x4
IRRADIANCE_WIDTH, IRRADIANCE_HEIGHT = 32, 16
_IRRADIANCE_SOURCE = 64       # width of the box-filtered copy the irradiance is summed from
_SAMPLES = 64                 # GGX importance samples per prefiltered texel


class EnvironmentError(OSError):
    """A dome texture that cannot be read as an environment."""


@dataclass(frozen=True)
class EnvironmentMap:
    """Prefiltered radiance levels and the irradiance map of one latlong image (float32,
    (h, w, 3) each, row 0 = top)."""

    path: str
    radiance: tuple[np.ndarray, ...]
    irradiance: np.ndarray

    @property
    def levels(self) -> int:
        return len(self.radiance)


def level_alpha(level: int, levels: int = LEVELS) -> float:
    """The GGX alpha a prefiltered level stands for (MaterialX's mapping, the inverse of
    `alpha_level`): lod/(levels-1) = b, alpha = b^2 below b = 0.5, else 2 (b - 0.375)."""
    b = level / float(levels - 1)
    return b * b if b < 0.5 else 2.0 * (b - 0.375)


def alpha_level(alpha, levels: int = LEVELS):
    """The (fractional) level of the chain for GGX alpha (MaterialX mx_latlong_alpha_to_lod)."""
    alpha = np.asarray(alpha, dtype=np.float64)
    bias = np.where(alpha < 0.25, np.sqrt(np.maximum(alpha, 0.0)), 0.5 * alpha + 0.375)
    return bias * float(levels - 1)


# ------------------------------------------------------------------ directions and lookups
def latlong_uv(d: np.ndarray) -> np.ndarray:
    """(..., 2) texture coordinates (u, v), v = 0 at the top row, of unit directions d (..., 3)
    in the dome's frame."""
    d = np.asarray(d, dtype=np.float64)
    u = 0.5 - np.arctan2(d[..., 0], d[..., 2]) / (2.0 * math.pi)
    v = 0.5 - np.arcsin(np.clip(d[..., 1], -1.0, 1.0)) / math.pi
    return np.stack([u, v], axis=-1)


def latlong_directions(height: int, width: int) -> np.ndarray:
    """(height, width, 3) unit directions of the texel centres of a latlong image."""
    v = (np.arange(height) + 0.5) / height
    u = (np.arange(width) + 0.5) / width
    lat = math.pi * (0.5 - v)[:, None]
    lon = math.pi * (1.0 - 2.0 * u)[None, :]
    return np.stack(np.broadcast_arrays(np.cos(lat) * np.sin(lon), np.sin(lat),
                                        np.cos(lat) * np.cos(lon)), axis=-1)


def texel_solid_angles(height: int, width: int) -> np.ndarray:
    """(height, 1) solid angle of one texel of each row (exact for the latitude band)."""
    edges = math.pi * (0.5 - np.arange(height + 1) / height)
    return ((2.0 * math.pi / width) * (np.sin(edges[:-1]) - np.sin(edges[1:])))[:, None]


def sample(image: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Bilinear lookup (periodic u, clamped v) of `image` (h, w, C) in directions d (..., 3)."""
    h, w = image.shape[:2]
    uv = latlong_uv(d)
    x = uv[..., 0] * w - 0.5
    y = np.clip(uv[..., 1] * h - 0.5, 0.0, h - 1.0)
    x0 = np.floor(x)
    y0 = np.minimum(np.floor(y), h - 2.0) if h > 1 else np.zeros_like(y)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None] if h > 1 else np.zeros_like(y)[..., None]
    xi0 = x0.astype(np.int64) % w
    xi1 = (xi0 + 1) % w
    yi0 = y0.astype(np.int64)
    yi1 = np.minimum(yi0 + 1, h - 1)
    img = np.asarray(image, dtype=np.float64)
    top = img[yi0, xi0] * (1.0 - fx) + img[yi0, xi1] * fx
    bottom = img[yi1, xi0] * (1.0 - fx) + img[yi1, xi1] * fx
    return top * (1.0 - fy) + bottom * fy


def sample_level(env: EnvironmentMap, d: np.ndarray, level) -> np.ndarray:
    """Trilinear lookup of the radiance chain at (fractional) `level`, as textureLod does."""
    level = np.clip(np.broadcast_to(np.asarray(level, np.float64), d.shape[:-1]), 0.0,
                    env.levels - 1.0)
    lo = np.floor(level).astype(np.int64)
    hi = np.minimum(lo + 1, env.levels - 1)
    f = (level - lo)[..., None]
    out = np.zeros(d.shape[:-1] + (3,))
    for k in np.unique(np.concatenate([lo.ravel(), hi.ravel()])):
        value = sample(env.radiance[k], d)
        out += np.where((lo == k)[..., None], value * (1.0 - f), 0.0)
        out += np.where((hi == k)[..., None], value * f, 0.0)
    return out


# ------------------------------------------------------------------ building the maps
def box_chain(base: np.ndarray, levels: int) -> list[np.ndarray]:
    """`base` and its 2x2 box averages, `levels` images in all."""
    chain = [np.asarray(base, np.float64)]
    for _ in range(levels - 1):
        a = chain[-1]
        h, w = a.shape[:2]
        chain.append(a.reshape(h // 2, 2, w // 2, 2, -1).mean(axis=(1, 3)))
    return chain


def _hammersley(n: int) -> np.ndarray:
    i = np.arange(n, dtype=np.uint32)
    bits = i.copy()
    bits = ((bits << 16) | (bits >> 16)) & 0xFFFFFFFF
    bits = ((bits & 0x55555555) << 1) | ((bits & 0xAAAAAAAA) >> 1)
    bits = ((bits & 0x33333333) << 2) | ((bits & 0xCCCCCCCC) >> 2)
    bits = ((bits & 0x0F0F0F0F) << 4) | ((bits & 0xF0F0F0F0) >> 4)
    bits = ((bits & 0x00FF00FF) << 8) | ((bits & 0xFF00FF00) >> 8)
    return np.stack([(i + 0.5) / n, bits.astype(np.float64) / 2.0 ** 32], axis=-1)


def _frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents orthogonal to unit normals n (..., 3) (Duff et al. 2017)."""
    sign = np.where(n[..., 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[..., 2])
    b = n[..., 0] * n[..., 1] * a
    t = np.stack([1.0 + sign * n[..., 0] ** 2 * a, sign * b, -sign * n[..., 0]], axis=-1)
    s = np.stack([b, sign + n[..., 1] ** 2 * a, -n[..., 1]], axis=-1)
    return t, s


def prefilter(chain: list[np.ndarray], alpha: float, height: int, width: int,
              samples: int = _SAMPLES) -> np.ndarray:
    """(height, width, 3): the GGX-filtered radiance (N = V = R) of the environment whose
    box chain is `chain`, for roughness `alpha` (see the module doc)."""
    R = latlong_directions(height, width).reshape(-1, 3)
    t, s = _frame(R)
    xi = _hammersley(samples)
    a2 = alpha * alpha
    phi = 2.0 * math.pi * xi[:, 0]
    cos_h = np.sqrt((1.0 - xi[:, 1]) / (1.0 + (a2 - 1.0) * xi[:, 1]))
    sin_h = np.sqrt(np.maximum(0.0, 1.0 - cos_h * cos_h))
    # GGX D(h) and the pdf of L = reflect(-R, H) with N = V: D (N.H) / (4 V.H) = D / 4.
    d = a2 / (math.pi * (cos_h * cos_h * (a2 - 1.0) + 1.0) ** 2)
    pdf = d / 4.0
    base_h, base_w = chain[0].shape[:2]
    out = np.zeros((R.shape[0], 3))
    weight = np.zeros(R.shape[0])
    for j in range(samples):
        H = (t * (sin_h[j] * math.cos(phi[j])) + s * (sin_h[j] * math.sin(phi[j]))
             + R * cos_h[j])
        VH = np.sum(R * H, axis=-1, keepdims=True)
        L = 2.0 * VH * H - R
        NL = np.sum(R * L, axis=-1)
        keep = NL > 0.0
        if not keep.any():
            continue
        # Filtered importance sampling: the level whose texel solid angle matches the
        # sample's share of the lobe, 1/(samples pdf).
        cos_lat = np.sqrt(np.maximum(1.0 - L[:, 1] ** 2, 1e-6))
        texel = (2.0 * math.pi / base_w) * (math.pi / base_h) * cos_lat
        level = 0.5 * np.log2(1.0 / (samples * pdf[j] * texel)) + 1.0
        level = np.clip(level, 0.0, len(chain) - 1.0)
        lo = np.floor(level).astype(np.int64)
        f = (level - lo)[:, None]
        value = np.zeros((R.shape[0], 3))
        for k in np.unique(lo):
            m = lo == k
            value[m] = (sample(chain[k], L[m]) * (1.0 - f[m])
                        + sample(chain[min(k + 1, len(chain) - 1)], L[m]) * f[m])
        w = np.where(keep, NL, 0.0)
        out += value * w[:, None]
        weight += w
    return (out / np.maximum(weight, 1e-30)[:, None]).reshape(height, width, 3)


def irradiance_map(image: np.ndarray, height: int = IRRADIANCE_HEIGHT,
                   width: int = IRRADIANCE_WIDTH) -> np.ndarray:
    """(height, width, 3) E(N)/pi of the latlong radiance `image`, summed directly over the
    image's texels (E = sum L max(N.L, 0) dOmega)."""
    h, w = image.shape[:2]
    L = latlong_directions(h, w).reshape(-1, 3)
    N = latlong_directions(height, width).reshape(-1, 3)
    weights = np.maximum(N @ L.T, 0.0) * np.repeat(texel_solid_angles(h, w)[:, 0], w)[None, :]
    # Each output texel's weights are scaled to integrate to pi, as the cosine does exactly:
    # a constant environment gives exactly its radiance (the texel sum is off by ~1e-3).
    weights *= math.pi / weights.sum(axis=1, keepdims=True)
    return (weights @ np.asarray(image, np.float64).reshape(-1, 3) / math.pi
            ).reshape(height, width, 3)


def build_environment(base: np.ndarray, path: str = "<array>") -> EnvironmentMap:
    """The maps of a latlong radiance image already at BASE_HEIGHT x BASE_WIDTH (h, w, 3)."""
    base = np.asarray(base, dtype=np.float64)
    if base.shape != (BASE_HEIGHT, BASE_WIDTH, 3):
        raise ValueError(f"expected a ({BASE_HEIGHT}, {BASE_WIDTH}, 3) image, got {base.shape}")
    chain = box_chain(base, LEVELS)
    levels = [base]
    for k in range(1, LEVELS):
        levels.append(prefilter(chain, level_alpha(k), BASE_HEIGHT >> k, BASE_WIDTH >> k))
    source = chain[int(round(math.log2(BASE_WIDTH / _IRRADIANCE_SOURCE)))]
    return EnvironmentMap(path=path,
                          radiance=tuple(np.ascontiguousarray(x, np.float32) for x in levels),
                          irradiance=np.ascontiguousarray(irradiance_map(source), np.float32))


def read_latlong(path: str) -> np.ndarray:
    """The image at `path` as linear RGB resampled to (BASE_HEIGHT, BASE_WIDTH, 3) float64.
    Raises EnvironmentError when OpenImageIO cannot read it."""
    buf = oiio.ImageBuf(path)
    if buf.has_error:
        raise EnvironmentError(f"{path}: {buf.geterror()}")
    spec = buf.spec()
    eight_bit = spec.format.basetype in (oiio.UINT8, oiio.INT8)
    nchannels = spec.nchannels
    resized = oiio.ImageBufAlgo.resize(buf, roi=oiio.ROI(0, BASE_WIDTH, 0, BASE_HEIGHT, 0, 1,
                                                          0, nchannels))
    pixels = resized.get_pixels(oiio.FLOAT)
    if pixels is None or resized.has_error or buf.has_error:
        raise EnvironmentError(f"{path}: {resized.geterror() or buf.geterror() or 'no pixels'}")
    pixels = np.asarray(pixels, dtype=np.float64).reshape(BASE_HEIGHT, BASE_WIDTH, nchannels)
    rgb = pixels[..., :3] if nchannels >= 3 else np.repeat(pixels[..., :1], 3, axis=-1)
    if eight_bit:
        rgb = np.clip(rgb, 0.0, 1.0)
        rgb = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    if not np.all(np.isfinite(rgb)):
        raise EnvironmentError(f"{path}: holds Inf or NaN pixels")
    return np.maximum(rgb, 0.0)


def latlong_problem(path: str) -> str | None:
    """Why `path` is not usable as a latlong dome texture (None when it is): unreadable (its
    pixels are read, once per file version), holding Inf/NaN, or not the 2:1 width:height of
    a latitude-longitude image. The loader asks, so validate reports what render would."""
    inp = oiio.ImageInput.open(path)
    if inp is None:
        return f"{path}: {oiio.geterror() or 'not an image OpenImageIO can read'}"
    spec = inp.spec()
    inp.close()
    if spec.width != 2 * spec.height:
        return (f"{path}: {spec.width}x{spec.height} is not a latitude-longitude image "
                f"(width must be twice the height)")
    try:
        _base(*_version(path))
    except EnvironmentError as exc:
        return str(exc)
    return None


def latlong_peak(path: str) -> float:
    """The brightest channel value of the image at `path` (as read_latlong reads it)."""
    return float(np.max(_base(*_version(path))))


def _version(path: str) -> tuple[str, int, int]:
    try:
        st = os.stat(path)
    except OSError as exc:
        raise EnvironmentError(f"{path}: {exc.strerror}") from None
    return os.path.realpath(path), st.st_size, st.st_mtime_ns


@functools.lru_cache(maxsize=8)
def _base(path: str, size: int, mtime_ns: int) -> np.ndarray:
    return read_latlong(path)


@functools.lru_cache(maxsize=8)
def _cached(path: str, size: int, mtime_ns: int) -> EnvironmentMap:
    return build_environment(_base(path, size, mtime_ns), path)


def environment_map(path: str) -> EnvironmentMap:
    """The EnvironmentMap of a latlong image file, computed once per file version."""
    return _cached(*_version(path))
