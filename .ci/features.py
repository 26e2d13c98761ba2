#!/usr/bin/env python3
"""Check that the CLI crate and the pyo3 crate resolve every shared dependency
with the same features.

Cargo resolves features per build: `cargo build -p stochpore-cli` and maturin's
build of `stochpore-python` each see only their own graph. Where a shared crate
(num-traits, libc, syn, ...) gets more features on one side, it and everything
above it, the core included, is compiled a second time. The two Cargo.toml files
ask for the missing features explicitly; this check fails, naming the crate and
both feature lists, when a dependency change makes them drift apart again.
"""

import re
import subprocess
import sys

LINE = re.compile(r"(\S+) (v\S+)(?: \(.*?\))? \[(.*)\]")


def features(package: str) -> dict[tuple[str, str], str]:
    out = subprocess.run(
        ["cargo", "tree", "-p", package, "-e", "normal,build", "--prefix", "none",
         "-f", "{p} [{f}]"],
        capture_output=True, text=True, check=True).stdout
    found = {}
    for line in out.splitlines():
        m = LINE.match(line.strip())
        if m:
            found[(m.group(1), m.group(2))] = m.group(3)
    return found


def main() -> int:
    cli, py = features("stochpore-cli"), features("stochpore-python")
    drift = [(k, cli[k], py[k]) for k in sorted(cli.keys() & py.keys()) if cli[k] != py[k]]
    for (name, version), a, b in drift:
        print(f"{name} {version}: CLI features [{a}], pyo3 crate features [{b}]")
    if drift:
        print("features.py: give both crates the union (rust/cli/Cargo.toml, "
              "rust/python/Cargo.toml), or the core is built twice")
        return 1
    print(f"features.py: {len(cli.keys() & py.keys())} shared crates, same features")
    return 0


if __name__ == "__main__":
    sys.exit(main())
