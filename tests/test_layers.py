"""The layer contract: imports go one way, core <- schema <- scene <- method data <- {render,
reference, validation} <- tools <- cli. A back edge fails here.

Issue #12 removed the last back edges (the reference takes sample points, and only the tools
join the GL visibility pass to it, usdsparkle/gl_reference.py): KNOWN_BACK_EDGES is empty and
must stay so. The import graph is read from the source with `ast`
(imports inside functions count too: a lazy import is still a dependency)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# Module-name prefix -> (layer rank, group). Longest prefix wins. Within the engine rank, the
# three groups must not import one another.
LAYERS: dict[str, tuple[int, str]] = {
    "usdsparkle.core": (0, "core"),
    "usdsparkle.resources": (0, "core"),
    "usdsparkle.framespec": (0, "core"),
    "usdsparkle.atomic": (0, "core"),
    "usdsparkle.placeholders": (0, "core"),
    "usdsparkle.presets": (0, "core"),
    "usdsparkle": (1, "schema"),  # the package itself: registers the schema plugin
    "usdsparkle.plugin": (1, "schema"),
    "usdsparkle.material": (1, "schema"),
    "usdsparkle.schema_gen": (1, "schema"),
    "usdsparkle.scene": (2, "scene"),
    "usdsparkle.mtlx": (2, "scene"),
    "usdsparkle.rendersettings": (2, "scene"),
    "usdsparkle.peers.uniforms": (3, "method data"),
    "usdsparkle.peers": (3, "method data"),
    "usdsparkle.render": (4, "render"),
    "usdsparkle.reference": (4, "reference"),
    "usdsparkle.validation": (4, "validation"),
    "usdsparkle.stiff_cases": (5, "tools"),
    "usdsparkle.stability": (5, "tools"),
    "usdsparkle.gl_reference": (5, "tools"),
    "usdsparkle.bench": (5, "tools"),
    "usdsparkle.batch": (5, "tools"),
    "usdsparkle.farm": (5, "tools"),
    "usdsparkle.view": (5, "tools"),
    "usdsparkle.resume": (5, "tools"),
    "usdsparkle.mtlx.nodelib_build": (5, "tools"),  # builds the node library from shaders/
    "usdsparkle_cli": (6, "cli"),
}

# (importer module, imported module) pairs allowed against the contract: none.
KNOWN_BACK_EDGES: set[tuple[str, str]] = set()


def _module_name(path: Path) -> str:
    rel = path.relative_to(REPO).with_suffix("")
    parts = list(rel.parts)
    if parts[0] == "cli":
        parts[0] = "usdsparkle_cli"
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, module: str) -> set[str]:
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                names = [f"{target}.{a.name}" for a in node.names]
            else:
                target, names = node.module or "", [f"{node.module}.{a.name}" for a in node.names]
            # `from . import x` names the submodule x; `from .render import Renderer` the package.
            submodules = {n for n in names if _is_module(n)}
            found.update(submodules or {target})
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return {t for t in found if t.split(".")[0] in ("usdsparkle", "usdsparkle_cli")}


def _is_module(name: str) -> bool:
    parts = name.split(".")
    if parts[0] == "usdsparkle_cli":
        parts[0] = "cli"
    base = REPO.joinpath(*parts)
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def _layer(module: str) -> tuple[int, str]:
    for prefix in sorted(LAYERS, key=len, reverse=True):
        if module == prefix or module.startswith(prefix + "."):
            return LAYERS[prefix]
    raise KeyError(module)


def _graph() -> dict[str, set[str]]:
    files = list((REPO / "usdsparkle").rglob("*.py")) + list((REPO / "cli").rglob("*.py"))
    return {_module_name(p): _imports(p, _module_name(p)) for p in files}


def _back_edges(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    bad = set()
    for importer, targets in graph.items():
        rank, group = _layer(importer)
        for target in targets:
            t_rank, t_group = _layer(target)
            if t_rank > rank or (t_rank == rank == 4 and t_group != group):
                bad.add((importer, target))
    return bad


def test_every_module_has_a_layer():
    unknown = []
    for module in _graph():
        try:
            _layer(module)
        except KeyError:
            unknown.append(module)
    assert not unknown, f"give these modules a layer in tests/test_layers.py LAYERS: {unknown}"


def test_no_new_back_edges():
    new = _back_edges(_graph()) - KNOWN_BACK_EDGES
    assert not new, "imports against the layer contract (lower layers must not import " \
                    f"higher ones, and render/reference/validation not each other): {sorted(new)}"


def test_known_back_edges_still_exist():
    """The allowance list only shrinks: a fixed back edge must leave it."""
    stale = KNOWN_BACK_EDGES - _back_edges(_graph())
    assert not stale, f"no longer back edges, delete them from KNOWN_BACK_EDGES: {sorted(stale)}"


@pytest.mark.parametrize("importer, target, expected", [
    ("usdsparkle.render.renderer", "usdsparkle.reference.sparkle", True),   # sibling engines
    ("usdsparkle.scene.loader", "usdsparkle.render", True),                 # up a layer
    ("usdsparkle.core.params", "usdsparkle.scene.types", True),             # core -> scene
    ("usdsparkle_cli.render", "usdsparkle.render", False),                  # down: fine
    ("usdsparkle.bench.runner", "usdsparkle.reference.image", False),       # tools -> engines
])
def test_the_contract_catches_a_back_edge(importer, target, expected):
    assert bool(_back_edges({importer: {target}})) == expected


def test_stiff_cases_do_not_load_the_gl_stack():
    """The stiff cases are plain scene arrays: importing them must not pull in moderngl (the
    test scenes used to live in render/, whose package loads the renderer)."""
    import subprocess
    import sys
    code = ("import sys, usdsparkle.stiff_cases; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('moderngl', 'glcontext')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_every_import_names_a_module_that_exists():
    """A lazy import inside a function of a module that was moved or removed fails only when
    the function runs: catch it here for every import, however deep."""
    missing = sorted((importer, target) for importer, targets in _graph().items()
                     for target in targets if not _is_module(target))
    assert not missing, f"imports of modules that do not exist: {missing}"
