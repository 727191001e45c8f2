"""MaterialX networks in UsdShade form -> MaterialData.

A material whose `outputs:mtlx:surface` (or universal surface) is fed by a shader with
`info:id = "ND_..."` is a MaterialX network (UsdMtlx's form, also what
`usdsparkle.mtlx.compose` writes for referenced .mtlx files). The renderer draws it with GLSL
that MaterialXGenGlsl generates from the network (`MaterialData.mtlx_shader` names the shader
prim). The same material is also mapped onto UsdPreviewSurface inputs here, which is what the
reference backend and any draw without a MaterialX program use:

- `ND_UsdPreviewSurface_surfaceshader`: the same inputs, one to one;
- `standard_surface`, `open_pbr_surface`, `gltf_pbr`: base colour x weight -> diffuseColor,
  metalness -> metallic, specular roughness -> roughness, coat -> clearcoat, IOR, opacity,
  emission; a dielectric whose specular weight or colour is not the default goes through the
  specular workflow (specularColor = weight x colour x F0(IOR));
- image / tiledimage nodes feeding those inputs become TextureRefs (file, colour space,
  default, address modes, uv scale/offset/tiling, texcoord or geompropvalue UV set), with the
  constant factor of the mapped input folded into the texture's scale.
Unmapped nodes (math, channel, ...) keep the input at its value and leave a warning; the
MaterialX program draws them exactly.
"""
from __future__ import annotations

from pxr import Sdf, Usd, UsdShade

from .types import MaterialData, TextureRef

MTLX_CONTEXT = "mtlx"
UPS_NODEDEF = "ND_UsdPreviewSurface_surfaceshader"

# Per surface nodedef: UsdPreviewSurface input -> (weight input or None, value input).
_MAPS = {
    "ND_standard_surface_surfaceshader": {
        "diffuseColor": ("base", "base_color"), "metallic": (None, "metalness"),
        "roughness": (None, "specular_roughness"), "ior": (None, "specular_IOR"),
        "clearcoat": (None, "coat"), "clearcoatRoughness": (None, "coat_roughness"),
        "emissiveColor": ("emission", "emission_color"), "opacity": (None, "opacity"),
        "normal": (None, "normal"),
    },
    "ND_open_pbr_surface_surfaceshader": {
        "diffuseColor": ("base_weight", "base_color"), "metallic": (None, "base_metalness"),
        "roughness": (None, "specular_roughness"), "ior": (None, "specular_ior"),
        "clearcoat": (None, "coat_weight"), "clearcoatRoughness": (None, "coat_roughness"),
        "opacity": (None, "geometry_opacity"), "normal": (None, "geometry_normal"),
    },
    "ND_gltf_pbr_surfaceshader": {
        "diffuseColor": (None, "base_color"), "metallic": (None, "metallic"),
        "roughness": (None, "roughness"), "ior": (None, "ior"),
        "clearcoat": (None, "clearcoat"), "clearcoatRoughness": (None, "clearcoat_roughness"),
        "emissiveColor": ("emissive_strength", "emissive"), "opacity": (None, "alpha"),
        "normal": (None, "normal"),
    },
}
# Specular weight and colour of the dielectric lobe (specular workflow when not neutral).
_SPECULAR = {"ND_standard_surface_surfaceshader": ("specular", "specular_color", "specular_IOR"),
             "ND_open_pbr_surface_surfaceshader": ("specular_weight", "specular_color",
                                                   "specular_ior")}
_COLOR_SPACES_SRGB = ("srgb_texture", "srgb_rec709", "srgb_displayp3", "g22_rec709")
_ADDRESS = {"periodic": "repeat", "clamp": "clamp", "mirror": "mirror", "constant": "black"}
SUPPORTED_SURFACES = (UPS_NODEDEF, *_MAPS)


def shader_id(shader: UsdShade.Shader) -> str:
    return str(shader.GetShaderId() or "")


def mtlx_surface(material: UsdShade.Material) -> UsdShade.Shader | None:
    """The MaterialX surface shader of `material` (mtlx context first), or None."""
    shader, _, _ = material.ComputeSurfaceSource(MTLX_CONTEXT)
    if shader and shader_id(shader).startswith("ND_"):
        return shader
    return None


def producing_attribute(inp: UsdShade.Input) -> Usd.Attribute | None:
    """The attribute `inp` takes its value from, through interface connections (None: none)."""
    attrs = inp.GetValueProducingAttributes(False)
    return attrs[0] if attrs else None


def is_output(attr: Usd.Attribute) -> bool:
    """Whether `attr` is a shader's output (the input is wired to another node, not a value)."""
    return UsdShade.Utils.GetType(attr.GetName()) == UsdShade.AttributeType.Output


def input_value(shader: UsdShade.Shader, name: str, tc: Usd.TimeCode, default=None):
    """Value of `inputs:name` through interface connections; `default` when unauthored or
    connected to another node's output (the one reader of a node's value, UsdPreviewSurface
    and MaterialX alike)."""
    inp = shader.GetInput(name)
    attr = producing_attribute(inp) if inp else None
    if attr is None or is_output(attr):
        return default
    value = attr.Get(tc)
    return default if value is None else value


def nodedef_default(node_id: str, name: str):
    """The default of input `name` in the library nodedef `node_id` (None if it has none)."""
    from ..mtlx.library import node_def
    nd = node_def(node_id)
    port = nd.getActiveInput(name) if nd else None
    if not port or not port.hasValueString():
        return None
    return usd_value(port.getValue())


def usd_value(value):
    """A value read from USD or MaterialX as plain Python: text, bools and numbers as they are,
    vectors and colours (Gf.Vec3f, MaterialX Color3) as tuples of floats, anything else (an
    array of text, None) as given. The one converter of the UsdPreviewSurface and MaterialX
    readers and the validator."""
    if value is None or isinstance(value, (str, bool, int, float)):
        return value
    if hasattr(value, "asTuple"):  # MaterialX vectors and colours
        value = value.asTuple()
    try:
        return tuple(float(c) for c in value)
    except (TypeError, ValueError):
        return value


def set_image_sampler(ref: TextureRef, default, uaddressmode, vaddressmode) -> None:
    """A MaterialX image node's sampler state on its TextureRef: `default` (a number or a
    colour) as the RGBA fallback, the address modes as wrap modes (unset: periodic)."""
    if default is not None:
        d = [float(default)] * 3 if isinstance(default, (int, float)) else \
            [float(c) for c in default]
        ref.fallback = tuple((d + [0.0, 0.0, 0.0, 1.0][len(d):])[:4])
    ref.wrap_s = _ADDRESS.get(str(uaddressmode or "periodic"), "repeat")
    ref.wrap_t = _ADDRESS.get(str(vaddressmode or "periodic"), "repeat")


def _scale_value(value, factor: float):
    if isinstance(value, tuple):
        return tuple(c * factor for c in value)
    return value * factor


def _scalar(value) -> float:
    if isinstance(value, tuple):
        return sum(value) / len(value)
    return float(value)


class MtlxNetworkReader:
    """Maps one MaterialX surface network (UsdShade form) onto UsdPreviewSurface inputs."""

    def __init__(self, shader: UsdShade.Shader, tc: Usd.TimeCode, warnings: list[str],
                 uv_names: list[str]):
        self.shader = shader
        self.id = shader_id(shader)
        self.tc = tc
        self.warnings = warnings
        self.uv_names = uv_names

    # -- values --------------------------------------------------------------------------
    def value(self, name: str):
        """(constant value or None, TextureRef or None) of input `name` of the surface."""
        inp = self.shader.GetInput(name)
        attr = producing_attribute(inp) if inp else None
        if attr is not None and is_output(attr):
            return None, self._texture(UsdShade.Shader(attr.GetPrim()), attr, name)
        if attr is not None:
            value = attr.Get(self.tc)
            if value is not None:
                return usd_value(value), None
        return nodedef_default(self.id, name), None

    def _texture(self, node: UsdShade.Shader, output: Usd.Attribute, name: str):
        node_id = shader_id(node)
        category = node_id[3:].rsplit("_", 1)[0] if node_id.startswith("ND_") else node_id
        if category not in ("image", "tiledimage"):
            self.warnings.append(f"{self.shader.GetPath()}.inputs:{name} is fed by "
                                 f"{node.GetPath()} ({node_id}), which the UsdPreviewSurface "
                                 "mapping does not read; its default is used there")
            return None
        where = f"{node.GetPath()}.inputs:file"
        file_input = node.GetInput("file")
        file_attr = producing_attribute(file_input) if file_input else None
        asset = file_attr.Get(self.tc) if file_attr is not None else None
        if not isinstance(asset, Sdf.AssetPath) or not asset.path:
            self.warnings.append(f"{where}: no texture file; default used for {name}")
            return None
        resolved = asset.resolvedPath or asset.path
        space = file_attr.GetColorSpace() if hasattr(file_attr, "GetColorSpace") else ""
        space = str(space or file_attr.GetMetadata("colorSpace") or "")
        out_type = node_id.rsplit("_", 1)[-1]
        ref = TextureRef(file=resolved, output="r" if out_type == "float" else "rgb",
                         color_space="sRGB" if space in _COLOR_SPACES_SRGB else "raw")
        get = lambda key, default: self._node_value(node, key, default)  # noqa: E731
        set_image_sampler(ref, get("default", nodedef_default(node_id, "default")),
                          get("uaddressmode", "periodic"), get("vaddressmode", "periodic"))
        if category == "tiledimage":
            tiling = get("uvtiling", (1.0, 1.0))
            offset = get("uvoffset", (0.0, 0.0))
            ref.st_scale = (float(tiling[0]), float(tiling[1]))
            ref.st_translation = (-float(offset[0]) * tiling[0], -float(offset[1]) * tiling[1])
        else:
            scale = get("uv_scale", (1.0, 1.0))
            offset = get("uv_offset", (0.0, 0.0))
            ref.st_scale = (float(scale[0]), float(scale[1]))
            ref.st_translation = (float(offset[0]), float(offset[1]))
        ref.uv_set = self._uv_set(node)
        if ref.uv_set not in self.uv_names:
            self.uv_names.append(ref.uv_set)
        return ref

    def _node_value(self, node: UsdShade.Shader, name: str, default):
        return usd_value(input_value(node, name, self.tc, default))

    def _uv_set(self, image: UsdShade.Shader) -> str:
        """The primvar an image's texcoord reads: texcoord index 0 -> st (others stN),
        geompropvalue -> its geomprop; unconnected: the default UV set st."""
        inp = image.GetInput("texcoord")
        attr = producing_attribute(inp) if inp else None
        if attr is not None and is_output(attr):
            node = UsdShade.Shader(attr.GetPrim())
            node_id = shader_id(node)
            if node_id.startswith("ND_texcoord"):
                index = int(self._node_value(node, "index", 0) or 0)
                return "st" if index == 0 else f"st{index}"
            if node_id.startswith("ND_geompropvalue"):
                return str(self._node_value(node, "geomprop", "st") or "st")
        return "st"

    # -- mapping -------------------------------------------------------------------------
    def read_into(self, data: MaterialData) -> None:
        if self.id == UPS_NODEDEF:
            for name in list(data.inputs):
                value, tex = self.value(name)
                if tex is not None:
                    data.textures[name] = tex
                elif value is not None:
                    data.inputs[name] = value
            return
        mapping = _MAPS[self.id]
        for ups_name, (weight_name, value_name) in mapping.items():
            value, tex = self.value(value_name)
            weight = 1.0
            if weight_name is not None:
                w, wtex = self.value(weight_name)
                weight = 1.0 if w is None else _scalar(w)
                if wtex is not None:
                    self.warnings.append(f"{self.shader.GetPath()}.inputs:{weight_name}: a "
                                         "textured weight is not mapped; 1 is used")
                    weight = 1.0
            if tex is not None:
                if ups_name == "normal":
                    tex.scale, tex.bias = (2.0, 2.0, 2.0, 1.0), (-1.0, -1.0, -1.0, 0.0)
                    tex.color_space = "raw"
                else:
                    tex.scale = (weight, weight, weight, 1.0)
                if ups_name == "opacity":
                    tex.output = "r"
                data.textures[ups_name] = tex
            elif value is not None and ups_name != "normal":
                value = _scale_value(value, weight)
                data.inputs[ups_name] = _scalar(value) if ups_name == "opacity" else value
        self._coat_tint(data)
        self._specular(data)

    def _coat_tint(self, data: MaterialData) -> None:
        """standard_surface's coat colour tints the layers below it: fold it into the base
        colour (the brass of MaterialXTest is a white metal under a brass-coloured coat)."""
        if self.id != "ND_standard_surface_surfaceshader":
            return
        coat, _ = self.value("coat")
        if not coat:
            return
        tint, tex = self.value("coat_color")
        if tex is not None and "diffuseColor" not in data.textures:
            base = data.inputs.get("diffuseColor", (1.0, 1.0, 1.0))
            # A full coat tints by its colour; a partial one mixes towards white.
            f = _scalar(base) if isinstance(base, tuple) else float(base)
            tex.scale = (f * coat, f * coat, f * coat, 1.0)
            tex.bias = ((1.0 - coat) * f,) * 3 + (0.0,)
            data.textures["diffuseColor"] = tex
        elif tint is not None:
            base = data.inputs.get("diffuseColor", (1.0, 1.0, 1.0))
            data.inputs["diffuseColor"] = tuple(b * (1.0 - coat + coat * t)
                                                for b, t in zip(base, tint))

    def _specular(self, data: MaterialData) -> None:
        names = _SPECULAR.get(self.id)
        if names is None:
            return
        weight, _ = self.value(names[0])
        colour, _ = self.value(names[1])
        ior, _ = self.value(names[2])
        metallic = data.inputs.get("metallic", 0.0)
        if "metallic" in data.textures or float(metallic) > 0.0:
            return
        weight = 1.0 if weight is None else float(weight)
        colour = (1.0, 1.0, 1.0) if colour is None else tuple(colour)
        if weight == 1.0 and colour == (1.0, 1.0, 1.0):
            return
        ior = 1.5 if ior is None else float(ior)
        f0 = ((ior - 1.0) / (ior + 1.0)) ** 2
        data.inputs["useSpecularWorkflow"] = 1
        data.inputs["specularColor"] = tuple(weight * c * f0 for c in colour)


def read_mtlx_material(data: MaterialData, shader: UsdShade.Shader, tc: Usd.TimeCode,
                       warnings: list[str], uv_names: list[str]) -> bool:
    """Fill `data` (holding the UsdPreviewSurface fallbacks) from a MaterialX surface; False
    for a surface nodedef the mapping does not know (the caller falls back)."""
    node_id = shader_id(shader)
    if node_id not in SUPPORTED_SURFACES:
        return False
    MtlxNetworkReader(shader, tc, warnings, uv_names).read_into(data)
    return True
