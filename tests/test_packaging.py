"""The wheel carries the package, the CLI under its own name, shaders and schema files, and
the installed package finds them without the source tree."""
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                           str(out), str(REPO)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    wheels = list(out.glob("usdsparkle-*.whl"))
    assert len(wheels) == 1
    return wheels[0]


def test_wheel_contents(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("usdsparkle/__init__.py", "usdsparkle/schemas/schema.usda",
                     "usdsparkle/schemas/generatedSchema.usda", "usdsparkle/schemas/plugInfo.json",
                     "usdsparkle/validation/plugInfo.json", "usdsparkle_cli/main.py",
                     # the MaterialX node library (issue 16)
                     "usdsparkle/mtlx/nodelib/usdsparkle_defs.mtlx",
                     "usdsparkle/mtlx/nodelib/genglsl/usdsparkle_genglsl_impl.mtlx",
                     "usdsparkle/mtlx/nodelib/genglsl/usdsparkle_sparkle_bsdf.glsl"):
        assert required in names, f"{required} missing from {wheel.name}"
    shaders_in_repo = {p.relative_to(REPO / "shaders").as_posix()
                       for p in (REPO / "shaders").rglob("*.glsl")}
    shaders_in_wheel = {n[len("usdsparkle/shaders/"):] for n in names
                        if n.startswith("usdsparkle/shaders/") and n.endswith(".glsl")}
    assert shaders_in_wheel == shaders_in_repo
    # No top-level module named "cli" (it would clash with other packages in site-packages).
    assert not any(n.startswith("cli/") for n in names)
    assert not any(n.startswith("tests/") for n in names)
    entry = [n for n in names if n.endswith("entry_points.txt")]
    text = zipfile.ZipFile(wheel).read(entry[0]).decode()
    assert "usdsparkle = usdsparkle_cli.main:main" in text


def test_installed_package_finds_its_data_outside_the_source_tree(wheel, tmp_path):
    target = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q",
                           "--target", str(target), str(wheel)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    code = textwrap.dedent("""
        import usdsparkle, sys
        from usdsparkle import resources
        from usdsparkle.plugin import schema_is_valid
        root = sys.argv[1]
        assert usdsparkle.__file__.startswith(root), usdsparkle.__file__
        assert str(resources.schemas_dir()).startswith(root)
        assert str(resources.shaders_dir()).startswith(root)
        assert schema_is_valid()
        from usdsparkle_cli.main import cli
        from click.testing import CliRunner
        r = CliRunner().invoke(cli, ["--version"])
        print(r.output.strip())
    """)
    env = dict(os.environ, PYTHONPATH=str(target))
    proc = subprocess.run([sys.executable, "-c", code, str(target)], cwd=tmp_path,
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "usdsparkle, version 0.1.0"
