"""MaterialX rules: every MaterialX network on the stage can be drawn as authored.

- each .mtlx file a prim references (or payloads) parses, every node in it has a nodedef in
  the MaterialX libraries (standard ones plus usdsparkle's), and every image file it names
  exists and is not empty;
- each MaterialX network in UsdShade form (shader prims with `info:id = "ND_..."`) uses known
  nodedefs and existing image files.
Each problem names the file (and line for a parse error), the prim and the input. The .mtlx
files are read directly, the stage is not changed.
"""
from __future__ import annotations

import os

import MaterialX as mx
from pxr import Sdf, Usd, UsdShade, UsdValidation

from ..mtlx.compose import mtlx_arcs
from ..mtlx.documents import MtlxReadError, read_document
from ..mtlx.library import node_def
from ..mtlx.to_usd import resolve_filename
from .problems import ERROR, Problem, rule_name

MATERIALX_NETWORKS = rule_name("MaterialXNetworks")


def _file_problem(path: str) -> str | None:
    """Why an image file cannot be used (None when it can)."""
    if not path:
        return "names no image file"
    if not os.path.isfile(path):
        return f"names image {path}, which does not exist"
    if os.path.getsize(path) == 0:
        return f"names image {path}, which is empty (0 bytes)"
    return None


def _document_problems(prim_path: str, file: str, layer: str) -> list[Problem]:
    try:
        doc = read_document(file)
    except MtlxReadError as exc:
        where = f"{exc.file}:{exc.line}" if exc.line else exc.file
        return [Problem(MATERIALX_NETWORKS, ERROR,
                        f"{where}: {exc.reason}; the materials it should give <{prim_path}> "
                        "are missing and their bindings fall back", prim_path, None, None, layer)]
    problems = []
    users = _material_users(doc)
    for node in doc.traverseTree():
        if not node.isA(mx.Node):
            continue
        element = node.getNamePath()
        # The material prim(s) UsdMtlx's mapping gives the node's materials, else the
        # referencing prim.
        names = users.get(element, ())
        prim = f"{prim_path}/Materials/{names[0]}" if len(names) == 1 else prim_path
        if not node.getNodeDef():
            problems.append(Problem(
                MATERIALX_NETWORKS, ERROR,
                f"{file}: node {element} ({node.getCategory()}, type {node.getType()}) has no "
                "nodedef in the MaterialX libraries: its material cannot be generated",
                prim, None, None, layer))
        for port in node.getInputs():
            if port.getType() != "filename":
                continue
            why = _file_problem(resolve_filename(port, file))
            if why:
                problems.append(Problem(
                    MATERIALX_NETWORKS, ERROR,
                    f"{file}: {element}.{port.getName()} {why}; the image node gives its "
                    "default instead", prim, f"inputs:{port.getName()}", None, layer))
    return problems


def _material_users(doc: mx.Document) -> dict[str, tuple[str, ...]]:
    """Node name path -> the materials whose networks use it."""
    users: dict[str, list[str]] = {}
    for material in doc.getMaterialNodes():
        todo = [material]
        seen = set()
        while todo:
            element = todo.pop()
            if element.getNamePath() in seen:
                continue
            seen.add(element.getNamePath())
            users.setdefault(element.getNamePath(), []).append(material.getName())
            for port in element.getInputs():
                upstream = port.getConnectedNode()
                if upstream:
                    todo.append(upstream)
                graph = doc.getNodeGraph(port.getNodeGraphString()) if \
                    port.getNodeGraphString() else None
                if graph:
                    todo.extend(n for n in graph.getNodes())
    return {k: tuple(dict.fromkeys(v)) for k, v in users.items()}


def _network_problems(stage: Usd.Stage) -> list[Problem]:
    problems = []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if not prim.IsA(UsdShade.Shader):
            continue
        shader = UsdShade.Shader(prim)
        node_id = str(shader.GetShaderId() or "")
        if not node_id.startswith("ND_"):
            continue
        stack = prim.GetPrimStack()
        if stack and all(spec.layer.anonymous for spec in stack):
            continue  # composed from a .mtlx file: checked in the file, above
        layer = stack[0].layer.identifier if stack else None
        nd = node_def(node_id)
        if nd is None:
            problems.append(Problem(
                MATERIALX_NETWORKS, ERROR,
                f"info:id {node_id} is not a nodedef of the MaterialX libraries: the network "
                "cannot be generated and its material falls back", str(prim.GetPath()),
                "info:id", None, layer))
            continue
        for inp in shader.GetInputs():
            port = nd.getActiveInput(inp.GetBaseName())
            if not port or port.getType() != "filename":
                continue
            attrs = inp.GetValueProducingAttributes(False)
            value = attrs[0].Get() if attrs else None
            if not isinstance(value, Sdf.AssetPath):
                continue
            why = _file_problem(value.resolvedPath or value.path)
            if why:
                problems.append(Problem(
                    MATERIALX_NETWORKS, ERROR, f"{inp.GetFullName()} {why}",
                    str(prim.GetPath()), inp.GetFullName(), None, layer))
    return problems


def check_materialx_networks(stage: Usd.Stage, time_range: UsdValidation.ValidationTimeRange
                             ) -> list[Problem]:
    """Unparsable .mtlx files, unknown nodedefs and missing images (see the module doc).
    Networks a .mtlx file gives are checked in the file (the stage does not compose it)."""
    problems = []
    checked = set()
    for prim_path, file, _, layer in mtlx_arcs(stage):
        if (prim_path, file) not in checked:
            checked.add((prim_path, file))
            problems.extend(_document_problems(str(prim_path), file, layer))
    problems.extend(_network_problems(stage))
    return problems
