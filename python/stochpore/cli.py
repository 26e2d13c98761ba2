"""Console entry point: the same CLI as the Rust ``stochpore`` binary."""

from __future__ import annotations

import os
import sys

from . import _native


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    # `stochpore bench ...` runs a report of this package: in this interpreter.
    os.environ.setdefault("STOCHPORE_PYTHON", sys.executable)
    code = _native.cli(["stochpore", *args])
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
