"""The paper's peer methods in the same renderer (docs/methods.md): shared definitions used by
the GLSL variants and the float64 references: the pixel footprint (`footprint`), the
chermain2020 dictionary (`dictionary`) and the uniforms a draw needs (`uniforms`). Which method
runs which code is the registry's (usdsparkle/core/methods.py); the float64 references live in
`usdsparkle.reference`.
"""
