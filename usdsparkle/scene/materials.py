"""UsdShade materials -> MaterialData: UsdPreviewSurface inputs, UsdUVTexture references and
the sparkle parameters.

Input values are read through connections (material interface inputs, `inputs:x.connect`) with
`GetValueProducingAttributes`. A texture's file is the layer-resolved path; a texture inside a
.usdz package (resolved path `a.usdz[tex.png]`) is copied out once into a cache folder, since
image readers cannot open package paths.

A UsdUVTexture whose `st` is not fed by a primvar reader samples one constant coordinate (its
`inputs:st`, fallback (0, 0)) everywhere, as the UsdPreviewSurface spec says: such a texture
is a constant, so it is read once here and becomes a plain input value (no texture to upload).
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from pxr import Ar, Sdf, Tf, Usd, UsdShade

from ..material import (SparkleParamError, has_sparkle, read_sparkle_params,
                        unknown_sparkle_inputs)
from ..core.params import SparkleParams, sparkle_overflow
from .errors import SceneError
from .images import open_texture
from .mtlx_materials import (input_value, is_output, mtlx_surface, producing_attribute,
                             read_mtlx_material, shader_id, usd_value)
from .types import MaterialData, TextureRef

# UsdPreviewSurface inputs and their fallbacks (UsdPreviewSurface specification 2.5).
PREVIEW_INPUTS: dict[str, float | tuple[float, ...]] = {
    "diffuseColor": (0.18, 0.18, 0.18),
    "emissiveColor": (0.0, 0.0, 0.0),
    "useSpecularWorkflow": 0,
    "specularColor": (0.0, 0.0, 0.0),
    "metallic": 0.0,
    "roughness": 0.5,
    "clearcoat": 0.0,
    "clearcoatRoughness": 0.01,
    "opacity": 1.0,
    "opacityThreshold": 0.0,
    "ior": 1.5,
    "normal": (0.0, 0.0, 1.0),
    "displacement": 0.0,
    "occlusion": 1.0,
}
_TEXTURE_DEFAULTS = {"sourceColorSpace": "auto", "wrapS": "useMetadata", "wrapT": "useMetadata",
                     "scale": (1.0, 1.0, 1.0, 1.0), "bias": (0.0, 0.0, 0.0, 0.0),
                     "fallback": (0.0, 0.0, 0.0, 1.0)}
_CHANNELS = {"r": 0, "g": 1, "b": 2, "a": 3}
# UsdPrimvarReader node types that can feed a UsdPreviewSurface input, and their widths.
PRIMVAR_READER_WIDTHS = {"UsdPrimvarReader_float": 1, "UsdPrimvarReader_int": 1,
                         "UsdPrimvarReader_float2": 2, "UsdPrimvarReader_float3": 3,
                         "UsdPrimvarReader_normal": 3, "UsdPrimvarReader_point": 3,
                         "UsdPrimvarReader_vector": 3, "UsdPrimvarReader_float4": 4}
_VECTOR_INPUTS = ("diffuseColor", "emissiveColor", "specularColor", "normal")


def texture_cache_dir() -> Path:
    """Where textures from .usdz packages are copied (per user, reused between runs)."""
    return Path(tempfile.gettempdir()) / f"usdsparkle-usdz-{os.getuid() if hasattr(os, 'getuid') else 'user'}"


def extract_packaged(resolved: str) -> str:
    """Copy a package-relative texture (`a.usdz[tex.png]`) to the cache; return its path.

    The copy is named by a hash of the package path and its size/mtime, so an edited package
    gives a new copy and an unchanged one is reused. Written atomically (temp + rename).
    """
    outer, inner = Ar.SplitPackageRelativePathOuter(resolved)
    try:
        stat = os.stat(outer)
        stamp = f"{stat.st_size}:{stat.st_mtime_ns}"
    except OSError:
        stamp = ""
    digest = hashlib.sha1(f"{resolved}|{stamp}".encode()).hexdigest()[:16]
    target = texture_cache_dir() / digest / Path(inner.replace("[", "_").replace("]", "_")).name
    if not target.exists():
        asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
        if asset is None:
            raise OSError(f"cannot open {resolved}")
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".extract.")
        with os.fdopen(fd, "wb") as handle:
            handle.write(bytes(asset.GetBuffer()))
        os.replace(tmp, target)
    return str(target)


class MaterialReader:
    """Reads bound materials at a time; remembers per material what it warned about.

    On a stage where no shading prim has time samples, a material reads the same at every
    time, so it is read once (an animation of many frames, or validate visiting every
    authored time, pays for what moves only); any edit of the stage forgets what was read."""

    def __init__(self, stage: Usd.Stage, source: str):
        self.stage = stage
        self.source = source
        self._static: bool | None = None  # None: not yet known (or the stage changed)
        self._read: dict[str, tuple] = {}
        self._listener = Tf.Notice.Register(Usd.Notice.ObjectsChanged, self._forget, stage)

    def _forget(self, *_):
        self._static, self._read = None, {}

    def _shading_is_static(self) -> bool:
        if self._static is None:
            self._static = not any(
                attr.ValueMightBeTimeVarying()
                for prim in self.stage.Traverse(Usd.TraverseInstanceProxies())
                if prim.IsA(UsdShade.Material) or prim.IsA(UsdShade.Shader)
                or prim.IsA(UsdShade.NodeGraph)
                for attr in prim.GetAttributes())
        return self._static

    def surface_shader(self, material: UsdShade.Material) -> tuple[UsdShade.Shader | None, str]:
        """The UsdPreviewSurface of `material`, or None and why not."""
        shader, _, _ = material.ComputeSurfaceSource()
        if not shader:
            contexts = [o.GetBaseName().split(":")[0] for o in material.GetSurfaceOutputs()
                        if ":" in o.GetBaseName()]
            if contexts:
                return None, f"has only {', '.join(sorted(set(contexts)))} surface outputs"
            return None, "has no surface shader"
        shader_id = shader.GetShaderId()
        if shader_id != "UsdPreviewSurface":
            return None, f"surface shader {shader.GetPath()} is {shader_id or 'not identified'}"
        return shader, ""

    def read(self, prim: Usd.Prim, tc: Usd.TimeCode
             ) -> tuple[MaterialData | None, tuple[str, ...], list[str]]:
        """(MaterialData or None for a non-preview material, UV primvar names its textures
        read, warnings). Raises SceneError for a bad sparkle value."""
        path = str(prim.GetPath())
        if path in self._read and self._shading_is_static():
            data, uvs, warnings = self._read[path]
            return data, uvs, list(warnings)
        data, uvs, warnings = self._read_at(prim, tc)
        self._read[path] = (data, uvs, tuple(warnings))
        return data, uvs, warnings

    def _read_at(self, prim: Usd.Prim, tc: Usd.TimeCode
                 ) -> tuple[MaterialData | None, tuple[str, ...], list[str]]:
        warnings: list[str] = []
        path = str(prim.GetPath())
        sparkle = self._sparkle(prim, tc)
        overflow = sparkle_overflow(path, sparkle) if sparkle is not None else None
        if overflow:
            warnings.append(overflow)
        warnings.extend(message for _, message in unknown_sparkle_inputs(prim))
        mtlx = mtlx_surface(UsdShade.Material(prim))
        if mtlx is not None:  # fallback order: MaterialX, UsdPreviewSurface, displayColor
            data = MaterialData(path=path, inputs=dict(PREVIEW_INPUTS), sparkle=sparkle,
                                shading=f"MaterialX {shader_id(mtlx)}",
                                mtlx_shader=str(mtlx.GetPath()))
            uv_names: list[str] = []
            mapped = read_mtlx_material(data, mtlx, tc, warnings, uv_names)
            data.mtlx = self._mtlx_network(mtlx, tc, warnings)
            if data.mtlx is not None:  # drawn by its MaterialXGenGlsl program
                if "st" not in uv_names:
                    uv_names.append("st")  # MaterialX's default texcoord is the st set
                return data, tuple(uv_names), warnings
            if mapped:
                return data, tuple(uv_names), warnings
            warnings.append(f"{path}: MaterialX surface {mtlx.GetPath()} ({shader_id(mtlx)}) "
                            "is not supported; falling back")
        shader, why = self.surface_shader(UsdShade.Material(prim))
        if shader is None:
            warnings.append(f"{path}: material {why}; drawn with displayColor")
            if sparkle is None:
                return None, (), warnings
            return MaterialData(path=path, inputs=dict(PREVIEW_INPUTS), sparkle=sparkle,
                                shading="displayColor"), (), warnings
        data = MaterialData(path=path, sparkle=sparkle)
        uv_names: list[str] = []
        for name, fallback in PREVIEW_INPUTS.items():
            data.inputs[name] = fallback
            inp = shader.GetInput(name)
            if not inp:
                continue
            attr = producing_attribute(inp)
            if attr is None:
                continue
            if not is_output(attr):
                value = attr.Get(tc)
                if value is not None:
                    data.inputs[name] = usd_value(value)
            else:
                self._connected(data, name, attr, tc, uv_names, warnings)
        if name_is_active(data.inputs.get("displacement")) or "displacement" in data.textures:
            warnings.append(f"{path}: displacement is not supported; ignored")
            data.textures.pop("displacement", None)
        return data, tuple(uv_names), warnings

    @staticmethod
    def _mtlx_network(shader: UsdShade.Shader, tc: Usd.TimeCode, warnings: list[str]):
        """The MaterialX network the renderer generates GLSL from; None (the mapping is drawn)
        when a node is not in the MaterialX libraries."""
        from ..mtlx.from_usd import MtlxNetworkError, network_document
        try:
            return network_document(shader, tc)
        except MtlxNetworkError as exc:
            warnings.append(f"{exc}; drawn through its UsdPreviewSurface mapping")
            return None

    def _sparkle(self, prim: Usd.Prim, tc: Usd.TimeCode) -> SparkleParams | None:
        if not has_sparkle(prim):
            return None
        try:
            params = read_sparkle_params(prim, tc)
        except SparkleParamError as exc:
            prefix = (f"{exc.layer}: " if exc.layer else "") + f"{exc.prim_path}.{exc.attr_name}: "
            text = str(exc)
            raise SceneError(text[len(prefix):] if text.startswith(prefix) else text,
                             file=exc.layer or self.source, prim=exc.prim_path,
                             attribute=exc.attr_name) from None
        return params

    def _connected(self, data: MaterialData, name: str, output: Usd.Attribute,
                   tc: Usd.TimeCode, uv_names: list[str], warnings: list[str]) -> None:
        """An input fed by another node: UsdUVTexture becomes a TextureRef, a primvar reader
        is recorded in `primvar_inputs`, anything else keeps the fallback."""
        node = UsdShade.Shader(output.GetPrim())
        node_id = node.GetShaderId() or ""
        out_name = UsdShade.Utils.GetBaseNameAndType(output.GetName())[0]
        if node_id == "UsdUVTexture":
            ref = self._texture(node, out_name, tc, uv_names, warnings, data.path, name)
            if ref is not None and ref.uv_set is None and not _st_is_read(node):
                constant = constant_texture_value(ref, input_value(node, "st", tc, (0.0, 0.0)))
                if constant is None:
                    warnings.append(f"{node.GetPath()}: cannot read {ref.file}; fallback used")
                    constant = _channels(ref.fallback, out_name)
                data.inputs[name] = constant
            elif ref is not None:
                data.textures[name] = ref
            else:
                fallback = usd_value(input_value(node, "fallback", tc,
                                                 _TEXTURE_DEFAULTS["fallback"]))
                data.inputs[name] = _channels(fallback, out_name)
        elif node_id in PRIMVAR_READER_WIDTHS:
            varname = str(input_value(node, "varname", tc, "") or "")
            width = PRIMVAR_READER_WIDTHS[node_id]
            # The spec's fallback of every reader is zeros of its width.
            fallback = input_value(node, "fallback", tc, None)
            value = _vec(fallback if fallback is not None else (0.0,) * width, width)
            data.inputs[name] = value[0] if name not in _VECTOR_INPUTS else \
                (value * 3 if width == 1 else (value + (0.0, 0.0))[:3])
            if varname:
                data.primvar_inputs[name] = varname
            else:
                warnings.append(f"{node.GetPath()}: {node_id} without inputs:varname; its "
                                f"fallback feeds {name}")
        elif node_id.startswith("UsdPrimvarReader"):
            warnings.append(f"{data.path}: input {name} is fed by {node.GetPath()} "
                            f"({node_id}), which cannot feed a UsdPreviewSurface input; "
                            f"fallback used")
        else:
            warnings.append(f"{data.path}: input {name} is fed by {node.GetPath()} "
                            f"({node_id or 'unidentified'}), not supported; fallback used")

    def _texture(self, node: UsdShade.Shader, out_name: str, tc: Usd.TimeCode,
                 uv_names: list[str], warnings: list[str], material: str,
                 input_name: str) -> TextureRef | None:
        asset = input_value(node, "file", tc, None)
        where = f"{node.GetPath()}.inputs:file"
        if not isinstance(asset, Sdf.AssetPath) or not asset.path:
            warnings.append(f"{where}: no texture file; fallback used for {input_name}")
            return None
        resolved = asset.resolvedPath
        if not resolved:
            warnings.append(f"{where}: texture @{asset.path}@ not found; fallback used")
            return None
        if Ar.IsPackageRelativePath(resolved):
            try:
                resolved = extract_packaged(resolved)
            except OSError as exc:
                warnings.append(f"{where}: cannot extract {resolved} ({exc}); fallback used")
                return None
        get = lambda key: input_value(node, key, tc, _TEXTURE_DEFAULTS[key])  # noqa: E731
        ref = TextureRef(file=resolved, output=out_name if out_name in ("rgb", "r", "g", "b", "a")
                         else "rgb",
                         color_space=str(get("sourceColorSpace")), wrap_s=str(get("wrapS")),
                         wrap_t=str(get("wrapT")), scale=_vec4(get("scale")),
                         bias=_vec4(get("bias")), fallback=_vec4(get("fallback")))
        # st: a primvar reader, optionally through a UsdTransform2d.
        st = node.GetInput("st")
        source = producing_attribute(st) if st else None
        if source is not None and is_output(source):
            reader = UsdShade.Shader(source.GetPrim())
            if reader.GetShaderId() == "UsdTransform2d":
                ref.st_scale = tuple(float(c) for c in input_value(reader, "scale", tc, (1.0, 1.0)))
                ref.st_rotation = float(input_value(reader, "rotation", tc, 0.0))
                ref.st_translation = tuple(float(c) for c in
                                           input_value(reader, "translation", tc, (0.0, 0.0)))
                inner = reader.GetInput("in")
                source = producing_attribute(inner) if inner else None
                reader = UsdShade.Shader(source.GetPrim()) if source is not None and \
                    is_output(source) else None
            if reader is not None and (reader.GetShaderId() or "").startswith("UsdPrimvarReader"):
                varname = str(input_value(reader, "varname", tc, "") or "")
                if varname:
                    ref.uv_set = varname
                    if varname not in uv_names:
                        uv_names.append(varname)
        return ref


def _st_is_read(node: UsdShade.Shader) -> bool:
    """True when the texture's st comes from another node (a primvar reader, a transform)."""
    st = node.GetInput("st")
    source = producing_attribute(st) if st else None
    return source is not None and is_output(source)


def constant_texture_value(ref: TextureRef, st) -> float | tuple[float, ...] | None:
    """The value a texture gives at one st (nearest texel, st clamped into the image, USD's
    t = 0 at the bottom row), decoded (sRGB for 8-bit `auto`) and through scale and bias; the
    output channel as `ref.output` says. None when the file cannot be read."""
    import OpenImageIO as oiio
    import numpy as np

    buf = open_texture(ref.file)
    if buf.has_error:
        return None
    spec = buf.spec()
    pixels = buf.get_pixels(oiio.FLOAT)
    if pixels is None or buf.has_error:
        return None
    pixels = np.asarray(pixels, np.float64).reshape(spec.height, spec.width, spec.nchannels)
    s, t = (float(c) for c in st)
    x = min(max(int(np.floor(s * spec.width)), 0), spec.width - 1)
    y = min(max(int(np.floor((1.0 - t) * spec.height)), 0), spec.height - 1)
    texel = pixels[y, x]
    if spec.nchannels <= 2:  # luminance (+ alpha)
        rgba = np.array([texel[0], texel[0], texel[0], texel[1] if spec.nchannels == 2 else 1.0])
    else:
        rgba = np.array([texel[0], texel[1], texel[2], texel[3] if spec.nchannels > 3 else 1.0])
    eight_bit = spec.format.basetype in (oiio.UINT8, oiio.INT8)
    if ref.color_space == "sRGB" or (ref.color_space == "auto" and eight_bit):
        c = np.clip(rgba[:3], 0.0, None)
        rgba[:3] = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    value = rgba * np.asarray(ref.scale) + np.asarray(ref.bias)
    return _channels(tuple(float(v) for v in value), ref.output)


def name_is_active(value) -> bool:
    """True for an authored displacement that would move the surface (non-zero)."""
    if value is None:
        return False
    values = value if isinstance(value, tuple) else (value,)
    return any(float(v) != 0.0 for v in values)


def _vec(value, width: int) -> tuple[float, ...]:
    """A scalar or vector value as `width` floats (missing components 0)."""
    v = tuple(float(c) for c in value) if isinstance(value, (tuple, list)) or hasattr(
        value, "__len__") else (float(value),)
    return (v + (0.0,) * width)[:width]


def _vec4(value) -> tuple[float, float, float, float]:
    v = tuple(float(c) for c in value)
    return (v + (0.0, 0.0, 0.0, 1.0)[len(v):])[:4]


def _channels(fallback, out_name: str):
    """The part of a texture's fallback an output gives (rgb -> 3 values, r/g/b/a -> 1)."""
    v = _vec4(fallback)
    if out_name in _CHANNELS:
        return v[_CHANNELS[out_name]]
    return v[:3]
