"""Imports: the files a module imports, transitively, each read and parsed once, and the fns
each makes callable.  A missing or unreadable file, a syntax error in it or an import cycle is a
diagnostic at the import that reaches it."""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..diagnostics import CompileError, Diagnostic
from ..io.inputs import InputError
from . import ast
from .parse import decode_source, parse_text
from .symbols import duplicate, import_target


@dataclass
class ModuleInfo:
    """An imported file: its syntax tree and the fns it makes callable (its own and its imports')."""

    module: ast.Module
    fns: dict[str, ast.Fn]


def display(path: Path) -> str:
    """``path`` as diagnostics show it: relative to the working directory when it is inside it."""
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


class Imports:
    """The imported files of one resolution.  ``read`` reads a file's bytes within the input
    limits (:func:`texgraph.io.inputs.read_file`); diagnostics go to ``diags``."""

    def __init__(self, diags: list[Diagnostic], read: Callable[[Path], bytes]):
        self.diags = diags
        self.read = read
        self.modules: dict[Path, ModuleInfo] = {}
        self.unparsed_fns: set[str] = set()  # fns of imported files that failed to parse

    def load(self, module: ast.Module, stack: list[Path]) -> dict[str, ast.Fn]:
        """The fns a module can call from its imports: those of every file it imports (transitively).
        ``stack`` is the chain of files being imported, the module's own last."""
        fns: dict[str, ast.Fn] = {}
        base = Path(module.path).resolve().parent
        for d in module.decls:
            if not isinstance(d, ast.Import):
                continue
            path = import_target(d, module.path)
            if path in stack:
                chain = " -> ".join(p.name for p in stack[stack.index(path):] + [path])
                self.diags.append(Diagnostic(f"import cycle: {chain}", d.name_span))
                continue
            if path not in self.modules:
                try:
                    data = self.read(path)  # a regular file within the input limit, read once
                except InputError as e:
                    self.diags.append(Diagnostic(f"cannot find imported file '{d.path}'" if e.missing else
                                                 f"cannot import '{d.path}': {e.message}", d.name_span,
                                                 hint=f"imports are relative to {base}" if e.missing else e.hint))
                    continue
                try:
                    shown = display(path)
                    sub = parse_text(decode_source(shown, data), shown)
                except CompileError as e:
                    for diag in e.diagnostics:
                        diag.notes.append(("imported here", d.name_span))
                    self.diags.extend(e.diagnostics)
                    # Calls to the fns it declares would only repeat its syntax errors.
                    text = data.decode("utf-8", errors="replace")
                    self.unparsed_fns.update(re.findall(r"\bfn\s+([A-Za-z_]\w*)", text))
                    continue
                sub_fns = self.load(sub, stack + [path])
                for f in sub.decls:
                    if isinstance(f, ast.Fn):
                        if f.name in sub_fns:
                            self.diags.append(duplicate(f.name, f.name_span, sub_fns[f.name].name_span))
                        sub_fns[f.name] = f
                self.modules[path] = ModuleInfo(sub, sub_fns)
            for name, f in self.modules[path].fns.items():
                if name in fns and fns[name] is not f:
                    self.diags.append(duplicate(name, d.name_span, fns[name].name_span))
                fns[name] = f
        return fns

    def reachable(self, start: Path) -> set[Path]:
        """``start`` and every file it imports, directly or through other imports (as loaded)."""
        seen: set[Path] = set()
        todo = [start]
        while todo:
            p = todo.pop()
            if p in seen:
                continue
            seen.add(p)
            info = self.modules.get(p)
            if info is not None:
                todo += [import_target(d, info.module.path) for d in info.module.decls if isinstance(d, ast.Import)]
        return seen
