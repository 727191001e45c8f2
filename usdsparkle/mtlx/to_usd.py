"""A MaterialX document -> an in-memory Sdf layer in the form UsdMtlx gives it.

usd-core ships without UsdMtlx, so a layer that references `x.mtlx` fails to compose that arc.
This module writes what UsdMtlx would have contributed, into an anonymous layer (the user's
files are never touched):

    /MaterialX                              (the layer's default prim)
        Materials/<material>                Material, outputs:mtlx:surface -> its shader
            <shader node>                   Shader, info:id = the nodedef name (ND_...)
            <node>                          upstream nodes outside any nodegraph
            <nodegraph>                     NodeGraph with its nodes and outputs

Values keep their MaterialX types (color3 -> color3f, vector2 -> float2, filename -> asset
with the declared colorSpace as metadata). Filenames are resolved against the document's
folder and its `fileprefix`; where the prefixed file does not exist but the plain value does,
the plain value is kept (UsdMtlx ignores fileprefix and some assets are written for that).
Not mapped yet: looks with materialassigns and MaterialX variantsets (docs/materialx.md).
"""
from __future__ import annotations

import os
from pathlib import Path

import MaterialX as mx
from pxr import Gf, Sdf, Vt

ROOT = "MaterialX"

_SDF_TYPES = {
    "float": Sdf.ValueTypeNames.Float, "integer": Sdf.ValueTypeNames.Int,
    "boolean": Sdf.ValueTypeNames.Bool, "string": Sdf.ValueTypeNames.String,
    "filename": Sdf.ValueTypeNames.Asset, "color3": Sdf.ValueTypeNames.Color3f,
    "color4": Sdf.ValueTypeNames.Color4f, "vector2": Sdf.ValueTypeNames.Float2,
    "vector3": Sdf.ValueTypeNames.Float3, "vector4": Sdf.ValueTypeNames.Float4,
    "matrix33": Sdf.ValueTypeNames.Matrix3d, "matrix44": Sdf.ValueTypeNames.Matrix4d,
    "floatarray": Sdf.ValueTypeNames.FloatArray, "integerarray": Sdf.ValueTypeNames.IntArray,
}
_TOKEN = Sdf.ValueTypeNames.Token  # shader-typed ports: surfaceshader, BSDF, EDF, material...


def sdf_type(mx_type: str):
    return _SDF_TYPES.get(mx_type, _TOKEN)


def usd_value(mx_type: str, value):
    """A MaterialX value (as MaterialX's Python binding gives it) -> a USD value."""
    if value is None:
        return None
    if mx_type == "float":
        return float(value)
    if mx_type == "integer":
        return int(value)
    if mx_type == "boolean":
        return bool(value)
    if mx_type in ("string", "filename"):
        return str(value)
    if mx_type in ("color3", "vector3"):
        return Gf.Vec3f(*[float(c) for c in value])
    if mx_type in ("color4", "vector4"):
        return Gf.Vec4f(*[float(c) for c in value])
    if mx_type == "vector2":
        return Gf.Vec2f(*[float(c) for c in value])
    if mx_type == "matrix33":
        return Gf.Matrix3d(*[float(c) for c in value.asTuple()]) if hasattr(value, "asTuple") \
            else Gf.Matrix3d(*value)
    if mx_type == "matrix44":
        return Gf.Matrix4d(*[float(c) for c in value.asTuple()]) if hasattr(value, "asTuple") \
            else Gf.Matrix4d(*value)
    if mx_type == "floatarray":
        return Vt.FloatArray([float(c) for c in value])
    if mx_type == "integerarray":
        return Vt.IntArray([int(c) for c in value])
    return None


def nodedef_name(node: mx.Node) -> str:
    """The nodedef id of a node: its library nodedef, else the conventional ND_<category>_<type>
    (an unknown nodedef; `usdsparkle validate` reports it)."""
    nd = node.getNodeDef()
    if nd:
        return nd.getName()
    return f"ND_{node.getCategory()}_{node.getType()}"


def resolve_filename(port: mx.ValueElement, source: str) -> str:
    """The absolute path a filename input names: relative to the document `source`'s folder,
    with the active fileprefix, or without it where only the plain value exists (module doc)."""
    value = port.getValueString()
    if not value:
        return ""
    folder = Path(source).resolve().parent
    prefix = port.getActiveFilePrefix() if hasattr(port, "getActiveFilePrefix") else ""
    candidates = [prefix + value, value] if prefix else [value]
    for candidate in candidates:
        full = candidate if os.path.isabs(candidate) else str(folder / candidate)
        if os.path.exists(full):
            return os.path.normpath(full)
    first = candidates[0]
    return os.path.normpath(first if os.path.isabs(first) else str(folder / first))


class _Writer:
    def __init__(self, doc: mx.Document, source: str, layer: Sdf.Layer):
        self.doc, self.source, self.layer = doc, source, layer
        self.warnings: list[str] = []

    # -- prims ---------------------------------------------------------------------------
    def prim(self, path: Sdf.Path, type_name: str = "", specifier=Sdf.SpecifierDef) -> Sdf.PrimSpec:
        spec = self.layer.GetPrimAtPath(path)
        if spec is None:
            parent = self.prim(path.GetParentPath()) if path.GetParentPath() != Sdf.Path.absoluteRootPath \
                else self.layer.pseudoRoot
            spec = Sdf.PrimSpec(parent, path.name, specifier, type_name)
        elif type_name and not spec.typeName:
            spec.typeName = type_name
        return spec

    def attribute(self, prim: Sdf.PrimSpec, name: str, value_type) -> Sdf.AttributeSpec:
        found = prim.attributes.get(name)
        return found if found is not None else Sdf.AttributeSpec(prim, name, value_type)

    # -- values --------------------------------------------------------------------------
    def filename(self, port: mx.ValueElement) -> str:
        return resolve_filename(port, self.source)

    def write_input(self, prim: Sdf.PrimSpec, port: mx.Input, scope: Sdf.Path,
                    graph_path: Sdf.Path | None) -> None:
        """One node input: a value, or a connection to a node / nodegraph output / interface."""
        mx_type = port.getType()
        attr = self.attribute(prim, f"inputs:{port.getName()}", sdf_type(mx_type))
        if port.hasColorSpace():
            attr.SetInfo("colorSpace", port.getColorSpace())
        elif mx_type == "filename" and port.getActiveColorSpace():
            attr.SetInfo("colorSpace", port.getActiveColorSpace())
        interface = port.getInterfaceName()
        if interface and graph_path is not None:
            attr.connectionPathList.Prepend(graph_path.AppendProperty(f"inputs:{interface}"))
            return
        graph_name = port.getNodeGraphString()
        node_name = port.getNodeName()
        out_name = port.getOutputString()
        if graph_name:
            graph = self.doc.getNodeGraph(graph_name)
            if graph:
                target = self.write_graph(graph, scope)
                output = out_name or (graph.getOutputs()[0].getName() if graph.getOutputs() else "out")
                attr.connectionPathList.Prepend(target.AppendProperty(f"outputs:{output}"))
                return
            self.warnings.append(f"{self.source}: {port.getNamePath()} names nodegraph "
                                 f"{graph_name!r}, which the document does not define")
        if node_name:
            parent = port.getParent().getParent()
            upstream = parent.getNode(node_name) if hasattr(parent, "getNode") else None
            if upstream:
                target = self.write_node(upstream, scope, graph_path)
                attr.connectionPathList.Prepend(target.AppendProperty(
                    f"outputs:{out_name or self.output_name(upstream)}"))
                return
            self.warnings.append(f"{self.source}: {port.getNamePath()} names node "
                                 f"{node_name!r}, which the document does not define")
        if port.hasValueString():
            if mx_type == "filename":
                attr.default = Sdf.AssetPath(self.filename(port))
            else:
                value = usd_value(mx_type, port.getValue())
                if value is not None:
                    attr.default = value

    @staticmethod
    def output_name(node: mx.Node) -> str:
        nd = node.getNodeDef()
        outputs = nd.getActiveOutputs() if nd else []
        return outputs[0].getName() if len(outputs) == 1 else "out"

    def write_node(self, node: mx.Node, scope: Sdf.Path, graph_path: Sdf.Path | None) -> Sdf.Path:
        """A node as a Shader prim under `scope` (written once)."""
        path = scope.AppendChild(node.getName())
        if self.layer.GetPrimAtPath(path) is not None:
            return path
        prim = self.prim(path, "Shader")
        info = Sdf.AttributeSpec(prim, "info:id", Sdf.ValueTypeNames.Token, Sdf.VariabilityUniform)
        info.default = nodedef_name(node)
        nd = node.getNodeDef()
        outputs = nd.getActiveOutputs() if nd else []
        for out in outputs or [None]:
            name, mx_type = (out.getName(), out.getType()) if out else ("out", node.getType())
            self.attribute(prim, f"outputs:{name}", sdf_type(mx_type))
        for port in node.getInputs():
            self.write_input(prim, port, scope, graph_path)
        return path

    def write_graph(self, graph: mx.NodeGraph, scope: Sdf.Path) -> Sdf.Path:
        """A nodegraph as a NodeGraph prim under `scope`, its nodes inside it."""
        path = scope.AppendChild(graph.getName())
        if self.layer.GetPrimAtPath(path) is not None:
            return path
        prim = self.prim(path, "NodeGraph")
        for port in graph.getInputs():
            self.write_input(prim, port, scope, None)
        for out in graph.getOutputs():
            attr = self.attribute(prim, f"outputs:{out.getName()}", sdf_type(out.getType()))
            node_name = out.getNodeName()
            inner = graph.getNode(node_name) if node_name else None
            if inner:
                target = self.write_node(inner, path, path)
                attr.connectionPathList.Prepend(target.AppendProperty(
                    f"outputs:{out.getOutputString() or self.output_name(inner)}"))
        return path

    def write_material(self, material: mx.Node, materials: Sdf.Path) -> None:
        path = materials.AppendChild(material.getName())
        prim = self.prim(path, "Material")
        for port in material.getInputs():
            shader = port.getConnectedNode()
            if not shader:
                continue
            target = self.write_node(shader, path, None)
            context_output = {"surfaceshader": "surface", "displacementshader": "displacement",
                              "volumeshader": "volume"}.get(port.getType(), port.getName())
            attr = self.attribute(prim, f"outputs:mtlx:{context_output}", _TOKEN)
            attr.connectionPathList.Prepend(target.AppendProperty(
                f"outputs:{self.output_name(shader)}"))


def document_to_layer(doc: mx.Document, source: str) -> tuple[Sdf.Layer, list[str]]:
    """An anonymous layer holding `doc` in UsdMtlx form (see the module doc), and warnings."""
    layer = Sdf.Layer.CreateAnonymous(Path(source).name + ".usda")
    writer = _Writer(doc, source, layer)
    root = writer.prim(Sdf.Path(f"/{ROOT}"), "Scope")
    layer.defaultPrim = ROOT
    materials = Sdf.Path(f"/{ROOT}/Materials")
    writer.prim(materials, "Scope")
    for material in doc.getMaterialNodes():
        writer.write_material(material, materials)
    if not doc.getMaterialNodes():
        writer.warnings.append(f"{source}: no material in the document")
    del root
    return layer, writer.warnings
