"""A MaterialX network in UsdShade form -> a canonical MaterialX document (plain text).

The loader calls `network_document(surface_shader, time)` for each MaterialX material; the
result is what `MaterialData.mtlx` carries to the renderer, which generates GLSL from it
(`usdsparkle.mtlx.glsl`). Canonical means: nodes are named `n0, n1, ...` in the order a
depth-first walk from the surface shader meets them (inputs in name order), and image files are
left out of the document (each becomes a sampler the renderer binds; `textures` maps the
sampler to its file). So two materials with the same network give the same text, hence the same
hash and one shared program, whatever their prim names or texture files.

Node values are part of the document: the generator inlines them (MaterialX's reduced shader
interface), so the driver drops what a material does not use (a coat of weight 0, a texture
feeding it), as the renderer's own variants do.
"""
from __future__ import annotations

import MaterialX as mx
import numpy as np
from pxr import Sdf, Usd, UsdShade

from ..scene.mtlx_materials import is_output, producing_attribute, set_image_sampler
from ..scene.types import MtlxNetwork, TextureRef
from .library import new_document, node_def

MATERIAL_NODE = "usdsparkle_material"  # ("material" is a name the data library resolves first)


class MtlxNetworkError(ValueError):
    """A network the generator cannot take (an unknown nodedef, a bad connection)."""


def _value_string(mx_type: str, value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(int(value)) if mx_type == "integer" else repr(float(value))
    if isinstance(value, str):
        return value
    try:  # vectors, colours, arrays, and matrices (Gf iterates those by row) row-major
        return ", ".join(repr(float(c)) for c in np.ravel(value))
    except (TypeError, ValueError):
        return str(value)


class _Builder:
    def __init__(self, tc: Usd.TimeCode):
        self.tc = tc
        self.doc = new_document()
        self.names: dict[str, mx.Node] = {}
        self.textures: dict[str, TextureRef] = {}

    def node(self, shader: UsdShade.Shader) -> mx.Node:
        key = str(shader.GetPath())
        found = self.names.get(key)
        if found is not None:
            return found
        node_id = str(shader.GetShaderId() or "")
        nd = node_def(node_id)
        if nd is None:
            raise MtlxNetworkError(f"{shader.GetPath()}: unknown MaterialX nodedef "
                                   f"{node_id or '(no info:id)'}")
        name = f"n{len(self.names)}"
        node = self.doc.addNode(nd.getNodeString(), name, nd.getType())
        node.setNodeDefString(nd.getName())
        self.names[key] = node
        for inp in sorted(shader.GetInputs(), key=lambda i: i.GetBaseName()):
            self.input(node, nd, shader, inp)
        return node

    def input(self, node: mx.Node, nd, shader: UsdShade.Shader, inp: UsdShade.Input) -> None:
        base = inp.GetBaseName()
        port = nd.getActiveInput(base)
        if not port:
            raise MtlxNetworkError(f"{shader.GetPath()}.inputs:{base}: no input {base!r} on "
                                   f"{nd.getName()}")
        attr = producing_attribute(inp)
        if attr is None:
            return
        mx_type = port.getType()
        if is_output(attr):
            upstream_prim = attr.GetPrim()
            upstream = self.node(UsdShade.Shader(upstream_prim))
            target = node.addInput(base, mx_type)
            target.setConnectedNode(upstream)
            out_name = UsdShade.Utils.GetBaseNameAndType(attr.GetName())[0]
            up_nd = upstream.getNodeDef()
            if up_nd and len(up_nd.getActiveOutputs()) > 1:
                target.setOutputString(out_name)
            return
        value = attr.Get(self.tc)
        if value is None:
            return
        target = node.addInput(base, mx_type)
        space = attr.GetMetadata("colorSpace")
        if space:
            target.setColorSpace(str(space))
        if mx_type == "filename":
            # The file is a sampler binding, not part of the program: keep it aside.
            path = value.resolvedPath or value.path if isinstance(value, Sdf.AssetPath) else str(value)
            self.textures[f"{node.getName()}_{base}"] = TextureRef(
                file=path, color_space="raw", fallback=(0.0, 0.0, 0.0, 1.0))
            target.setValueString("")
            return
        target.setValueString(_value_string(mx_type, value))

    def finish_textures(self) -> None:
        """Address modes and defaults of the image nodes, onto their TextureRefs (the sampler
        state the host sets; the colour space conversion is in the generated code)."""
        for sampler, ref in self.textures.items():
            node = self.doc.getNode(sampler.rsplit("_", 1)[0])
            nd = node.getNodeDef() if node else None
            if not node or not nd:
                continue

            def value(name, node=node, nd=nd):
                port = node.getInput(name) or nd.getActiveInput(name)
                return port.getValue() if port and port.hasValueString() else None

            set_image_sampler(ref, value("default"), value("uaddressmode"),
                              value("vaddressmode"))


def network_document(shader: UsdShade.Shader, tc: Usd.TimeCode) -> MtlxNetwork:
    """The canonical MaterialX document of the network feeding `shader` (a surface shader).
    Raises MtlxNetworkError for nodes the library does not define."""
    builder = _Builder(tc)
    surface = builder.node(shader)
    material = builder.doc.addNode("surfacematerial", MATERIAL_NODE, "material")
    material.addInput("surfaceshader", "surfaceshader").setConnectedNode(surface)
    builder.finish_textures()
    ok, message = builder.doc.validate()
    if not ok:
        raise MtlxNetworkError(f"{shader.GetPath()}: invalid MaterialX network: "
                               f"{message.strip().splitlines()[0] if message.strip() else '?'}")
    options = mx.XmlWriteOptions()
    options.writeXIncludeEnable = False
    text = mx.writeToXmlString(builder.doc, options)
    return MtlxNetwork(document=text, surface_nodedef=str(shader.GetShaderId()),
                       textures=builder.textures)
