"""The packages are layered one way (pyproject.toml's import-linter contract, docs/architecture.md),
and no module hides a cycle behind an import inside a function."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "texgraph"

# Imports inside functions that are not there to dodge a cycle: the language server loads pygls
# only for `texgraph lsp`, and the op registry discovers its family modules.  (The command line
# imports each command's module when the command runs, by name, from its registry: see
# test_the_command_registry_names_only_command_modules.)
ALLOWED_LAZY = {
    ("texgraph/commands/tools.py", "texgraph.lsp.server"),
    ("texgraph/ops/registry.py", "texgraph"),
}


def test_lint_imports_keeps_the_layering_contract():
    lint = Path(sys.executable).with_name("lint-imports")
    p = subprocess.run([str(lint), "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "1 kept, 0 broken" in p.stdout


def _absolute(module_path: Path, root: Path, node: ast.ImportFrom) -> str:
    """The absolute name a relative ``from ... import`` refers to."""
    parts = list(module_path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    base = parts[:len(parts) - node.level] if node.level else []
    return ".".join(base + ([node.module] if node.module else []))


def lazy_project_imports(root: Path = ROOT) -> set[tuple[str, str]]:
    """(file, module) for every import of a texgraph module inside a function body under root."""
    found = set()
    for path in sorted((root / "texgraph").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom):
                    name = _absolute(path, root, node) if node.level else (node.module or "")
                elif isinstance(node, ast.Import):
                    name = node.names[0].name
                else:
                    continue
                if name == "texgraph" or name.startswith("texgraph."):
                    found.add((path.relative_to(root).as_posix(), name))
    return found


def test_no_module_imports_a_sibling_lazily():
    assert lazy_project_imports() - ALLOWED_LAZY == set()


def test_the_lazy_import_finder_finds_one(tmp_path):
    # The finder on a module written for it, so the rule above cannot pass vacuously.
    probe = tmp_path / "texgraph" / "passes" / "probe.py"
    probe.parent.mkdir(parents=True)
    probe.write_text("import os\n\ndef f():\n    from ..ops import registry\n    import numpy\n    return registry\n")
    assert lazy_project_imports(tmp_path) == {("texgraph/passes/probe.py", "texgraph.ops")}


# The modules texgraph/cli.py may import lazily (by name, when a command runs): the command modules.
LAZY_COMMAND_MODULES = {"texgraph.commands.build", "texgraph.commands.render", "texgraph.commands.tools",
                        "texgraph.commands.crosscheck", "texgraph.bundle", "texgraph.preview",
                        "texgraph.mtlx.commands"}


def test_the_command_registry_names_only_command_modules():
    # cli.py's registry is the one place a texgraph module is imported by name at run time; it may
    # name only these modules, each of which defines commands, and nothing else in the package
    # uses importlib to load a texgraph module (but the op registry's discovery of its families).
    from texgraph import cli

    assert {e.module for e in cli.COMMANDS.values()} <= LAZY_COMMAND_MODULES
    by_name = {PACKAGE / "cli.py", PACKAGE / "ops" / "registry.py"}
    for path in sorted(PACKAGE.rglob("*.py")):
        if path not in by_name:
            assert "import_module(" not in path.read_text(encoding="utf-8"), path
