"""Float64 numpy reference of the sparkle model, independent of the GLSL shader.

Tests compare the shader against these functions; see sparkle.py for the stiff-case table,
ward.py for the guards of eq 11 and perlin.py for the noise texture mapping.
"""
from ..core.pcg import pcg3d, seed_vectors
from ..core.perlin import (NOISE_TEXTURE_PERIOD, NOISE_TEXTURE_RESOLUTION, PERMUTATION,
                     make_noise_texture, perlin3, texture_noise)
from .radiance import sparkle_radiance
from .sparkle import (INSTANCE_ORDER, fade_factor, flake_intensity, flake_tint, grid_level,
                      instance_level, remapped_view, sparkle_intensity)
from .ward import tangent_frame, ward

__all__ = [
    "pcg3d", "seed_vectors", "NOISE_TEXTURE_PERIOD",
    "NOISE_TEXTURE_RESOLUTION", "PERMUTATION", "make_noise_texture", "perlin3",
    "texture_noise", "sparkle_radiance", "INSTANCE_ORDER", "fade_factor", "flake_intensity",
    "flake_tint", "grid_level", "instance_level", "remapped_view", "sparkle_intensity",
    "tangent_frame", "ward",
]
