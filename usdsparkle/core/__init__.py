"""The numpy-only core of usdsparkle: what every layer above shares and nothing below it
provides. It imports neither pxr nor moderngl (tests/test_layers.py checks it), so the stiff
cases, the reference and the tools can use it without a USD or GL stack.

- `params`: the parameter table (one ParamSpec per input; schemas/schema.usda is written
  from it) and `SparkleParams`;
- `methods`: the method registry, one record per sparkle method;
- `pcg`, `perlin`: the hash and the noise (one copy each, the shaders mirror them);
- `footprint`: the quality modes' precomputed layer-mean tables;
- `pixel_footprint`: the pixel footprint on the tangent plane (ray differentials) that the
  glint methods' shaders and references share;
- `slope_dictionary`: chermain2020's precomputed dictionary of slope distributions;
- `lights`: a light's power and its irradiance E at shading points (the float64 reference, the
  renderer's packed lights and the light culling read it);
- `vec`: small float64 vector helpers;
- `metrics`: the error metrics (one relative RMSE).
"""
