"""A small GLSL preprocessor: `#include "file.glsl"`, conditionals resolved in Python, and
error messages mapped back to the original file and line.

Why our own: GLSL has no `#include`, and we want a specialised variant's source to *contain*
only the code it uses (the `none` variant has no sparkle text at all), so `#if/#ifdef/#ifndef/
#elif/#else/#endif` over the variant's defines are evaluated here, not by the driver.

Line tracking: every file gets a source-string number `S` (1, 2, ...; 0 is the generated define
block) and each stretch of its lines is preceded by `#line (S * LINE_STRIDE + L) S`. Drivers that
report the source number (NVIDIA) and drivers that ignore it (Mesa prints `0:<line>`) both give
a line number from which `S = line // LINE_STRIDE` and `L = line % LINE_STRIDE` are recovered, so
`ShaderCompileError` always names `file.glsl:L`.
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path

LINE_STRIDE = 100000  # a shader file never has this many lines

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
# `#include NAME` where the define NAME holds a quoted file name (a registered method's shader)
_INCLUDE_MACRO = re.compile(r'^\s*#\s*include\s+([A-Za-z_]\w*)\s*$')
_STRING = re.compile(r'^"([^"]+)"$')
_DIRECTIVE = re.compile(r"^\s*#\s*(if|ifdef|ifndef|elif|else|endif|define|undef|version)\b(.*)$")
_OBJECT_DEFINE = re.compile(r"^\s*([A-Za-z_]\w*)(?:\s+(.*?))?\s*$")


class ShaderSourceError(ValueError):
    """A shader file is missing or its directives are malformed (names file:line)."""


class ShaderCompileError(RuntimeError):
    """The driver rejected a program; the message names the original file:line of each error."""


@dataclass
class ShaderSource:
    """Preprocessed GLSL text and the table that maps source numbers back to file names."""

    text: str
    files: list[str] = field(default_factory=list)  # index = source-string number

    def locate(self, reported_source: int, reported_line: int) -> tuple[str, int]:
        """(file, line) of a driver-reported `source:line` pair."""
        source = reported_line // LINE_STRIDE or reported_source
        line = reported_line % LINE_STRIDE if reported_line >= LINE_STRIDE else reported_line
        name = self.files[source] if 0 <= source < len(self.files) else f"<source {source}>"
        return name, line


def _eval_condition(expr: str, macros: dict[str, str], where: str) -> bool:
    """Evaluate a `#if` expression of integers, defined(X), !, &&, ||, comparisons, + - * /."""
    expr = re.sub(r"defined\s*\(\s*(\w+)\s*\)|defined\s+(\w+)",
                  lambda m: "1" if (m.group(1) or m.group(2)) in macros else "0", expr)

    def value(m: re.Match) -> str:
        name = m.group(0)
        if name in macros:
            text = macros[name].strip() or "1"
            if not re.fullmatch(r"-?\d+", text):
                raise ShaderSourceError(f"{where}: #if uses {name} = {text!r}, not an integer "
                                        "(block switches must be integer literals)")
            return text
        return "0"  # C rule: an unknown identifier is 0

    expr = re.sub(r"\b[A-Za-z_]\w*\b", value, expr)
    expr = expr.replace("&&", " and ").replace("||", " or ")
    expr = re.sub(r"!(?!=)", " not ", expr)
    try:
        tree = ast.parse(expr.strip(), mode="eval")
    except SyntaxError:
        raise ShaderSourceError(f"{where}: cannot evaluate #if expression {expr.strip()!r}") from None
    allowed = (ast.Expression, ast.BoolOp, ast.BinOp, ast.UnaryOp, ast.Compare, ast.Constant,
               ast.And, ast.Or, ast.Not, ast.Add, ast.Sub, ast.Mult, ast.FloorDiv, ast.Div,
               ast.Mod, ast.USub, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE)
    for node in ast.walk(tree):
        if not isinstance(node, allowed):
            raise ShaderSourceError(f"{where}: unsupported #if expression {expr.strip()!r}")
    return bool(eval(compile(tree, where, "eval"), {"__builtins__": {}}))  # noqa: S307 - checked AST


def preprocess(entry: str, defines: dict[str, object], search_dir: Path,
               version: str = "450 core") -> ShaderSource:
    """Resolve includes and conditionals of `entry` (a file name in `search_dir`).

    `defines` are emitted as `#define NAME VALUE` lines after `#version` and seed the
    conditional evaluation; `#define`s inside files are seen too. Each file is included once.
    A define whose value is a quoted file name is not emitted (GLSL has no strings): it names
    a file for `#include NAME`, relative to `search_dir` or absolute.
    """
    search_dir = Path(search_dir)
    files = ["<defines>"]
    macros: dict[str, str] = {k: str(v) for k, v in defines.items()}
    out = [f"#version {version}"]
    out += [f"#define {k} {v}" for k, v in macros.items() if not _STRING.match(v)]
    included: set[Path] = set()

    def emit_file(name: str, where: str) -> None:
        path = (search_dir / name).resolve()
        if path in included:
            return
        if not path.is_file():
            raise ShaderSourceError(f"{where}: shader file {name!r} not found in {search_dir}")
        included.add(path)
        number = len(files)
        files.append(name)
        lines = path.read_text().splitlines()
        # Conditional stack entries: (this branch active, some branch already taken, parent active)
        stack: list[tuple[bool, bool, bool]] = []
        active = True

        def resync(next_line: int) -> None:
            out.append(f"#line {number * LINE_STRIDE + next_line} {number}")

        resync(1)
        for lineno, line in enumerate(lines, start=1):
            here = f"{name}:{lineno}"
            m = _DIRECTIVE.match(line)
            kind = m.group(1) if m else None
            rest = m.group(2).strip() if m else ""
            if kind in ("if", "ifdef", "ifndef"):
                if kind == "if":
                    cond = active and _eval_condition(rest, macros, here)
                elif kind == "ifdef":
                    cond = active and rest in macros
                else:
                    cond = active and rest not in macros
                stack.append((cond, cond, active))
                active = cond
                out.append("")
            elif kind == "elif":
                if not stack:
                    raise ShaderSourceError(f"{here}: #elif without #if")
                _, taken, parent = stack.pop()
                cond = parent and not taken and _eval_condition(rest, macros, here)
                stack.append((cond, taken or cond, parent))
                active = cond
                out.append("")
            elif kind == "else":
                if not stack:
                    raise ShaderSourceError(f"{here}: #else without #if")
                _, taken, parent = stack.pop()
                cond = parent and not taken
                stack.append((cond, True, parent))
                active = cond
                out.append("")
            elif kind == "endif":
                if not stack:
                    raise ShaderSourceError(f"{here}: #endif without #if")
                _, _, active = stack.pop()
                out.append("")
            elif not active:
                out.append("")  # keeps line numbers without a #line per skipped block
            elif kind == "version":
                out.append("")  # the entry point's #version is emitted first, once
            elif kind == "define":
                dm = _OBJECT_DEFINE.match(rest)
                if dm and "(" not in rest.split()[0]:
                    macros[dm.group(1)] = dm.group(2) or ""
                out.append(line)
            elif kind == "undef":
                macros.pop(rest, None)
                out.append(line)
            elif (im := _INCLUDE.match(line)) is not None:
                emit_file(im.group(1), here)
                resync(lineno + 1)
            elif (im := _INCLUDE_MACRO.match(line)) is not None:
                named = _STRING.match(macros.get(im.group(1), ""))
                if named is None:
                    raise ShaderSourceError(f"{here}: #include {im.group(1)} needs a define "
                                            "holding a quoted file name")
                emit_file(named.group(1), here)
                resync(lineno + 1)
            else:
                out.append(line)
        if stack:
            raise ShaderSourceError(f"{name}: unterminated #if (missing #endif)")

    emit_file(entry, "<entry>")
    return ShaderSource("\n".join(out) + "\n", files)


# Mesa: "0:12(5): error: ..."; NVIDIA: "0(12) : error C0000: ..."
_MESA_MSG = re.compile(r"(\d+):(\d+)\((\d+)\):\s*(.*)")
_NV_MSG = re.compile(r"(\d+)\((\d+)\)\s*:\s*(.*)")


def translate_log(log: str, sources: dict[str, ShaderSource]) -> str:
    """Rewrite a moderngl/driver compile log so each message reads `file.glsl:line: ...`.

    `sources` maps moderngl's stage headings (vertex_shader, fragment_shader, geometry_shader)
    to the preprocessed source of that stage.
    """
    stage = None
    lines = []
    for raw in log.splitlines():
        text = raw.strip()
        if text in sources:
            stage = text
            lines.append(f"[{text}]")
            continue
        if not text or set(text) == {"="} or text == "GLSL Compiler failed":
            continue
        src = sources.get(stage) if stage else None
        m = _MESA_MSG.match(text)
        if src and m:
            file, line = src.locate(int(m.group(1)), int(m.group(2)))
            lines.append(f"{file}:{line}:{m.group(3)}: {m.group(4)}")
            continue
        m = _NV_MSG.match(text)
        if src and m:
            file, line = src.locate(int(m.group(1)), int(m.group(2)))
            lines.append(f"{file}:{line}: {m.group(3)}")
            continue
        lines.append(text)
    return "\n".join(lines)
