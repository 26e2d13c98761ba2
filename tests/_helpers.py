"""Helpers shared by the test files."""

from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import polars as pl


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


REPO = Path(__file__).resolve().parents[1]


@functools.cache
def rust_cli() -> Path:
    """The Rust `stochpore` binary (rust/cli) for the end-to-end tests, built on first
    use with `cargo build --release -p stochpore-cli` (a no-op when it is up to date), so
    that a fresh clone runs these tests instead of skipping them and never tests a stale
    binary. `STOCHPORE_RUST_BIN` names a prebuilt binary instead."""
    given = os.environ.get("STOCHPORE_RUST_BIN")
    if given:
        assert Path(given).is_file(), f"STOCHPORE_RUST_BIN = {given}: no such file"
        return Path(given)
    cargo = shutil.which("cargo") or str(Path.home() / ".cargo" / "bin" / "cargo")
    assert Path(cargo).is_file(), (
        "cargo is needed to build the Rust CLI these tests run (or set STOCHPORE_RUST_BIN)")
    meta = subprocess.run([cargo, "metadata", "--format-version", "1", "--no-deps"],
                          cwd=REPO, capture_output=True, text=True, check=True)
    target = Path(json.loads(meta.stdout)["target_directory"])
    build = subprocess.run([cargo, "build", "--release", "-p", "stochpore-cli"], cwd=REPO,
                           capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert build.returncode == 0, f"cargo build --release -p stochpore-cli:\n{build.stderr}"
    exe = target / "release" / ("stochpore.exe" if sys.platform == "win32" else "stochpore")
    assert exe.is_file(), f"{exe}: not there after cargo build"
    return exe


def nan_to_null(frame: pl.DataFrame) -> pl.DataFrame:
    """A table written by the CLI (NaN in empty cells) as the Python API shows it (null)."""
    floats = [c for c, t in frame.schema.items() if t == pl.Float64]
    return frame.with_columns(pl.col(floats).fill_nan(None)) if floats else frame


def console_script() -> str:
    """The `stochpore` console script of this interpreter's environment (beside it, so
    that a venv that is not activated still finds its own), else the one on PATH."""
    exe = "stochpore.exe" if sys.platform == "win32" else "stochpore"
    beside = Path(sysconfig.get_path("scripts")) / exe
    if beside.is_file():
        return str(beside)
    found = shutil.which("stochpore")
    assert found, "the `stochpore` console script is not installed"
    return found
