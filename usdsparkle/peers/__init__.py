"""The paper's peer methods in the same renderer (docs/methods.md): shared definitions used by
the GLSL variants: the uniforms a draw needs (`uniforms`). The pixel footprint and the
chermain2020 slope dictionary they share with the float64 references are numpy-only, in the
core (`usdsparkle.core.pixel_footprint`, `usdsparkle.core.slope_dictionary`). Which method
runs which code is the registry's (usdsparkle/core/methods.py); the float64 references live in
`usdsparkle.reference`.
"""
