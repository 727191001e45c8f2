"""MaterialX support: reading .mtlx documents into USD form (what UsdMtlx does, which usd-core
lacks), MaterialX networks back out of UsdShade for MaterialXGenGlsl, and the sparkle node
library that ships with the package (`nodelib/`)."""
