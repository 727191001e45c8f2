"""GLSL for MaterialX networks through MaterialXGenGlsl, lit by the renderer's own lights.

`generate_surface(network)` returns the pixel stage MaterialX's GLSL generator writes for a
canonical network (`from_usd.MtlxNetwork`), cached per network hash: identical networks share
one generated source (and, in the renderer, one program).

Choices, and why:
- Reduced shader interface: node values are literals in the code, so the driver removes what a
  material does not use (the project's rule: nothing compiled that the scene does not need).
- Lights: MaterialX's light loop calls one function per bound light type. The standard light
  nodedefs are bound with the project's implementations (`shaders/mtlx/*_light.glsl`), so a
  MaterialX surface receives exactly the irradiance the UsdPreviewSurface path computes
  (lights.glsl); LightData keeps the standard field names, whose meaning is documented there.
- Environment: the prefiltered method (one radiance lookup per lobe, as Storm and MaterialXView
  do); the renderer binds the dome light's maps (a constant for an untextured dome, black
  without a dome).
- Colour: the default colour management system converts each image from its declared colour
  space to lin_rec709 in the shader, so textures are uploaded raw.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import MaterialX as mx
from MaterialX import PyMaterialXGenGlsl as mx_glsl
from MaterialX import PyMaterialXGenShader as mx_gen

from ..resources import shaders_dir
from .from_usd import MATERIAL_NODE, MtlxNetwork, MtlxNetworkError
from .library import search_path, standard_library

MAX_MTLX_LIGHTS = 16
# Light type ids of the generated light loop, and the project implementation of each.
LIGHT_TYPES = {"sphere": 1, "distant": 2, "area": 3}
_LIGHT_IMPLEMENTATIONS = {
    "sphere": ("ND_point_light", "IM_point_light_genglsl", "mtlx/sphere_light.glsl",
               "usdsparkle_sphere_light"),
    "distant": ("ND_directional_light", "IM_directional_light_genglsl",
                "mtlx/distant_light.glsl", "usdsparkle_distant_light"),
    "area": ("ND_spot_light", "IM_spot_light_genglsl", "mtlx/area_light.glsl",
             "usdsparkle_area_light"),
}
# MaterialX vertex data members -> GLSL types (the ones mtlx.vert.glsl can write).
VERTEX_MEMBERS = {"positionWorld": "vec3", "normalWorld": "vec3", "tangentWorld": "vec3",
                  "bitangentWorld": "vec3", "texcoord_0": "vec2", "geomprop_st": "vec2",
                  "positionObject": "vec3", "normalObject": "vec3", "tangentObject": "vec3"}
_GLSL_TYPES = {"vector2": "vec2", "vector3": "vec3", "vector4": "vec4", "color3": "vec3",
               "color4": "vec4", "float": "float", "integer": "int"}


@dataclass(frozen=True)
class GeneratedSurface:
    """The generated pixel stage of one network and what the vertex stage must provide."""

    digest: str
    pixel: str
    vertex_members: tuple[tuple[str, str], ...]   # (GLSL type, name) in the block's order
    samplers: tuple[str, ...]                      # texture uniforms the renderer binds

    def vertex_defines(self) -> dict[str, object]:
        """The #defines of shaders/mtlx/mtlx.vert.glsl for this surface."""
        d: dict[str, object] = {"MX_VERTEX_MEMBERS": " ".join(f"{t} {n};"
                                                               for t, n in self.vertex_members)}
        names = {n for _, n in self.vertex_members}
        for member in VERTEX_MEMBERS:
            d[f"MX_{member.upper()}"] = int(member in names)
        return d


@functools.lru_cache(maxsize=1)
def _generator():
    """(generator, context, library) set up once per process (see the module doc)."""
    lib = mx.createDocument()
    lib.copyContentFrom(standard_library())
    folder = shaders_dir()
    for nodedef, impl_name, file, function in _LIGHT_IMPLEMENTATIONS.values():
        impl = lib.getImplementation(impl_name)
        impl.setFile(str(folder / file))
        impl.setFunction(function)
    gen = mx_glsl.GlslShaderGenerator.create()
    cms = mx_gen.DefaultColorManagementSystem.create(gen.getTarget())
    cms.loadLibrary(lib)
    gen.setColorManagementSystem(cms)
    context = mx_gen.GenContext(gen)
    context.registerSourceCodeSearchPath(search_path())
    context.registerSourceCodeSearchPath(mx.FilePath(str(folder)))
    options = context.getOptions()
    options.shaderInterfaceType = mx_gen.ShaderInterfaceType.SHADER_INTERFACE_REDUCED
    options.hwSpecularEnvironmentMethod = mx_gen.HwSpecularEnvironmentMethod.SPECULAR_ENVIRONMENT_PREFILTER
    options.hwMaxActiveLightSources = MAX_MTLX_LIGHTS
    options.hwShadowMap = False
    options.hwTransparency = False
    options.targetColorSpaceOverride = "lin_rec709"
    options.fileTextureVerticalFlip = False   # textures are uploaded bottom row first
    for kind, (nodedef, *_rest) in _LIGHT_IMPLEMENTATIONS.items():
        mx_gen.HwShaderGenerator.bindLightShader(lib.getNodeDef(nodedef), LIGHT_TYPES[kind],
                                                 context)
    return gen, context, lib


@functools.lru_cache(maxsize=256)
def _generate(document: str, digest: str) -> GeneratedSurface:
    gen, context, lib = _generator()
    doc = mx.createDocument()
    mx.readFromXmlString(doc, document)
    doc.setDataLibrary(lib)
    material = doc.getNode(MATERIAL_NODE)
    if not material:
        raise MtlxNetworkError("the network has no material node")
    try:
        shader = gen.generate(f"M_{digest[:12]}", material, context)
    except Exception as exc:  # MaterialX raises a plain Exception for generation failures
        raise MtlxNetworkError(f"MaterialXGenGlsl failed: {exc}") from None
    stage = shader.getStage(mx_gen.PIXEL_STAGE)
    block = stage.getInputBlock(mx_gen.HW_VERTEX_DATA)
    members = []
    for i in range(block.size()):
        port = block[i]
        name = port.getVariable()
        glsl_type = _GLSL_TYPES.get(port.getType().getName())
        if name not in VERTEX_MEMBERS or glsl_type is None:
            raise MtlxNetworkError(f"the network needs vertex data {name!r}, which the "
                                   "renderer does not provide")
        members.append((glsl_type, name))
    uniforms = stage.getUniformBlock(mx_gen.HW_PUBLIC_UNIFORMS)
    samplers = tuple(uniforms[i].getVariable() for i in range(uniforms.size())
                     if uniforms[i].getType().getName() == "filename")
    return GeneratedSurface(digest=digest, pixel=shader.getSourceCode(mx_gen.PIXEL_STAGE),
                            vertex_members=tuple(members), samplers=samplers)


def generate_surface(network: MtlxNetwork) -> GeneratedSurface:
    """The generated pixel stage of `network` (cached by its hash). Raises
    MtlxNetworkError when MaterialXGenGlsl cannot generate it."""
    return _generate(network.document, network.digest)
