"""Compose the .mtlx references of a stage without UsdMtlx, in memory only.

A layer's `references = @./x.mtlx@</MaterialX>` fails to compose in usd-core (no file format
for .mtlx), so the prim gets nothing from it. For each such arc, `compose_mtlx_references`
reads the document with MaterialX, writes it in UsdMtlx form into an anonymous layer
(`to_usd.document_to_layer`) and adds, in the stage's **session layer**, a reference from the
same prim to that layer. The failed arc contributes nothing, so the prim ends up with what
UsdMtlx would have given it and its materials' bindings resolve. No layer on disk is edited;
the session layer is in memory and the anonymous layers live as long as the returned object.

The arcs are found on the prim stacks (every layer's opinion of each composed prim, variants
included), so an arc authored in a referenced or sublayered file is found too.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from pxr import Sdf, Usd

from .documents import MtlxReadError, read_document
from .to_usd import ROOT, document_to_layer


@dataclass
class MtlxComposition:
    """What was composed: the layers made (kept alive here), per .mtlx file, and warnings."""

    layers: dict[str, Sdf.Layer] = field(default_factory=dict)   # resolved .mtlx path -> layer
    failed: dict[str, str] = field(default_factory=dict)          # resolved .mtlx path -> message
    warnings: list[str] = field(default_factory=list)

    @property
    def files(self) -> set[str]:
        return set(self.layers) | set(self.failed)

    def covers(self, message: str) -> bool:
        """True when a composition-error message is about a .mtlx file handled here."""
        return any(path in message for path in self.files)


def is_mtlx(asset_path: str) -> bool:
    return asset_path.lower().endswith(".mtlx")


def mtlx_arcs(stage: Usd.Stage):
    """(prim, resolved .mtlx path, target prim path, introducing layer) of every .mtlx
    reference or payload in the prim stacks of `stage`, once per (prim, file, target)."""
    seen = set()
    for prim in stage.Traverse(Usd.PrimAllPrimsPredicate):
        for spec in prim.GetPrimStack():
            for list_op in (spec.referenceList, spec.payloadList):
                for item in list_op.GetAddedOrExplicitItems():
                    if not (item.assetPath and is_mtlx(item.assetPath)):
                        continue
                    resolved = os.path.normpath(spec.layer.ComputeAbsolutePath(item.assetPath))
                    target = item.primPath if not item.primPath.isEmpty else Sdf.Path(f"/{ROOT}")
                    key = (prim.GetPath(), resolved, target)
                    if key not in seen:
                        seen.add(key)
                        yield prim.GetPath(), resolved, target, spec.layer.identifier


def _has_mtlx_errors(stage: Usd.Stage) -> bool:
    return any(".mtlx" in str(e) for e in stage.GetCompositionErrors())


def compose_mtlx_references(stage: Usd.Stage) -> MtlxComposition:
    """Compose every .mtlx reference/payload on `stage` through its session layer (see the
    module doc). Parse failures are warnings naming file and line; their prims stay empty, so
    bound materials fall back."""
    result = MtlxComposition()
    if not _has_mtlx_errors(stage):
        return result
    wanted = list(mtlx_arcs(stage))
    if not wanted:
        return result
    session = stage.GetSessionLayer()
    with Sdf.ChangeBlock():
        for prim_path, resolved, target, _ in wanted:
            if _already_composed(session, prim_path, resolved, result):
                continue  # a second StageScene on the same stage: reuse, do not stack
            layer = _layer_for(resolved, result)
            if layer is None:
                continue
            spec = Sdf.CreatePrimInLayer(session, prim_path)
            spec.specifier = Sdf.SpecifierOver
            spec.referenceList.Prepend(Sdf.Reference(layer.identifier, target))
            composed = dict(spec.customData.get(_MARK, {}))
            composed[resolved] = layer.identifier
            spec.SetInfo("customData", {**dict(spec.customData), _MARK: composed})
    return result


_MARK = "usdsparkle:mtlx"  # session prim customData: .mtlx path -> its anonymous layer


def _already_composed(session: Sdf.Layer, prim_path: Sdf.Path, resolved: str,
                      result: MtlxComposition) -> bool:
    spec = session.GetPrimAtPath(prim_path)
    identifier = dict(spec.customData.get(_MARK, {})).get(resolved) if spec else None
    layer = Sdf.Layer.Find(identifier) if identifier else None
    if layer is None:
        return False
    result.layers[resolved] = layer
    return True


def _layer_for(resolved: str, result: MtlxComposition) -> Sdf.Layer | None:
    if resolved in result.layers:
        return result.layers[resolved]
    if resolved in result.failed:
        return None
    try:
        doc = read_document(resolved)
    except MtlxReadError as exc:
        message = f"{exc}; its materials fall back"
        result.failed[resolved] = message
        result.warnings.append(message)
        return None
    layer, warnings = document_to_layer(doc, resolved)
    result.layers[resolved] = layer
    result.warnings.extend(warnings)
    return layer
