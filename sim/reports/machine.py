"""The machine a timing was taken on, for the header of every report that lists times."""

from __future__ import annotations

import os
from pathlib import Path


def machine() -> str:
    """The processor, core count and compiler target the timings were taken on (ratios travel between
    machines, microseconds do not)."""
    import llvmlite.binding as llvm
    import numba

    model = "unknown processor"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, LLVM target {llvm.get_host_cpu_name()}, numba {numba.__version__}"
