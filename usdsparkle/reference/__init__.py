"""Float64 numpy reference of the sparkle model, independent of the GLSL shader.

Tests compare the shader against these functions; see sparkle.py for the stiff-case table,
ward.py for the guards of eq 11 (the hashes and the noise are core/pcg.py and core/perlin.py).
"""
from .radiance import sparkle_radiance
from .sparkle import (INSTANCE_ORDER, fade_factor, flake_intensity, flake_tint, grid_level,
                      instance_level, remapped_view, sparkle_intensity)
from .ward import tangent_frame, ward

__all__ = [
    "sparkle_radiance", "INSTANCE_ORDER", "fade_factor", "flake_intensity",
    "flake_tint", "grid_level", "instance_level", "remapped_view", "sparkle_intensity",
    "tangent_frame", "ward",
]
