"""The commands of the command line, one module per group of commands that need the same parts of
the library (:mod:`.build`: check and compile; :mod:`.render`: render and watch; :mod:`.tools`:
ops, lsp and fmt), and what they share (:mod:`.shared`).

:mod:`texgraph.cli` registers each command by the module that defines it and imports that
module only when the command runs, so that a command imports what it uses and nothing else:
``texgraph --help`` imports none of them, ``check`` and ``compile`` neither the GL runner, the
interpreter, OpenImageIO nor OpenColorIO (docs/performance.md, start-up).
"""
