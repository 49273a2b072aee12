"""One decorator for every numba kernel: cached on disk (workers and tests do not recompile) and with
numpy's error model (no per-division zero check; the divergence guard catches non-finite values)."""

from __future__ import annotations

from numba import njit

# LLVM fast-math flags that keep NaN and infinity semantics (the guard relies on them): fused multiply-add,
# reciprocal division, reassociation, signed zeros ignored.
FASTMATH = {"contract", "arcp", "reassoc", "nsz"}


def kernel(fn=None, *, inline: bool = False):
    """``@kernel`` or ``@kernel(inline=True)``: njit(cache=True, error_model='numpy')."""
    opts = {"cache": True, "error_model": "numpy", "fastmath": FASTMATH}
    if inline:
        opts["inline"] = "always"
    if fn is None:
        return njit(**opts)
    return njit(**opts)(fn)
