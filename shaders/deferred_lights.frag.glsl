// The deferred tile lights (usdsparkle/render/renderer.py): one screen pass after the opaque
// draws, in which each pixel that a deferred draw left visible runs its tile's light loop
// once. Its draw wrote the G-buffer below (surface.frag.glsl, LIGHT_DEFERRED) and its beauty
// with every other light; this pass adds the tile's lights to the beauty (blend ONE, ONE).
// Why: on llvmpipe a fragment block costs the same however few of its pixels a triangle
// covers, and the animated sample's objects are 200k triangles of under a pixel each, so a
// forward light loop there ran about ten times per visible pixel; here it runs once.
// Only base shading (no sparkle, no glints: their light sums stay forward) of opaque draws.
// Switches: LIGHT_MERGED (some draw lists representatives), WITH_CLEARCOAT (some draw may
// have a clearcoat), COUNT_LIGHT_ITERATIONS (measurement only).
//   u_gPosition: camera-relative P, w the draw's slot + 1 (0: no deferred draw here)
//   u_gNormal: shading normal N, w GGX alpha; u_gDiffuse: diffuse albedo, w clearcoat;
//   u_gF0: F0, w clearcoat alpha (F90 is 1, as evaluateSurface makes it)
//   u_drawGrids[slot], u_drawRows[slot]: the draw's tile grid (light_tiles.glsl's u_tileGrid)
//     and its rows
#include "common.glsl"
#include "brdf.glsl"
#include "light_tiles.glsl"
#include "view.glsl"
#if LIGHT_MERGED
#include "merged_lights.glsl"
#endif
#if COUNT_LIGHT_ITERATIONS
layout(std430, binding = 1) buffer LightIterations { uint u_lightIterations; };
#endif

uniform sampler2D u_gPosition;
uniform sampler2D u_gNormal;
uniform sampler2D u_gDiffuse;
uniform sampler2D u_gF0;
uniform ivec4 u_drawGrids[DEFERRED_SLOTS];
uniform int u_drawRows[DEFERRED_SLOTS];

layout(location = 0) out vec4 o_beauty;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec4 g0 = texelFetch(u_gPosition, pixel, 0);
    int slot = int(g0.w) - 1;
    if (slot < 0) discard;
    vec4 g1 = texelFetch(u_gNormal, pixel, 0);
    vec4 g2 = texelFetch(u_gDiffuse, pixel, 0);
    vec4 g3 = texelFetch(u_gF0, pixel, 0);
    Surface surf;
    surf.diffuseAlbedo = g2.rgb;
    surf.F0 = g3.rgb;
    surf.F90 = vec3(1.0);
    surf.alpha = g1.w;
    // read only with WITH_CLEARCOAT (brdf.glsl leaves the lobe out without it: no deferred
    // draw has a coat, 0 everywhere in the G-buffer)
    surf.clearcoat = g2.w;
    surf.clearcoatAlpha = g3.w;
    surf.emissive = vec3(0.0);   // the draw added it, with its other lights
    surf.opacity = 1.0;          // opaque draws only
    surf.occlusion = 1.0;        // read by the dome term alone, which the draw shaded
    vec3 v_rel = g0.xyz;
    vec3 V = viewDirection(v_rel);
    vec3 N = g1.xyz;
    vec3 color = vec3(0.0);
    vec3 specular = vec3(0.0);
    // The tile loops of surface.frag.glsl for base shading (no sparkle or glint sums).
    ivec3 tile = tileListOf(u_drawGrids[slot], u_drawRows[slot]);
    for (int k = tile.x; k < tile.x + tile.y; ++k) {
        vec3 L, E;
        if (!tileLeafLight(k, v_rel, L, E)) continue;
        shadeLight(surf, N, V, L, E, color, specular);
    }
#if LIGHT_MERGED
    for (int k = tile.x + tile.y; k < tile.x + tile.y + tile.z; ++k) {
        vec3 L, E;
        float spread2;
        if (!tileMergedLight(k, v_rel, N, L, E, spread2)) continue;
        shadeLight(widenedLobes(surf, spread2), N, V, L, E, color, specular);
    }
#endif
#if COUNT_LIGHT_ITERATIONS
    atomicAdd(u_lightIterations, uint(tile.y + tile.z));
#endif
    o_beauty = vec4(color + specular, 0.0);  // the draw's alpha is 1: color * 1 + specular
}
