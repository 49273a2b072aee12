"""Ctrl-C as a user gives it: start a command in its own session, wait until its stderr shows a marker, send
SIGINT (once or twice), and report how it ended."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass


@dataclass
class Ended:
    """How an interrupted command ended: exit code, seconds from the (last) SIGINT to exit, its stderr, and the
    processes of its session still alive 0.3 s later."""

    rc: int
    seconds: float
    err: bytes
    left: list[str]


def interrupt(module_argv: list[str], marker: bytes | tuple[bytes, ...], times: int = 2, settle: float = 0.0,
              timeout: float = 60.0) -> Ended:
    """``python -m *module_argv``; once ``marker`` (or any of several: a progress bar may skip a count) is on its
    stderr (and ``settle`` s more), SIGINT ``times`` times 0.2 s apart."""
    markers = (marker,) if isinstance(marker, bytes) else marker
    p = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", *module_argv], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, start_new_session=True)
    os.set_blocking(p.stderr.fileno(), False)
    err, t0 = b"", time.monotonic()
    while not any(m in err for m in markers) and time.monotonic() - t0 < 300 and p.poll() is None:
        time.sleep(0.05)
        err += p.stderr.read() or b""
    assert any(m in err for m in markers), err[-500:]
    time.sleep(settle)
    for k in range(times):
        if k:
            time.sleep(0.2)
        p.send_signal(signal.SIGINT)
    t1 = time.monotonic()
    try:
        rc = p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:  # SIGABRT makes faulthandler print every thread's stack: where it hangs
        p.send_signal(signal.SIGABRT)
        time.sleep(2.0)
        err += p.stderr.read() or b""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        raise AssertionError(f"no exit {timeout:g} s after SIGINT; its stderr ends:\n"
                             + err[-6000:].decode(errors="replace")) from None
    seconds = time.monotonic() - t1
    time.sleep(0.3)
    err += p.stderr.read() or b""
    left = subprocess.run(["pgrep", "-g", str(p.pid)], capture_output=True, text=True).stdout.split()
    return Ended(rc, seconds, err, left)
