"""One writer for the files a person reads: CSV files, markdown tables and figures, written atomically."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path


def umask() -> int:
    """The process's file-mode creation mask (read without changing it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_target(path: Path) -> Iterator[Path]:
    """A temporary file beside ``path`` with its suffix (a writer that picks the format from the name still
    does), to be written inside the block; fsynced and renamed onto path when the block ends, deleted when it
    raises: an interruption leaves the old file or the new one, never a truncated one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    tmp = Path(name)
    try:
        os.fchmod(fd, 0o666 & ~umask())  # mkstemp makes 0600; a result file is as readable as any other
        os.close(fd)
        yield tmp
        with tmp.open("rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: Path, text: str) -> Path:
    """Write text to path atomically (atomic_target)."""
    with atomic_target(path) as tmp:
        with tmp.open("w", newline="") as fh:
            fh.write(text)
    return Path(path)


def save_figure(fig, path: Path, dpi: int = 120) -> Path:
    """fig.savefig(path) atomically (atomic_target); the figure stays open."""
    with atomic_target(path) as tmp:
        fig.savefig(tmp, dpi=dpi)
    return Path(path)


def json_text(obj, indent: int = 2) -> str:
    """Standard JSON (RFC 8259): NaN and infinities, which it cannot hold, become null (what other tools read)."""
    import json
    import math

    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        return x

    return json.dumps(clean(obj), indent=indent, allow_nan=False)


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def csv_text(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"row of {len(row)} cells under a header of {len(header)}: {row!r}")
        w.writerow([_cell(v) for v in row])
    return buf.getvalue()


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence]) -> Path:
    """A CSV file with one header row (floats to 10 significant digits)."""
    return write_atomic(path, csv_text(header, rows))


def markdown(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A markdown table; cells are str() of the values (format numbers before)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"row of {len(row)} cells under a header of {len(header)}: {row!r}")
        lines.append("| " + " | ".join(str(v) for v in row) + " |")
    return "\n".join(lines)
