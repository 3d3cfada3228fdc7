"""A delta-debugging minimiser: the smallest input (by removing chunks, then single bytes) that
still fails the same way, for a regression case a person can read."""
from __future__ import annotations

import re
import time
from typing import Callable

MAX_TESTS = 400
MAX_SECONDS = 120.0


def _pieces(data: bytes, unit: str) -> list[bytes]:
    if unit == "lines":
        return data.splitlines(keepends=True)
    if unit == "tokens":
        return re.findall(rb"[A-Za-z_0-9.]+|\s+|.", data, re.S)
    return [data[i:i + 1] for i in range(len(data))]


def minimise(data: bytes, fails: Callable[[bytes], bool], max_tests: int = MAX_TESTS,
             max_seconds: float = MAX_SECONDS) -> bytes:
    """``data`` reduced while ``fails`` stays true: chunks of lines, of tokens, then of bytes are
    removed, halving the chunk size when no removal keeps it failing (Zeller's ddmin, greedy)."""
    tests = 0
    deadline = time.monotonic() + max_seconds
    for unit in ("lines", "tokens", "bytes"):
        pieces = _pieces(data, unit)
        if unit == "bytes" and len(pieces) > 400:
            continue  # byte by byte only for what tokens left small
        chunk = max(1, len(pieces) // 2)
        while chunk >= 1 and tests < max_tests and time.monotonic() < deadline:
            i, removed = 0, False
            while i < len(pieces) and tests < max_tests and time.monotonic() < deadline:
                candidate = pieces[:i] + pieces[i + chunk:]
                tests += 1
                if fails(b"".join(candidate)):
                    pieces, removed = candidate, True
                else:
                    i += chunk
            if not removed:
                chunk //= 2
        data = b"".join(pieces)
    return data
