"""glslangValidator on generated GLSL, as tests/sampling.py's ``validate_glsl`` calls it, with a
cache by the code's hash: mutated inputs often compile to GLSL already seen."""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

TIMEOUT_S = 60  # glslang's own hang ("memory exhausted" takes a while) counts as invalid GLSL

_cache: dict[str, str | None] = {}
_PLACE = re.compile(r"(\S*\.frag|\d+):\d+: ")


def validator() -> str:
    path = shutil.which("glslangValidator")
    if not path:
        raise RuntimeError("glslangValidator is needed (Debian: glslang-tools)")
    return path


def glsl_error(code: str, target: str) -> str | None:
    """glslangValidator's complaint about ``code`` as a fragment shader of ``target``, or None."""
    key = hashlib.sha256(f"{target}\0{code}".encode("utf-8", "surrogatepass")).hexdigest()
    if key in _cache:
        return _cache[key]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{target}.frag"
        path.write_text(code, encoding="utf-8", errors="surrogatepass")
        args = [validator()] + (["-V", "-o", os.devnull] if target == "glsl450" else []) + [str(path)]
        try:
            r = subprocess.run(args, capture_output=True, text=True, errors="replace", timeout=TIMEOUT_S)
            error = None if r.returncode == 0 else _first_error(r.stdout + r.stderr)
        except subprocess.TimeoutExpired:
            error = f"glslangValidator ran over {TIMEOUT_S} s"
    _cache[key] = error
    return error


def _first_error(log: str) -> str:
    """The first error, without the file and line (so that one defect has one summary)."""
    lines = [line.strip() for line in log.splitlines() if "ERROR" in line] or log.strip().splitlines()[-1:]
    return _PLACE.sub("", lines[0])[:300] if lines else "glslangValidator failed"
