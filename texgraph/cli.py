"""The ``texgraph`` command line: a thin layer over the library.

stdout carries data (GLSL, JSON, the op reference); diagnostics, logs and progress go to stderr.

**Commands are registered lazily.**  :data:`COMMANDS` names, for every command, the module that
defines it and the first paragraph of its help; the module is imported only when the command runs
(or its own ``--help`` is asked for), so each command imports what it uses and nothing else:
``texgraph --help`` lists the commands from the registry alone, and ``check`` and ``compile``
never import the GL runner, the interpreter, OpenImageIO, OpenColorIO or watchfiles
(docs/performance.md, start-up).  This is the one place a texgraph module is imported by name at
run time; ``tests/test_layers.py`` allows exactly the modules of :data:`COMMANDS`, and
``tests/test_startup.py`` holds every summary equal to its command's help.

To add a command: define it in its own module (a ``click.command``) and add one entry to
:data:`COMMANDS`.
"""
from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from typing import Iterator, MutableMapping, NamedTuple

import click

from . import __version__
from .commandline import EXIT_OK, EXIT_USER, StdoutFailed, abandon_stdout, finish_stdout, report
from .diagnostics import Diagnostic, escape
from .io.atomic import install_signal_cleanup

EXIT_INTERNAL = 4  # a bug in texgraph (the last-resort handler in _Group.main)
# click >= 8.2 raises this for a bare 'texgraph'; older versions print the help themselves.
_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())


class Entry(NamedTuple):
    """Where a command is defined, and the first paragraph of its help (what ``texgraph --help``
    shows, shortened as click shortens it)."""

    module: str
    attribute: str
    summary: str
    # The CLI works without this module (only its absence is tolerated): the command is then left out.
    requires: str = ""


COMMANDS: dict[str, Entry] = {
    "check": Entry("texgraph.commands.build", "check",
                   "Check FILEs for mistakes without generating anything ('-': standard input); exit 1 if any "
                   "has an error."),
    "compile": Entry("texgraph.commands.build", "compile_command",
                     "Compile FILE ('-': standard input) to GLSL: one function per output (same input, same bytes)."),
    "render": Entry("texgraph.commands.render", "render", "Render the outputs of FILEs to images."),
    "watch": Entry("texgraph.commands.render", "watch_command",
                   "Render FILE, then render it again each time FILE or a file it imports changes; Ctrl-C stops."),
    "ops": Entry("texgraph.commands.tools", "ops",
                 "List every op with its signature and documentation (or just op NAME), with the operators, "
                 "constructors, built-in inputs and constants."),
    "lsp": Entry("texgraph.commands.tools", "lsp",
                 "Run the language server on stdin and stdout, for editors: diagnostics as you type, hover, "
                 "completion, go to definition, references, outline, rename and formatting (docs/editor.md)."),
    "fmt": Entry("texgraph.commands.tools", "fmt_command",
                 "Rewrite FILEs (and the .tg files under folders) in the canonical layout, keeping comments."),
    # The crosscheck command lives in texgraph/commands/crosscheck.py (over texgraph/crosscheck.py and,
    # for --against materialx, texgraph/mtlx/check.py); the other commands do not need it.
    "crosscheck": Entry("texgraph.commands.crosscheck", "crosscheck_command",
                        "Render FILE with the interpreter and with GLSL, compare every output pixel by pixel.",
                        requires="texgraph.crosscheck"),
    "bundle": Entry("texgraph.bundle", "bundle_command",
                    "Write FILE's bundle to DIR: per target its manifest (DIR/<target>.json), the function-form "
                    "GLSL (.glsl) and the complete shader (.frag), and every texture level the shader reads "
                    "(DIR/textures/<name>.<level>.exr), as the shader expects them. Paths are relative to the "
                    "manifest, so DIR can be moved (docs/embedding.md)."),
    "preview": Entry("texgraph.preview", "preview_command",
                     "Serve FILE live on http://127.0.0.1:PORT/: a WebGL2 page drawing its outputs, with a control "
                     "for every param and a choice of output, updated whenever FILE, a file it imports or a texture "
                     "it reads changes (a mistake is shown in the page, with the last good image kept). Only this "
                     "machine can connect; Ctrl-C stops."),
    # MaterialX interchange (texgraph/mtlx/, docs/materialx.md): the optional extra texgraph[mtlx].
    "import-mtlx": Entry("texgraph.mtlx.commands", "import_command",
                         "Translate the node graphs of the MaterialX document FILE into a .tg file (formatted as "
                         "texgraph fmt does): interface inputs become params, nodes lets, outputs outputs; a node "
                         "texgraph cannot translate is an error naming it, its type and its line (docs/materialx.md)."),
    "export-mtlx": Entry("texgraph.mtlx.commands", "export_command",
                         "Write the outputs of the .tg FILE as a MaterialX document: one node graph of "
                         "standard-library nodes, its params as interface inputs; an op without a MaterialX "
                         "counterpart is an error that names it and says why. The document is checked with "
                         "MaterialX's validator."),
    "mtlx-crosscheck": Entry("texgraph.mtlx.commands", "crosscheck_command",
                             "Render the MaterialX document FILE three ways: MaterialX's own generated GLSL, and "
                             "texgraph's interpreter and GLSL of the imported graph, all on one GL context; report "
                             "every pair's largest difference per output. Exit 3 when MaterialX's GLSL and "
                             "texgraph's differ by more than the tolerance (docs/materialx.md)."),
}


def _available(entry: Entry) -> bool:
    return not entry.requires or importlib.util.find_spec(entry.requires) is not None


class _Commands(MutableMapping):
    """The group's commands: those of :data:`COMMANDS` are imported on first access, and
    ``add_command`` still adds a command object directly."""

    def __init__(self, entries: dict[str, Entry]):
        self.entries = {name: e for name, e in entries.items() if _available(e)}
        self.loaded: dict[str, click.Command] = {}

    def __getitem__(self, name: str) -> click.Command:
        if name not in self.loaded:
            entry = self.entries[name]  # KeyError: no such command
            self.loaded[name] = getattr(importlib.import_module(entry.module), entry.attribute)
        return self.loaded[name]

    def __setitem__(self, name: str, command: click.Command) -> None:
        self.loaded[name] = command

    def __delitem__(self, name: str) -> None:
        self.loaded.pop(name, None)
        self.entries.pop(name)

    def __iter__(self) -> Iterator[str]:
        return iter(dict.fromkeys([*self.entries, *self.loaded]))

    def __len__(self) -> int:
        return len(set(self.entries) | set(self.loaded))

    def summary(self, name: str, limit: int) -> str:
        """The short help of a command, without importing its module when it is not loaded yet."""
        if name in self.loaded:
            return self.loaded[name].get_short_help_str(limit)
        return click.Command(name, help=self.entries[name].summary).get_short_help_str(limit)


class _Group(click.Group):
    """Reports click's usage errors (unknown option, bad choice) as diagnostics with exit 1, like
    every other user mistake, instead of click's usage text and exit 2; its commands are
    :class:`_Commands`, loaded as they are used."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.commands = _Commands(COMMANDS)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """click's listing of the commands, from the registry's summaries (importing nothing)."""
        names = self.list_commands(ctx)
        if not names:
            return
        limit = formatter.width - 6 - max(len(n) for n in names)
        with formatter.section("Commands"):
            formatter.write_dl([(n, self.commands.summary(n, limit)) for n in names])

    def main(self, *args, standalone_mode: bool = True, **kwargs):  # type: ignore[override]
        install_signal_cleanup()  # SIGTERM and SIGHUP remove temporary files on the way out
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
            finish_stdout()
        except StdoutFailed as e:
            abandon_stdout()
            click.echo(f"texgraph: cannot write to standard output: {e}", err=True)
            code = EXIT_USER
        except _NO_ARGS_IS_HELP as e:  # plain 'texgraph': the help, on stderr as click does
            click.echo(e.ctx.get_help(), err=True)
            code = EXIT_USER
        except click.ClickException as e:
            command = e.ctx.command_path if getattr(e, "ctx", None) else "texgraph"
            report([Diagnostic(e.format_message(), None, hint=f"'{command} --help' lists the options")])
            code = EXIT_USER
        except click.Abort:
            click.echo("texgraph: interrupted", err=True)
            code = EXIT_USER
        except Exception as e:  # a bug: every mistake in the input is a diagnostic before this
            if os.environ.get("TEXGRAPH_DEBUG"):
                raise
            summary = escape(f"{type(e).__name__}: {e}".splitlines()[0] if str(e) else type(e).__name__)[:300]
            click.echo(f"texgraph: internal error, please report it with the input: texgraph {__version__}: "
                       f"{summary} (TEXGRAPH_DEBUG=1 shows the traceback)", err=True)
            code = EXIT_INTERNAL
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else EXIT_OK)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="texgraph")
def cli() -> None:
    """texgraph: compile texture graphs (.tg files) to GLSL and render them.

    Exit status: 0 success; 1 a mistake in the input or the command line (diagnostics on stderr);
    2 this machine cannot do what was asked (no OpenGL context for --backend gl: the message says
    what to install); 3 a failed crosscheck; 4 an internal error (a bug: please report it).
    """


def main() -> None:
    """The console-script entry point."""
    cli.main(prog_name="texgraph")
