"""Generate the schema files from the parameter table (`usdsparkle.core.params.PARAMETERS`).

`schemas/schema.usda` is written from the table (type, fallback, doc with the valid range,
allowed tokens of every input; each input in the applied API its ParamSpec.api names, one API
per method of the registry that owns inputs), then usdGenSchema makes `generatedSchema.usda` and
`plugInfo.json` from it. Run `python -m usdsparkle.schema_gen [OUTDIR]` (needs jinja2, which
usdGenSchema imports) after editing the table, then commit the three files; tests regenerate
them and diff, so the table and the schema cannot drift apart.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

from . import resources
from .core import methods
from .core.params import ParamSpec, inputs_of_api

# usdGenSchema leaves these for a build system to fill; a codeless schema's plugInfo sits beside
# its generatedSchema.usda and has no library.
_PLACEHOLDERS = {
    "@PLUG_INFO_ROOT@": ".",
    "@PLUG_INFO_RESOURCE_PATH@": ".",
    "@PLUG_INFO_LIBRARY_PATH@": "",
}

_HEADER = '''#usda 1.0
(
    """Sparkle material schema of usdsparkle: the parameters of the multi-grid sparkle model
    of Durikovic, Kica and Mihalik (2025), stored as material interface inputs, and the own
    inputs of each peer method in an applied API of that method."""
    subLayers = [
        @usd/schema.usda@
    ]
)

over "GLOBAL" (
    customData = {
        string libraryName = "usdSparkle"
        string libraryPath = "."
        string libraryPrefix = "UsdSparkle"
        bool skipCodeGeneration = true
    }
)
{
}
'''

_MATERIAL_DOC = ("Applied to a UsdShade Material: the material renders a sparkle (glitter, "
                 "metallic-flake) term on top of its surface shading. Fallbacks are the paper's "
                 "Table I. Every input may be time-sampled; renderers read it at the frame's "
                 "time code. The grid LOD assumes metres: the stage's metersPerUnit converts "
                 "scene units. A peer method's own inputs are in that method's API ({apis}), "
                 "applied beside this one.")

_METHOD_DOC = ("Applied beside SparkleMaterialAPI to a Material whose inputs:sparkle:method is "
               "{users}: the inputs of {summary}.{includes} `usdsparkle author FILE --material "
               "PRIM --set method={name}` applies it.")

_API_METADATA = """    customData = {
        token apiSchemaType = "singleApply"
        token[] apiSchemaCanOnlyApplyTo = ["Material"]
    }"""


def _number(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def _fallback(spec: ParamSpec) -> str:
    if spec.usd_type == "token":
        return f'"{spec.default}"'
    if spec.usd_type == "color3f":
        return "(" + ", ".join(_number(c) for c in spec.default) + ")"
    return _number(spec.default)


def _property(spec: ParamSpec) -> str:
    lines = [f"    {spec.usd_type} {spec.attr_name} = {_fallback(spec)} (",
             f'        doc = """{spec.doc} Valid: {spec.range_text()}."""']
    if spec.tokens:
        lines.append("        allowedTokens = [" + ", ".join(f'"{t}"' for t in spec.tokens) + "]")
    lines += ['        connectability = "interfaceOnly"', "    )"]
    return "\n".join(lines)


def _api_class(api: str, doc: str, includes: tuple[str, ...] = ()) -> str:
    meta = ["    inherits = </APISchemaBase>"]
    if includes:
        meta.append("    prepend apiSchemas = [" + ", ".join(f'"{a}"' for a in includes) + "]")
    text = textwrap.fill(doc, 96, initial_indent="    doc = \"\"\"", subsequent_indent="    ",
                         break_on_hyphens=False)
    meta += [text + '"""', _API_METADATA]
    body = "\n\n".join(_property(spec) for spec in inputs_of_api(api))
    return f'class "{api}" (\n' + "\n".join(meta) + "\n)\n{\n" + body + "\n}\n"


def _method_doc(method: methods.Method) -> str:
    users = [m.name for m in methods.all_methods() if method.api in methods.required_apis(m)]
    included = methods.included_apis(method)
    includes = (f" It includes {', '.join(included)} (the inputs it shares)." if included
                else "")
    return _METHOD_DOC.format(users=" or ".join(users), summary=method.summary,
                              includes=includes, name=method.name)


def schema_usda() -> str:
    """The text of schemas/schema.usda: SparkleMaterialAPI with the paper's inputs, then one
    API per method that owns inputs (core/methods.py), one property per PARAMETERS entry."""
    peers = methods.method_apis()
    classes = [_api_class(methods.MATERIAL_API,
                          _MATERIAL_DOC.format(apis=", ".join(m.api for m in peers)))]
    classes += [_api_class(m.api, _method_doc(m), methods.included_apis(m)) for m in peers]
    return _HEADER + "\n" + "\n".join(classes)


def _without_our_plugins() -> dict[str, str]:
    """This process's environment without the package's folders in PXR_PLUGINPATH_NAME
    (`import usdsparkle` may have put them there): usdGenSchema must not find the schema it
    is generating already registered (it fails on the built-in API of SparkleHybridAPI)."""
    env = dict(os.environ)
    ours = {os.path.realpath(p) for p in resources.plugin_paths()}
    kept = [p for p in env.get("PXR_PLUGINPATH_NAME", "").split(os.pathsep)
            if p and os.path.realpath(p) not in ours]
    if kept:
        env["PXR_PLUGINPATH_NAME"] = os.pathsep.join(kept)
    else:
        env.pop("PXR_PLUGINPATH_NAME", None)
    return env


def generate(out_dir: Path, schema_file: Path | None = None) -> list[Path]:
    """Write schema.usda (from the table, unless `schema_file` is given), generatedSchema.usda
    and plugInfo.json into `out_dir`."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    if schema_file is None:
        schema_file = out_dir / "schema.usda"
        schema_file.write_text(schema_usda())
        written.append(schema_file)
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run(
            [sys.executable, "-m", "pxr.Usd.usdGenSchema", str(schema_file), tmp],
            capture_output=True, text=True, env=_without_our_plugins())
        if proc.returncode != 0:
            raise RuntimeError(f"usdGenSchema failed on {schema_file}:\n{proc.stderr}")
        for name in ("generatedSchema.usda", "plugInfo.json"):
            text = (Path(tmp) / name).read_text()
            for key, value in _PLACEHOLDERS.items():
                text = text.replace(key, value)
            target = out_dir / name
            target.write_text(text)
            written.append(target)
    return written


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else resources.schemas_dir()
    for path in generate(out):
        print(f"wrote {path}")
