"""One decorator for every numba kernel: cached on disk (workers and tests do not recompile), with numpy's
error model (no per-division zero check; the divergence guard catches non-finite values), and releasing the
GIL, so simulators in threads of one process (a vector of environments) step on every core at once.

A kernel called from another kernel is declared either ``@kernel(inline=True)`` (inlined in numba's IR: the
small and hot ones) or ``@kernel(strict=True)`` (compiled on its own without fast-math flags: the large ones of
optional terms, whose inlining would double the compile time of every caller). A called kernel compiled on its own
exists twice in a process, its own compiled copy and the copy linked into the caller, and which one the caller
reaches depends on what the process loaded first (compiled now, or read from the cache, or called from Python
before). Under the fast-math flags below LLVM rounds the two copies differently, so a seed's trajectory changed
between the first run after an edit and the next (the chaos makes a last bit a different run). Inlined, the
caller has one body whatever was loaded before it; strict, both copies round as the source says.

numba keys its cache on each function's own file, so a kernel that inlines a function from another module
keeps a stale copy after that module changes. Unless NUMBA_CACHE_DIR is set, the cache therefore lives in a
folder named by a hash of the kernel sources (this folder, and any module elsewhere that uses the decorator):
editing a kernel starts a fresh cache, editing a report or a plot does not.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numba
from numba import njit

# LLVM fast-math flags that keep NaN and infinity semantics (the guard relies on them): fused multiply-add,
# reciprocal division, reassociation, signed zeros ignored.
FASTMATH = {"contract", "arcp", "reassoc", "nsz"}


def kernel_source_digest() -> str:
    """A hash of the kernel sources (this folder, and any module elsewhere that uses the decorator)."""
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(here.parent.rglob("*.py")):
        text = path.read_text()
        if path.parent != here and "jit import kernel" not in text:
            continue
        digest.update(str(path.relative_to(here.parent)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _source_keyed_cache_dir() -> Path:
    here = Path(__file__).parent
    key = f"numba-{kernel_source_digest()}"
    for base in (here.parent / "__pycache__", Path(tempfile.gettempdir()) / "stepwise-deploy"):
        try:
            base.mkdir(parents=True, exist_ok=True)
            if os.access(base, os.W_OK):
                return base / key
        except OSError:
            continue
    return Path(tempfile.mkdtemp()) / key


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(_source_keyed_cache_dir())


def kernel(fn=None, *, inline: bool = False, strict: bool = False):
    """``@kernel``, ``@kernel(inline=True)`` or ``@kernel(strict=True)``: njit(cache=True, nogil=True,
    error_model='numpy', fastmath=FASTMATH), inlined in numba's IR, or without the fast-math flags."""
    if inline and strict:
        raise ValueError("a kernel is inline (fast-math as its caller) or strict, not both")
    opts = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": set() if strict else FASTMATH}
    if inline:
        opts["inline"] = "always"
    if fn is None:
        return njit(**opts)
    return njit(**opts)(fn)
