// Forward shading of one UsdPreviewSurface (+ sparkle) fragment into linear HDR targets.
// Variant defines come first (usdsparkle/render/variants.py); see that module for the list.
#include "common.glsl"
#include "view.glsl"
#if UBER
#include "uber.glsl"
#endif
#include "textures.glsl"
#include "brdf.glsl"
#include "lights.glsl"
#if WITH_ENV_MAP
#include "environment.glsl"
#endif
#if LIGHT_TILED
#include "light_tiles.glsl"
#endif
#if LIGHT_MERGED
#include "merged_lights.glsl"
#endif
#if COUNT_LIGHT_ITERATIONS
// Measurement only (Renderer(count_light_iterations=True)): every shaded fragment adds its
// local-light loop's trip count; the early depth test stays on as without the counter.
layout(early_fragment_tests) in;
layout(std430, binding = 1) buffer LightIterations { uint u_lightIterations; };
#endif
#if WITH_SPARKLE
#include "sparkle.glsl"
#if WITH_QUALITY
#include "sparkle_quality.glsl"
#endif
#endif
#if WITH_GLINTS
#include "glints.glsl"
#endif
// The multi-grid term's factor of a point or distant light, and of a rect or disk light. Under
// the hybrid a kind its record's `light_kinds` gives to the glints (GLINT_POINT_LIGHTS,
// GLINT_AREA_LIGHTS, render/variants.py) gets the brightness-matched far parent
// (glints.glsl); a kind the glints do not take gets the multi-grid term at full weight.
#if WITH_SPARKLE && HYBRID && GLINT_POINT_LIGHTS
#define MULTIGRID_POINT_TERM(N, T, B, V, L) hybridFarLight(glints, N, T, B, V, L)
#elif WITH_SPARKLE
#define MULTIGRID_POINT_TERM(N, T, B, V, L) sparkleWard(N, T, B, V, L)
#endif
#if WITH_SPARKLE && HYBRID && GLINT_AREA_LIGHTS
#define MULTIGRID_AREA_TERM(N, T, B, V, L) hybridFarLight(glints, N, T, B, V, L)
#elif WITH_SPARKLE
#define MULTIGRID_AREA_TERM(N, T, B, V, L) sparkleWard(N, T, B, V, L)
#endif
// One light of irradiance E along L, the one accumulation every light loop below shares: the
// shading of `surface` (surf, or a merged light's widened copy), the multi-grid Ward sum (its
// factor `mgTerm`) and the glints (`kind`). A dome adds only its sparkle term (it shades apart).
#if WITH_SPARKLE
#define ACCUMULATE_SPARKLE(mgTerm) if (SPARKLE != 0) wardSum += mgTerm * E;
#else
#define ACCUMULATE_SPARKLE(mgTerm)
#endif
#if WITH_GLINTS
#define ACCUMULATE_GLINTS(kind) glintSum += glintLight(glints, N, T, B, V, L, E, kind);
#else
#define ACCUMULATE_GLINTS(kind)
#endif
#define ACCUMULATE_LIGHT(surface, mgTerm, kind) \
    shadeLight(surface, N, V, L, E, color, specular); ACCUMULATE_SPARKLE(mgTerm) ACCUMULATE_GLINTS(kind)

in vec3 v_rel;
in vec3 v_normal;
in vec3 v_tangent;
in vec2 v_uv;
in vec3 v_color;
in vec3 v_objPos;
in vec3 v_objView;
#if WITH_REST_POSITIONS
in mat3 v_objFromWorldNormal;   // skinned: per vertex, into the rest pose
#else
flat in mat3 v_objFromWorldNormal;
#endif
#if WITH_PRIMVARS
#include "primvars.glsl"
#endif

// UsdPreviewSurface input values (used where no texture feeds the input).
uniform vec3 u_diffuseColor;
uniform vec3 u_emissiveColor;
uniform vec3 u_specularColor;
uniform float u_roughness;
uniform float u_metallic;
uniform float u_clearcoat;
uniform float u_clearcoatRoughness;
uniform float u_opacity;
uniform float u_opacityThreshold;
uniform float u_ior;
uniform float u_occlusion;
uniform int u_useSpecularWorkflow;
#if WITH_SPARKLE
uniform vec3 u_spColor;         // sparkle colour x intensity
uniform float u_spBound;        // upper bound of max(I_total) x max(u_spColor)
uniform float u_spSkipBelow;    // skip I_total where the sparkle radiance bound is below this
#endif

layout(location = 0) out vec4 o_beauty;
#if WITH_AOVS
layout(location = 1) out vec4 o_sparkle;
layout(location = 2) out vec4 o_normal;
layout(location = 3) out vec4 o_depth;
#endif
#if LIGHT_DEFERRED
// A deferred draw (render/renderer.py): its tile lights are shaded once per visible pixel by
// deferred_lights.frag.glsl, which reads this G-buffer (written after the AOVs' targets).
#if WITH_AOVS
#define GBUFFER_AT 4
#else
#define GBUFFER_AT 1
#endif
layout(location = GBUFFER_AT) out vec4 o_gPosition;     // v_rel, this draw's slot + 1
layout(location = GBUFFER_AT + 1) out vec4 o_gNormal;   // N, GGX alpha
layout(location = GBUFFER_AT + 2) out vec4 o_gDiffuse;  // diffuse albedo, clearcoat
layout(location = GBUFFER_AT + 3) out vec4 o_gF0;       // F0, clearcoat alpha (F90 is 1)
uniform int u_deferredSlot;
#endif

Surface evaluateSurface(vec2 st, out float opacity, out float opacityThreshold) {
    vec3 diffuse = VERTEX_COLORS != 0 ? v_color : u_diffuseColor;
    vec3 emissive = u_emissiveColor;
    vec3 specularColor = u_specularColor;
    float roughness = u_roughness;
    float metallic = u_metallic;
    float clearcoat = u_clearcoat;
    float clearcoatRoughness = u_clearcoatRoughness;
    float occlusion = u_occlusion;
    opacity = u_opacity;
    opacityThreshold = u_opacityThreshold;
    float ior = u_ior;
// One texture-fed input: `target` = the input's value read from its texture (slot NAME).
#define TEXTURE_INPUT(NAME, target, read, sampler) \
    if (USE_TEX_##NAME != 0) target = read(sampleInput(sampler, SLOT_##NAME, st), SLOT_##NAME);
#if WITH_TEX_DIFFUSECOLOR
    TEXTURE_INPUT(DIFFUSECOLOR, diffuse, inputColor, u_tex_diffuseColor)
#endif
#if WITH_TEX_EMISSIVECOLOR
    TEXTURE_INPUT(EMISSIVECOLOR, emissive, inputColor, u_tex_emissiveColor)
#endif
#if WITH_TEX_SPECULARCOLOR
    TEXTURE_INPUT(SPECULARCOLOR, specularColor, inputColor, u_tex_specularColor)
#endif
#if WITH_TEX_ROUGHNESS
    TEXTURE_INPUT(ROUGHNESS, roughness, inputScalar, u_tex_roughness)
#endif
#if WITH_TEX_METALLIC
    TEXTURE_INPUT(METALLIC, metallic, inputScalar, u_tex_metallic)
#endif
#if WITH_TEX_CLEARCOAT
    TEXTURE_INPUT(CLEARCOAT, clearcoat, inputScalar, u_tex_clearcoat)
#endif
#if WITH_TEX_CLEARCOATROUGHNESS
    TEXTURE_INPUT(CLEARCOATROUGHNESS, clearcoatRoughness, inputScalar, u_tex_clearcoatRoughness)
#endif
#if WITH_TEX_OPACITY
    TEXTURE_INPUT(OPACITY, opacity, inputScalar, u_tex_opacity)
#endif
#if WITH_TEX_OCCLUSION
    TEXTURE_INPUT(OCCLUSION, occlusion, inputScalar, u_tex_occlusion)
#endif
#if WITH_PRIMVARS
    // Inputs fed per vertex by primvar readers (an input has one source: no texture here).
// One primvar-fed input: `target` = its per-vertex value at offset PV_NAME (-1: not fed, a
// constant condition the compiler drops).
#define PRIMVAR_INPUT(NAME, target, read) if (PV_##NAME >= 0) target = read(PV_##NAME);
    PRIMVAR_INPUT(DIFFUSECOLOR, diffuse, primvarColor)
    PRIMVAR_INPUT(EMISSIVECOLOR, emissive, primvarColor)
    PRIMVAR_INPUT(SPECULARCOLOR, specularColor, primvarColor)
    PRIMVAR_INPUT(ROUGHNESS, roughness, primvarScalar)
    PRIMVAR_INPUT(METALLIC, metallic, primvarScalar)
    PRIMVAR_INPUT(CLEARCOAT, clearcoat, primvarScalar)
    PRIMVAR_INPUT(CLEARCOATROUGHNESS, clearcoatRoughness, primvarScalar)
    PRIMVAR_INPUT(OPACITY, opacity, primvarScalar)
    PRIMVAR_INPUT(OCCLUSION, occlusion, primvarScalar)
    PRIMVAR_INPUT(IOR, ior, primvarScalar)
    PRIMVAR_INPUT(OPACITYTHRESHOLD, opacityThreshold, primvarScalar)
#endif
    Surface s;
    diffuse = max(diffuse, vec3(0.0));
    metallic = clamp(metallic, 0.0, 1.0);
    if (u_useSpecularWorkflow != 0) {
        s.diffuseAlbedo = diffuse;
        s.F0 = max(specularColor, vec3(0.0));
        s.F90 = vec3(1.0);
    } else {
        ior = clamp(ior, 0.0, 1.0e6);  // a negative or infinite ior: r0 stays in [0, 1]
        float r0 = (1.0 - ior) / (1.0 + ior);
        r0 *= r0;
        s.diffuseAlbedo = diffuse * (1.0 - metallic);
        s.F0 = mix(vec3(r0), diffuse, metallic);
        s.F90 = vec3(1.0);
    }
    float rough = clamp(roughness, MIN_ROUGHNESS, 1.0);
    s.alpha = rough * rough;
    float ccRough = clamp(clearcoatRoughness, MIN_ROUGHNESS, 1.0);
#if WITH_CLEARCOAT
    s.clearcoat = clamp(clearcoat, 0.0, 1.0);
#else
    s.clearcoat = 0.0;  // no coat above 0, none fed per texel or vertex: the lobe is left out
#endif
    s.clearcoatAlpha = ccRough * ccRough;
    s.emissive = max(emissive, vec3(0.0));
    s.opacity = clamp(opacity, 0.0, 1.0);
    s.occlusion = clamp(occlusion, 0.0, 1.0);
    return s;
}

void main() {
    float opacity;
    float opacityThreshold;
    Surface surf = evaluateSurface(v_uv, opacity, opacityThreshold);
    if (CUTOUT != 0 && opacity < opacityThreshold) discard;
    float alpha = CUTOUT != 0 ? 1.0 : surf.opacity;

    float dist = length(v_rel);
    vec3 V = viewDirection(v_rel);
    vec3 N = safeNormalize(v_normal, V);  // a zero-length normal faces the camera
    if (!gl_FrontFacing) N = -N;          // double-sided: the back face shades with -N
    vec3 T;
    vec3 B;
    buildFrame(N, v_tangent, T, B);
#if WITH_TEX_NORMAL
    if (NORMAL_MAP != 0) {
        vec3 n = inputColor(sampleInput(u_tex_normal, SLOT_NORMAL, v_uv), SLOT_NORMAL);
        N = safeNormalize(T * n.x + B * n.y + N * n.z, N);
        buildFrame(N, T, T, B);
    }
#endif

#if WITH_SPARKLE && WITH_QUALITY
    // Footprint axes of the quality modes (docs/quality.md): fine derivatives of the
    // sparkle-space position, taken here in uniform control flow.
    vec3 spPos = SPACE_WORLD != 0 ? v_rel : v_objPos;
    vec3 spDx = dFdxFine(spPos);
    vec3 spDy = dFdyFine(spPos);
#endif
#if WITH_GLINTS
    GlintPixel glints = glintSetup(v_objPos, safeNormalize(v_objFromWorldNormal * N, vec3(0.0, 0.0, 1.0)),
                                   v_objView, v_rel, dist, u_ortho != 0);
    vec3 glintSum = vec3(0.0);  // sum over lights of the glint radiance (before u_glColor)
#if HYBRID
    hybridSetView(glints, STRETCH == 0 ? 1.0 : (SPACE_WORLD != 0
        ? abs(dot(safeNormalize(v_rel, -V), N))
        : abs(dot(safeNormalize(v_objView, vec3(0.0)),
                  safeNormalize(v_objFromWorldNormal * N, vec3(0.0, 0.0, 1.0))))));
#endif
#endif
    vec3 color = surf.emissive;      // covered by the opacity
    vec3 specular = vec3(0.0);       // reflection: not covered (UsdPreviewSurface opacity)
    vec3 wardSum = vec3(0.0);  // sum over lights of s * E_light (eq 11)
    for (int i = SPHERE_BEGIN; i < SPHERE_BEGIN + N_SPHERE; ++i) {
        if (lightOutOfReach(i, v_rel)) continue;
        vec3 L, E;
        sphereLight(i, v_rel, L, E);
        ACCUMULATE_LIGHT(surf, MULTIGRID_POINT_TERM(N, T, B, V, L), GLINT_LIGHT_POINT)
    }
#if LIGHT_TILED
    // The sphere lights of this pixel's tile (light_tiles.glsl): a loop bounded per pixel,
    // which llvmpipe leaves once all lanes of a block are done.
    ivec3 tile = tileList();
    for (int k = tile.x; k < tile.x + tile.y; ++k) {
        vec3 L, E;
        if (!tileLeafLight(k, v_rel, L, E)) continue;
        ACCUMULATE_LIGHT(surf, MULTIGRID_POINT_TERM(N, T, B, V, L), GLINT_LIGHT_POINT)
    }
#endif
#if LIGHT_MERGED
    // Representatives of merged far lights (after the tile's leaves): the sphere loop's body
    // with the group's irradiance correction and a highlight widened by its spread.
    for (int k = tile.x + tile.y; k < tile.x + tile.y + tile.z; ++k) {
        vec3 L, E;
        float spread2;
        if (!tileMergedLight(k, v_rel, N, L, E, spread2)) continue;
        Surface lit = widenedLobes(surf, spread2);
        ACCUMULATE_LIGHT(lit, MULTIGRID_POINT_TERM(N, T, B, V, L), GLINT_LIGHT_POINT)
    }
#endif
#if COUNT_LIGHT_ITERATIONS
#if LIGHT_TILED
    atomicAdd(u_lightIterations, uint(N_SPHERE + N_RECT + N_DISK + tile.y + tile.z));
#else
    atomicAdd(u_lightIterations, uint(N_SPHERE + N_RECT + N_DISK));
#endif
#endif
    for (int i = DISTANT_BEGIN; i < DISTANT_BEGIN + N_DISTANT; ++i) {
        vec3 L, E;
        distantLight(i, L, E);
        ACCUMULATE_LIGHT(surf, MULTIGRID_POINT_TERM(N, T, B, V, L), GLINT_LIGHT_POINT)
    }
    for (int i = RECT_BEGIN; i < DISK_BEGIN + N_DISK; ++i) {  // rect and disk: same formula
        if (lightOutOfReach(i, v_rel)) continue;
        vec3 L, E;
        areaLight(i, v_rel, L, E);
        ACCUMULATE_LIGHT(surf, MULTIGRID_AREA_TERM(N, T, B, V, L), GLINT_LIGHT_AREA)
    }
    for (int i = DOME_BEGIN; i < DOME_BEGIN + N_DOME; ++i) {
        vec3 Le = domeRadiance(i);
#if WITH_ENV_MAP
        if (ENV_MAP != 0 && domeTextured(i)) {
            shadeEnvironment(surf, N, V, Le, color, specular);
#if WITH_SPARKLE
            // The sparkle's mirror-direction light sees the texture there, prefiltered at
            // the Ward lobe's roughness (a sun smaller than the lobe does not alias).
            if (SPARKLE != 0) Le *= envRadiance(reflect(-V, N), u_spEnvAlpha);
#endif
        } else {
            shadeDome(surf, N, V, Le, color, specular);
        }
#else
        shadeDome(surf, N, V, Le, color, specular);
#endif
#if WITH_SPARKLE
        // For the sparkle a dome is one light from the mirror direction with E = Le pi.
        vec3 L = reflect(-V, N);
        vec3 E = Le * PI;
        ACCUMULATE_SPARKLE(sparkleWard(N, T, B, V, L))
#endif
    }

    vec3 sparkle = vec3(0.0);
#if WITH_QUALITY && QUALITY_TERM_PROBE
    // Measurement only (sparkle_quality.glsl's spTermProbe): each term's bound, 0 where the
    // sparkle is not evaluated; termProbeF = u_spColor x lighting x peak x max tint x fade.
    SpTermProbe termProbe = SpTermProbe(vec3(0.0), 0.0, vec3(0.0),
                                        vec3[3](vec3(0.0), vec3(0.0), vec3(0.0)));
    vec3 termProbeF = vec3(0.0);
    float termProbeOn = 0.0;
#endif
#if WITH_SPARKLE
    // Early out: the sparkle radiance is at most wardSum * u_spBound; below u_spSkipBelow
    // (default 1e-6, absolute, scene-linear) I_total is not computed. UNLIT (wang2016's own
    // mode, Wang & Bowles 2016): the sparkle is u_spColor * I_total whatever the lights.
    vec3 lighting = UNLIT != 0 ? vec3(1.0) : wardSum;
    if (SPARKLE != 0 && maxComponent(lighting) * u_spBound >= u_spSkipBelow) {
        vec3 Ns;
        vec3 viewDir;
        if (SPACE_WORLD != 0) {
            Ns = N;
            viewDir = safeNormalize(v_rel, -V);
        } else {
            Ns = safeNormalize(v_objFromWorldNormal * N, vec3(0.0, 0.0, 1.0));
            viewDir = safeNormalize(v_objView, -Ns);
        }
#if WITH_QUALITY
        vec3 I = (QUALITY_FOOTPRINT != 0 || QUALITY_SMOOTHLOD != 0)
            ? sparkleIntensityQuality(v_objPos, viewDir, Ns, v_rel, dist, spDx, spDy)
            : sparkleIntensity(v_objPos, viewDir, Ns, v_rel, dist);
#else
        vec3 I = sparkleIntensity(v_objPos, viewDir, Ns, v_rel, dist);
#endif
        sparkle = u_spColor * I * lighting;
#if WITH_QUALITY && QUALITY_TERM_PROBE
        if (QUALITY_FOOTPRINT != 0) {
            termProbe = spTermProbe(v_objPos, viewDir, Ns, v_rel, dist, spDx, spDy);
            termProbeF = u_spColor * lighting * u_spPeak
                         * (COLOR_VARIATION != 0 ? 1.0 + u_spColorVariation : 1.0)
                         * (FADE != 0 ? exp2(-dist / u_spFadeDistance) : 1.0);
            termProbeOn = 2.0;  // a value no AOV alpha takes
        }
#endif
    }
#endif
#if WITH_GLINTS
    sparkle += u_glColor * glintSum;
#endif
    color += sparkle;

#if SPARKLE_ONLY
    // Over a MaterialX surface (render/mtlx_draw.py): added onto the beauty the MaterialX
    // program drew, so only the sparkle goes in (alpha stays that of the surface).
    o_beauty = vec4(sparkle * alpha, 0.0);
#else
    o_beauty = vec4(color * alpha + specular, alpha);  // premultiplied
#endif
#if LIGHT_DEFERRED
    o_gPosition = vec4(v_rel, float(u_deferredSlot + 1));
    o_gNormal = vec4(N, surf.alpha);
    o_gDiffuse = vec4(surf.diffuseAlbedo, surf.clearcoat);
    o_gF0 = vec4(surf.F0, surf.clearcoatAlpha);
#endif
#if WITH_AOVS
#if WITH_QUALITY && QUALITY_TERM_PROBE == 1
    o_sparkle = vec4(termProbeF, termProbeOn);
    o_normal = vec4(termProbe.alpha, termProbe.wUp);
    o_depth = vec4(termProbe.alphaUp, 0.0);
#elif WITH_QUALITY && QUALITY_TERM_PROBE == 2
    o_sparkle = vec4(termProbe.cell[0], termProbeOn);
    o_normal = vec4(termProbe.cell[1], 0.0);
    o_depth = vec4(termProbe.cell[2], 0.0);
#else
    o_sparkle = vec4(sparkle * alpha, alpha);
    o_normal = vec4(N * alpha, alpha);
    o_depth = vec4(dist * alpha, 0.0, 0.0, alpha);
#endif
#endif
}
