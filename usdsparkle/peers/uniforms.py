"""Uniform values of the glint (peer) shaders, computed on the CPU in float64.

The renderer writes these next to the multi-grid uniforms: `footprint_uniforms` once per frame
(the camera's pixel axes, shaders/footprint.glsl), and per draw `glint_uniforms` (what every
glint method reads, glints.glsl) and the function its method's record names as `uniforms`
(Deliot, hybrid, Zirr and Chermain parameters: shaders/deliot2023.glsl, zirr2016.glsl,
chermain2020.glsl).
"""
from __future__ import annotations

import math

import numpy as np

from ..core.params import SparkleParams, flake_peak_sum
from ..scene.types import CameraData
from ..core.pixel_footprint import pixel_axes



def footprint_uniforms(camera: CameraData, width: int, height: int) -> dict[str, tuple]:
    """{uniform: (value, dtype)} of the output pixel's world ray steps (not the ssaa samples':
    the samples of a pixel share its footprint)."""
    ex, ey, depth_axis = pixel_axes(camera, width, height)
    return {"u_fpPixelX": (ex, "f4"), "u_fpPixelY": (ey, "f4"), "u_fpDepthAxis": (depth_axis, "f4")}


def glint_uniforms(params: SparkleParams) -> dict[str, tuple]:
    """{uniform: (value, dtype)} every glint method reads (shaders/glints.glsl); each method's
    own come from its record's `uniforms` (core/methods.py)."""
    return {"u_glColor": (np.asarray(params.color, np.float64) * float(params.intensity), "f4")}


def deliot_uniforms(params: SparkleParams) -> dict[str, tuple]:
    """deliot2023 (shaders/deliot2023.glsl)."""
    ax, ay = params.alphas
    r = float(params.deliot_microfacet_roughness)
    return {
        "u_dlScreenScale": (float(params.deliot_screen_space_scale), "f4"),
        "u_dlLogDensity": (float(params.deliot_log_microfacet_density), "f4"),
        "u_dlRoughness": (r, "f4"),
        "u_dlRandomization": (float(params.deliot_density_randomization), "f4"),
        "u_dlSeed": (int(params.seed), "u4"),
        "u_dlAx": (ax, "f4"),
        "u_dlAy": (ay, "f4"),
        "u_dlDmaxOverR": (1.0 / (math.pi * ax * ay * r), "f4"),
    }


def hybrid_mean_intensity(params: SparkleParams) -> np.ndarray:
    """E[I_total] of the multi-grid flakes at view cosines c = |Vdir.N| = i / 16 (17 values,
    without the fade): core/params.flake_peak_sum (peak x grids x seeds) x the volume mean
    of one instance's I / peak (usdsparkle.core.footprint). The hybrid divides the flakes by it (brightness match,
    docs/methods.md); eq 8's stretch off uses the c = 1 row."""
    from ..core.footprint import fourier_table
    mean = np.array(fourier_table(params)[:, 0], np.float64)
    return flake_peak_sum(params) * mean


def hybrid_uniforms(params: SparkleParams) -> dict[str, tuple]:
    """The hybrid (shaders/glints.glsl): Deliot's, the transition distance and E[I_total] per
    view cosine."""
    return {**deliot_uniforms(params),
            "u_hyTransition": (float(params.hybrid_transition_distance), "f4"),
            "u_hyMeanI": (hybrid_mean_intensity(params), "f4")}


ZIRR_SEARCH_CONE = 0.01  # the authors' default search cone, paraboloid-map units


def zirr_cone(params: SparkleParams) -> float:
    """Cone size of zirr2016's half-vector lattice on the paraboloid map 0.75 h.xy / (1 + h.z):
    mu + the search cone, as the authors' code sizes it."""
    return float(params.zirr_micro_roughness) + ZIRR_SEARCH_CONE


def zirr_uniforms(params: SparkleParams) -> dict[str, tuple]:
    """zirr2016 (shaders/zirr2016.glsl): the biscale lobe's alphas and constants."""
    mu = float(params.zirr_micro_roughness)
    atx, aty = (math.hypot(a, mu) for a in params.alphas)
    return {
        "u_ptSeed": (int(params.seed), "u4"),
        "u_zrLogDensity": (float(params.zirr_log_microdetail_density), "f4"),
        "u_zrVariation": (float(params.zirr_size_variation), "f4"),
        "u_zrDynamicRange": (float(params.zirr_dynamic_range), "f4"),
        "u_zrCone": (zirr_cone(params), "f4"),
        "u_zrAx": (atx, "f4"),
        "u_zrAy": (aty, "f4"),
        "u_zrPeakRatio": (mu * mu / (atx * aty), "f4"),
        "u_zrInvPeakArea": (1.0 / (math.pi * mu * mu), "f4"),
    }


def chermain_uniforms(params: SparkleParams) -> dict[str, tuple]:
    """chermain2020 (shaders/chermain2020.glsl); the dictionary texture itself is bound by the
    renderer (`dictionary_texture_data`)."""
    from ..core.slope_dictionary import ALPHA_DICT, DISTRIBUTIONS, LEVELS, SLOPE_MAX
    return {
        "u_ptSeed": (int(params.seed), "u4"),
        "u_chLogDensity": (float(params.chermain_log_microfacet_density), "f4"),
        "u_chRelativeArea": (float(params.chermain_microfacet_relative_area), "f4"),
        "u_chRandomization": (float(params.chermain_density_randomization), "f4"),
        "u_chSlopeMax": (SLOPE_MAX, "f4"),
        "u_chAlphaDict": (ALPHA_DICT, "f4"),
        "u_chDistributions": (DISTRIBUTIONS, "i4"),
        "u_chLevels": (LEVELS, "i4"),
        "u_chAx": (params.alphas[0], "f4"),
        "u_chAy": (params.alphas[1], "f4"),
    }
