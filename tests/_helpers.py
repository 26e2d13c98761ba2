"""Helpers shared by the test files."""

from __future__ import annotations

import signal
import subprocess
import time


def interrupt(proc: subprocess.Popen[str], after: float = 1.5) -> tuple[str, str, float]:
    """Send SIGINT to a running process after `after` s; return its stdout, stderr and the
    time (s) it took to end once signalled. Kills it if it does not end within 15 s."""
    try:
        time.sleep(after)
        assert proc.poll() is None, "the run ended before the interrupt"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=15)
        return out, err, time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
