"""A MaterialX document -> an in-memory Sdf layer in the form UsdMtlx gives it.

usd-core ships without UsdMtlx, so a layer that references `x.mtlx` fails to compose that arc.
This module writes what UsdMtlx would have contributed, into an anonymous layer (the user's
files are never touched):

    /MaterialX                              (the layer's default prim)
        Materials/<material>                Material, outputs:mtlx:surface -> its shader
            <shader node>                   Shader, info:id = the nodedef name (ND_...)
            <node>                          upstream nodes outside any nodegraph
            <nodegraph>                     NodeGraph with its nodes and outputs
            (variantSet <vs>)               a MaterialX variantset a look assigns: the
                                            variant's values over the surface shader's
        Shaders/<material>/<shader>         the values such variants override (referenced by
                                            the shader, so the variants are stronger)
        Collections                         CollectionAPI per <collection> and per
                                            materialassign geom list (geom_<k>), geometry
                                            paths under this prim (they map onto the prim
                                            that references the looks)
        Looks/<look>                        references Collections (and the look it
                                            inherits); Materials/<materialassign> reference
                                            the materials with their variant selections;
                                            collection (or direct) material bindings
    /ModelRoot                              variantSet LookVariant: one variant per look,
                                            referencing /MaterialX/Looks/<look>; no selection

Values keep their MaterialX types (color3 -> color3f, vector2 -> float2, filename -> asset
with the declared colorSpace as metadata). Filenames are resolved against the document's
folder and its `fileprefix`; where the prefixed file does not exist but the plain value does,
the plain value is kept (UsdMtlx ignores fileprefix and some assets are written for that).
An asset takes the looks with `references = @x.mtlx@</ModelRoot>` and picks one with its
LookVariant selection, as with UsdMtlx; geometry expressions (wildcards) are not mapped.
"""
from __future__ import annotations

import os
from pathlib import Path

import MaterialX as mx
from pxr import Gf, Sdf, Vt

ROOT = "MaterialX"

def _sequence(usd_type, cast=float):
    return lambda value: usd_type([cast(c) for c in value])


def _matrix(gf_type, n: int):
    """MaterialX's Matrix33/44 (indexed [row, column], not iterable) -> the Gf matrix."""
    return lambda m: gf_type(*[float(m[r, c]) for r in range(n) for c in range(n)])


# MaterialX type -> (USD value type, converter of the value MaterialX's Python binding gives).
_TYPES = {
    "float": (Sdf.ValueTypeNames.Float, float), "integer": (Sdf.ValueTypeNames.Int, int),
    "boolean": (Sdf.ValueTypeNames.Bool, bool), "string": (Sdf.ValueTypeNames.String, str),
    "filename": (Sdf.ValueTypeNames.Asset, str),
    "color3": (Sdf.ValueTypeNames.Color3f, _sequence(Gf.Vec3f)),
    "color4": (Sdf.ValueTypeNames.Color4f, _sequence(Gf.Vec4f)),
    "vector2": (Sdf.ValueTypeNames.Float2, _sequence(Gf.Vec2f)),
    "vector3": (Sdf.ValueTypeNames.Float3, _sequence(Gf.Vec3f)),
    "vector4": (Sdf.ValueTypeNames.Float4, _sequence(Gf.Vec4f)),
    "matrix33": (Sdf.ValueTypeNames.Matrix3d, _matrix(Gf.Matrix3d, 3)),
    "matrix44": (Sdf.ValueTypeNames.Matrix4d, _matrix(Gf.Matrix4d, 4)),
    "floatarray": (Sdf.ValueTypeNames.FloatArray, _sequence(Vt.FloatArray)),
    "integerarray": (Sdf.ValueTypeNames.IntArray, _sequence(Vt.IntArray, int)),
}
# Shader-typed ports (surfaceshader, BSDF, EDF, material, ...): tokens without a value.
_TOKEN = (Sdf.ValueTypeNames.Token, None)


def sdf_type(mx_type: str):
    return _TYPES.get(mx_type, _TOKEN)[0]


def usd_value(mx_type: str, value):
    """A MaterialX value (as MaterialX's Python binding gives it) -> a USD value."""
    convert = _TYPES.get(mx_type, _TOKEN)[1]
    return None if value is None or convert is None else convert(value)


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
    prefix = port.getActiveFilePrefix()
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
    def set_value(self, attr: Sdf.AttributeSpec, port: mx.ValueElement) -> None:
        """The port's value as the attribute's default: a filename resolved (module doc)."""
        mx_type = port.getType()
        if mx_type == "filename":
            attr.default = Sdf.AssetPath(resolve_filename(port, self.source))
        else:
            value = usd_value(mx_type, port.getValue())
            if value is not None:
                attr.default = value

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
            upstream = port.getParent().getParent().getNode(node_name)
            if upstream:
                target = self.write_node(upstream, scope, graph_path)
                attr.connectionPathList.Prepend(target.AppendProperty(
                    f"outputs:{out_name or self.output_name(upstream)}"))
                return
            self.warnings.append(f"{self.source}: {port.getNamePath()} names node "
                                 f"{node_name!r}, which the document does not define")
        if port.hasValueString():
            self.set_value(attr, port)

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
            attr = self.attribute(prim, f"outputs:mtlx:{context_output}",
                                  Sdf.ValueTypeNames.Token)
            attr.connectionPathList.Prepend(target.AppendProperty(
                f"outputs:{self.output_name(shader)}"))


LOOK_ROOT = "ModelRoot"      # UsdMtlx's external root: references = @x.mtlx@</ModelRoot>
LOOK_VARIANT_SET = "LookVariant"


def _geom_target(path_string: str, collections: Sdf.Path) -> Sdf.Path | None:
    """A MaterialX geom path (`/Geometry/body`) as UsdMtlx writes it: under the collections
    prim, so that it maps onto the referencing prim's namespace when composed."""
    if not Sdf.Path.IsValidPathString(path_string):
        return None
    path = Sdf.Path(path_string)
    if not path.IsAbsolutePath():
        return None
    return path.ReplacePrefix(Sdf.Path.absoluteRootPath, collections)


def _split(value: str) -> list[str]:
    return [part.strip() for part in value.split(",") if part.strip()]


class _LookWriter:
    """Looks, collections and variants of a document, as UsdMtlx maps them (module doc)."""

    def __init__(self, writer: "_Writer", doc: mx.Document):
        self.w, self.doc = writer, doc
        self.collections = Sdf.Path(f"/{ROOT}/Collections")
        self.named: dict[str, str] = {}      # MaterialX collection name -> USD instance name
        self.geom_sets: dict[str, str] = {}  # sorted geom list -> geom_<k> instance name
        self.binding_order: dict[str, list[str]] = {}  # look -> its binding properties

    def _apply_collection(self, name: str) -> Sdf.PrimSpec:
        prim = self.w.prim(self.collections)
        schemas = list(prim.GetInfo("apiSchemas").GetAddedOrExplicitItems()) \
            if prim.HasInfo("apiSchemas") else []
        token = f"CollectionAPI:{name}"
        if token not in schemas:
            op = Sdf.TokenListOp()
            op.prependedItems = schemas + [token]
            prim.SetInfo("apiSchemas", op)
        return prim

    def _targets(self, prim: Sdf.PrimSpec, rel_name: str, paths: list[str], where: str) -> None:
        rel = prim.relationships.get(rel_name) or Sdf.RelationshipSpec(prim, rel_name,
                                                                       custom=False)
        for p in paths:
            target = _geom_target(p, self.collections)
            if target is None:
                self.w.warnings.append(f"{self.w.source}: {where}: {p!r} is not an absolute "
                                       "path (geometry expressions are not mapped); ignored")
                continue
            rel.targetPathList.Append(target)

    def collection(self, col: mx.Collection, seen: set | None = None) -> str | None:
        name = col.getName()
        if name in self.named:
            return self.named[name]
        seen = set() if seen is None else seen
        if name in seen:
            self.w.warnings.append(f"{self.w.source}: collection {name!r} includes itself")
            return None
        seen.add(name)
        prim = self._apply_collection(name)
        self.named[name] = name
        prefix = col.getActiveGeomPrefix()
        includes = [prefix + p for p in _split(col.getIncludeGeom())]
        self._targets(prim, f"collection:{name}:includes", includes, f"collection {name}")
        excludes = [prefix + p for p in _split(col.getExcludeGeom())]
        if excludes:
            self._targets(prim, f"collection:{name}:excludes", excludes, f"collection {name}")
        for child_name in _split(col.getIncludeCollectionString()):
            child = self.doc.getCollection(child_name)
            child_instance = self.collection(child, seen) if child else None
            if child_instance:
                rel = prim.relationships.get(f"collection:{name}:includes")
                rel.targetPathList.Append(
                    self.collections.AppendProperty(f"collection:{child_instance}"))
        return name

    def geom_collection(self, assign: mx.MaterialAssign) -> str | None:
        """The collection instance of a materialassign: its `collection`, else one made from
        its `geom` (equal geom lists share one, `geom_<k>`), else None (a direct binding)."""
        col_name = assign.getCollectionString()
        if col_name:
            col = self.doc.getCollection(col_name)
            if col is None:
                self.w.warnings.append(f"{self.w.source}: {assign.getNamePath()}: unknown "
                                       f"collection {col_name!r}")
                return None
            return self.collection(col)
        geoms = sorted(set(_split(assign.getGeom())))
        if not geoms:
            return None
        key = ",".join(geoms)
        if key not in self.geom_sets:
            name = f"geom_{len(self.geom_sets)}"
            self.geom_sets[key] = name
            prim = self._apply_collection(name)
            prefix = assign.getActiveGeomPrefix()
            self._targets(prim, f"collection:{name}:includes", [prefix + g for g in geoms],
                          assign.getNamePath())
        return self.geom_sets[key]

    # -- MaterialX variants: values on the material's surface shader, per variant -----------
    def material_variant(self, material_name: str, variantset: str, variant: str) -> bool:
        vs = self.doc.getVariantSet(variantset)
        v = vs.getVariant(variant) if vs else None
        material = self.doc.getNode(material_name)
        if v is None or material is None:
            self.w.warnings.append(f"{self.w.source}: variant {variantset}/{variant} of "
                                   f"material {material_name!r} is not defined; ignored")
            return False
        path = Sdf.Path(f"/{ROOT}/Materials/{material_name}")
        spec = self.w.layer.GetPrimAtPath(path)
        shaders = [p.getConnectedNode() for p in material.getInputs() if p.getConnectedNode()]
        if spec is None or not shaders:
            return False
        if variantset not in spec.variantSets:
            Sdf.VariantSetSpec(spec, variantset)
        if variantset not in spec.variantSetNameList.prependedItems:
            spec.variantSetNameList.Prepend(variantset)
        vset = spec.variantSets[variantset]
        if variant in vset.variants:
            return True
        vspec = Sdf.VariantSpec(vset, variant)
        shader_name = shaders[0].getName()
        shader = Sdf.PrimSpec(vspec.primSpec, shader_name, Sdf.SpecifierOver)
        for port in v.getInputs():
            self._weaken(path.AppendChild(shader_name), f"inputs:{port.getName()}")
            self.w.set_value(Sdf.AttributeSpec(shader, f"inputs:{port.getName()}",
                                               sdf_type(port.getType())), port)
        return True

    def _weaken(self, shader_path: Sdf.Path, name: str) -> None:
        """Move the shader's own value of `name` onto a prim it references
        (/MaterialX/Shaders/<material>/<shader>), so the material's variants, which are
        stronger than its references but weaker than its local opinions, can override it
        (UsdMtlx keeps node values on referenced prims for the same reason)."""
        spec = self.w.layer.GetPrimAtPath(shader_path)
        attr = spec.attributes.get(name) if spec is not None else None
        if attr is None or not attr.HasDefaultValue():
            return
        material = shader_path.GetParentPath()
        base_path = Sdf.Path(f"/{ROOT}/Shaders").AppendChild(material.name).AppendChild(
            shader_path.name)
        base = self.w.prim(base_path)
        if not any(r.primPath == base_path
                   for r in spec.referenceList.GetAddedOrExplicitItems()):
            spec.referenceList.Prepend(Sdf.Reference(primPath=base_path))
        moved = Sdf.AttributeSpec(base, name, attr.typeName)
        moved.default = attr.default
        if attr.HasInfo("colorSpace"):
            moved.SetInfo("colorSpace", attr.GetInfo("colorSpace"))
        attr.ClearDefaultValue()

    def variant_selections(self, look: mx.Look, assign: mx.MaterialAssign) -> dict[str, str]:
        """The assign's variantassigns over its look's (and the looks it inherits): the
        strongest opinion per variant set wins, the last one within an element."""
        out: dict[str, str] = {}
        for element in [assign] + self._inheritance(look):
            mine = {va.getAttribute("variantset"): va.getAttribute("variant")
                    for va in element.getChildren() if va.getCategory() == "variantassign"}
            for vs_name, v_name in mine.items():
                out.setdefault(vs_name, v_name)
        return out

    # -- looks ---------------------------------------------------------------------------
    def write(self) -> None:
        looks = self.doc.getLooks()
        if not looks:
            return
        for col in self.doc.getCollections():
            self.collection(col)
        looks_path = Sdf.Path(f"/{ROOT}/Looks")
        self.w.prim(looks_path, "Scope")
        root = self.w.prim(Sdf.Path(f"/{LOOK_ROOT}"))
        vset = Sdf.VariantSetSpec(root, LOOK_VARIANT_SET)
        root.variantSetNameList.Prepend(LOOK_VARIANT_SET)
        done: set[str] = set()
        for look in looks:
            for member in reversed(self._inheritance(look)):
                if member.getName() in done:
                    continue
                done.add(member.getName())
                self.look(member, looks_path)
                variant = Sdf.VariantSpec(vset, member.getName())
                variant.primSpec.referenceList.Prepend(
                    Sdf.Reference(primPath=looks_path.AppendChild(member.getName())))

    def _inheritance(self, look) -> list:
        """The look and the looks it inherits from, most derived first (a cycle stops)."""
        chain, names = [], set()
        while look is not None and look.getName() not in names:
            chain.append(look)
            names.add(look.getName())
            parent = look.getInheritString()
            look = self.doc.getLook(parent) if parent else None
        return chain

    def look(self, look: mx.Look, looks_path: Sdf.Path) -> None:
        path = looks_path.AppendChild(look.getName())
        prim = self.w.prim(path)
        parent = look.getInheritString()
        if parent and self.doc.getLook(parent):
            prim.referenceList.Prepend(Sdf.Reference(primPath=looks_path.AppendChild(parent)))
        assigns = look.getMaterialAssigns()
        instances = {a.getName(): self.geom_collection(a) for a in assigns}
        if self.w.layer.GetPrimAtPath(self.collections) is not None:
            prim.referenceList.Append(Sdf.Reference(primPath=self.collections))
        materials = self.w.prim(path.AppendChild("Materials"))
        schemas = Sdf.TokenListOp()
        schemas.prependedItems = ["MaterialBindingAPI"]
        prim.SetInfo("apiSchemas", schemas)
        order: list[str] = []
        for assign in assigns:
            material_name = assign.getMaterial()
            source = Sdf.Path(f"/{ROOT}/Materials/{material_name}")
            if self.w.layer.GetPrimAtPath(source) is None:
                self.w.warnings.append(f"{self.w.source}: {assign.getNamePath()}: unknown "
                                       f"material {material_name!r}")
                continue
            name = assign.getName()
            bound = materials.path.AppendChild(name)
            spec = Sdf.PrimSpec(materials, name, Sdf.SpecifierDef, "Material")
            spec.referenceList.Prepend(Sdf.Reference(primPath=source))
            for vs_name, v_name in self.variant_selections(look, assign).items():
                if self.material_variant(material_name, vs_name, v_name):
                    spec.variantSelections[vs_name] = v_name
            instance = instances.get(name)
            if instance:
                rel = Sdf.RelationshipSpec(prim, f"material:binding:collection:{name}",
                                           custom=False)
                rel.targetPathList.explicitItems = [
                    path.AppendProperty(f"collection:{instance}"), bound]
            else:
                rel = prim.relationships.get("material:binding") or Sdf.RelationshipSpec(
                    prim, "material:binding", custom=False)
                rel.targetPathList.explicitItems = [bound]
            order.append(rel.name)
        # The look's own bindings are the strongest, in assignment order, then the inherited
        # look's (USD resolves a prim in several bound collections by property order).
        inherited = self.binding_order.get(parent, []) if parent else []
        self.binding_order[look.getName()] = list(dict.fromkeys(order + inherited))
        if self.binding_order[look.getName()]:
            prim.SetInfo("propertyOrder", self.binding_order[look.getName()])


def document_to_layer(doc: mx.Document, source: str) -> tuple[Sdf.Layer, list[str]]:
    """An anonymous layer holding `doc` in UsdMtlx form (see the module doc), and warnings."""
    layer = Sdf.Layer.CreateAnonymous(Path(source).name + ".usda")
    writer = _Writer(doc, source, layer)
    writer.prim(Sdf.Path(f"/{ROOT}"), "Scope")
    layer.defaultPrim = ROOT
    materials = Sdf.Path(f"/{ROOT}/Materials")
    writer.prim(materials, "Scope")
    for material in doc.getMaterialNodes():
        writer.write_material(material, materials)
    if not doc.getMaterialNodes():
        writer.warnings.append(f"{source}: no material in the document")
    _LookWriter(writer, doc).write()
    return layer, writer.warnings
