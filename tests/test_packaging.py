"""Packaging and set-up: a built wheel carries the grammar and the GLSL helpers and works from
site-packages, and tools/bootstrap.sh installs (or names) the system packages it needs.

The wheel is built without build isolation (the test extras bring a setuptools that can), so the
test needs no network; it takes a few seconds.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BOOTSTRAP = ROOT / "tools" / "bootstrap.sh"
# libgl1: glcontext loads libGL.so.1 next to libEGL.so.1, and libegl1 does not bring it.
# neovim: tests/test_neovim.py runs the editor page's Neovim set-up.
# chromium: tests/test_hosts.py and tests/test_preview.py run WebGL2 in it (headless, through Playwright).
GL_PACKAGES = ["libegl1", "libegl-mesa0", "libgl1", "libgl1-mesa-dri", "glslang-tools", "neovim", "chromium"]


def _source_tree(dest: Path) -> Path:
    """What a wheel is built from, copied so the build writes nothing into the checkout."""
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, dest / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("texgraph", "grammar"):
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    return dest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = _source_tree(tmp_path_factory.mktemp("src"))
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "--disable-pip-version-check", "-q", "-w", str(out), str(src)],
                   check=True, capture_output=True, text=True)
    (built,) = out.glob("texgraph-*.whl")
    return built


def test_wheel_holds_grammar_helpers_and_every_package(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "texgraph/grammar/texgraph.lark" in names
    assert "texgraph/grammar/__init__.py" in names
    glsl = sorted(p.name for p in (ROOT / "texgraph" / "glsl").glob("*.glsl"))
    assert glsl, "texgraph/glsl has no .glsl files"
    for name in glsl:
        assert f"texgraph/glsl/{name}" in names
    assert "texgraph/schema/manifest-v1.json" in names  # the manifest's schema ships with it
    # pyproject lists packages by hand: a new subpackage that is not listed would be left out.
    for init in (ROOT / "texgraph").rglob("__init__.py"):
        rel = init.relative_to(ROOT).as_posix()
        assert rel in names, f"{rel} is missing from the wheel: add its package to pyproject.toml"
    assert any(n.endswith("entry_points.txt") for n in names)


def test_installed_wheel_compiles_outside_the_checkout(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--disable-pip-version-check",
                    "-q", "--target", str(target), str(wheel)], check=True, capture_output=True, text=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    (work / "lib.tg").write_text("fn soft(x: float) -> float { return smoothstep(0.2, 0.8, x) }\n")
    script = textwrap.dedent("""
        import sys
        import texgraph
        from texgraph.backends.glsl import generate
        from texgraph.pipeline import compile_file
        assert texgraph.__file__.startswith(sys.argv[1]), texgraph.__file__
        c = compile_file("main.tg")
        code = generate(c.graph, "glsl330").code
        assert "tg_smoothstep" in code, code
        print(code)
    """)
    (work / "main.tg").write_text('import "lib.tg"\noutput h: float = soft(uv.x)\n')
    env = dict(os.environ, PYTHONPATH=str(target))
    result = subprocess.run([sys.executable, "-c", script, str(target)], cwd=work, env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "float tg_out_h(vec2 tg_in_uv)" in result.stdout
    # The console script and `python -m texgraph`, from the same install.
    for cmd in ([str(target / "bin" / "texgraph")], [sys.executable, "-m", "texgraph"]):
        r = subprocess.run([*cmd, "compile", "main.tg"], cwd=work, env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "float tg_out_h(vec2 tg_in_uv)" in r.stdout, cmd


def test_tests_run_this_checkouts_code():
    """tools/bootstrap.sh installs editable, so a test run never sees a stale copy."""
    import texgraph

    assert Path(texgraph.__file__).resolve().is_relative_to(ROOT)


# ---- tools/bootstrap.sh, dry-run: fake `id` and `dpkg-query` stand in for a machine's state.

def _bootstrap(tmp_path: Path, *, uid: int, installed: bool, args: list[str]) -> subprocess.CompletedProcess:
    repo = tmp_path / "repo"
    (repo / "tools").mkdir(parents=True)
    shutil.copy2(BOOTSTRAP, repo / "tools" / "bootstrap.sh")
    shutil.copy2(ROOT / "pyproject.toml", repo / "pyproject.toml")
    fake = tmp_path / "fake-bin"
    fake.mkdir()
    (fake / "id").write_text(f"#!/bin/sh\necho {uid}\n")
    status = "install ok installed" if installed else "unknown ok not-installed"
    (fake / "dpkg-query").write_text(f"#!/bin/sh\nprintf '%s' '{status}'\n")
    for f in fake.iterdir():
        f.chmod(0o755)
    env = dict(os.environ, PATH=f"{fake}:{os.environ['PATH']}", DRY_RUN="1", PYTHON=sys.executable)
    return subprocess.run(["bash", str(repo / "tools" / "bootstrap.sh"), *args], env=env,
                          capture_output=True, text=True)


def _apt_install_line(stderr: str) -> list[str]:
    lines = [ln for ln in stderr.splitlines() if "apt-get install" in ln]
    assert len(lines) == 1, stderr
    return lines[0].split("--no-install-recommends")[1].split()


def test_bootstrap_as_root_installs_missing_gl_packages(tmp_path):
    r = _bootstrap(tmp_path, uid=0, installed=False, args=["--test"])
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert lines.index("+ apt-get update") < next(i for i, ln in enumerate(lines) if "apt-get install" in ln)
    assert set(GL_PACKAGES) <= set(_apt_install_line(r.stderr))
    assert any(ln.startswith("+ ") and "pip install" in ln and "-e .[test]" in ln for ln in lines), r.stderr


def test_bootstrap_without_root_names_the_packages_and_fails(tmp_path):
    r = _bootstrap(tmp_path, uid=1000, installed=False, args=["--test"])
    assert r.returncode == 1
    assert "apt-get update" not in [ln.lstrip("+ ") for ln in r.stderr.splitlines() if ln.startswith("+ ")]
    hint = next(ln for ln in r.stderr.splitlines() if "sudo apt-get install -y" in ln)
    assert set(GL_PACKAGES) <= set(hint.split("install -y")[1].split())


def test_bootstrap_main_job_needs_no_gl_packages(tmp_path):
    r = _bootstrap(tmp_path, uid=1000, installed=False, args=[])
    assert r.returncode == 0, r.stderr
    assert "apt-get" not in r.stderr
    assert any(ln.startswith("+ ") and "pip install" in ln and ln.endswith("-e .") for ln in r.stderr.splitlines())


def test_bootstrap_installs_nothing_when_everything_is_there(tmp_path):
    r = _bootstrap(tmp_path, uid=0, installed=True, args=["--test"])
    assert r.returncode == 0, r.stderr
    assert "apt-get" not in r.stderr


def test_ci_runs_the_readmes_test_command():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    quick = readme.split("## Quick start", 1)[1]
    block = quick.split("```", 2)[1]
    commands = [ln.strip() for ln in block.splitlines()[1:] if ln.strip() and not ln.strip().startswith("#")]
    assert len(commands) == 2, commands
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert commands[1] in [ln.split(" || ")[0] for ln in ci], "the README's test command is not in .ci/run"
