"""Generate the schema files from the parameter table (`usdsparkle.core.params.PARAMETERS`).

`schemas/schema.usda` is written from the table (type, fallback, doc with the valid range,
allowed tokens of every input), then usdGenSchema makes `generatedSchema.usda` and
`plugInfo.json` from it. Run `python -m usdsparkle.schema_gen [OUTDIR]` (needs jinja2, which
usdGenSchema imports) after editing the table, then commit the three files; tests regenerate
them and diff, so the table and the schema cannot drift apart.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from . import resources
from .core.params import PARAMETERS, ParamSpec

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
    of Durikovic, Kica and Mihalik (2025), stored as material interface inputs."""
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

class "SparkleMaterialAPI" (
    inherits = </APISchemaBase>
    doc = """Applied to a UsdShade Material: the material renders a sparkle (glitter,
    metallic-flake) term on top of its surface shading. Fallbacks are the paper's Table I.
    Every input may be time-sampled; renderers read it at the frame's time code. The grid
    LOD assumes metres: the stage's metersPerUnit converts scene units."""
    customData = {
        token apiSchemaType = "singleApply"
        token[] apiSchemaCanOnlyApplyTo = ["Material"]
    }
)
{
'''


def _number(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def _fallback(spec: ParamSpec) -> str:
    if spec.usd_type == "token":
        return f'"{spec.default}"'
    if spec.usd_type == "color3f":
        return "(" + ", ".join(_number(c) for c in spec.default) + ")"
    return _number(spec.default)


def schema_usda() -> str:
    """The text of schemas/schema.usda, one property per PARAMETERS entry."""
    blocks = []
    for spec in PARAMETERS:
        lines = [f"    {spec.usd_type} {spec.attr_name} = {_fallback(spec)} (",
                 f'        doc = """{spec.doc} Valid: {spec.range_text()}."""']
        if spec.tokens:
            lines.append("        allowedTokens = [" + ", ".join(f'"{t}"' for t in spec.tokens)
                         + "]")
        lines += ['        connectability = "interfaceOnly"', "    )"]
        blocks.append("\n".join(lines))
    return _HEADER + "\n\n".join(blocks) + "\n}\n"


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
            capture_output=True, text=True)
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
