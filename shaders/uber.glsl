// Uber shader: the value macros of a specialised variant become uniforms (runtime branches).
uniform int u_sparkleOn;
uniform int u_gridCount;
uniform int u_seedCount;
uniform int u_nSphere;
uniform int u_nDistant;
uniform int u_nRect;
uniform int u_nDisk;
uniform int u_nDome;
uniform int u_envMapOn;      // a textured dome (environment.glsl)
uniform int u_anisotropic;
uniform int u_jitterOn;
uniform int u_colorVariationOn;
uniform int u_fadeOn;
uniform int u_spaceWorld;
uniform int u_qualityFootprint;
uniform int u_qualitySmoothLod;
uniform int u_qualityHarmonics;  // layer-mean harmonics summed (footprint modes)
uniform int u_normalMapOn;
uniform int u_cutoutOn;
uniform int u_vertexColorsOn;
uniform int u_stretchOn;
uniform int u_wangViewOn;
uniform int u_unlitOn;
uniform int u_useTex[10];
