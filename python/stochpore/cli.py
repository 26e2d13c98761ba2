"""The console script ``stochpore``: the command line of the installed package.

It has the Rust binary's subcommands, flags, words and exit codes (0 ok, 2 bad
input, 1 other failure, 130 interrupted) and prints the same text, which comes from
the engine (``stochpore_core::report``: plans, summaries, the materials table), while
runs go through this package's API. The Rust binary (``cargo install --path
rust/cli``) is the same command without Python; ``bench`` here runs the package's
numpy comparisons (:mod:`stochpore.bench`, :mod:`stochpore.work_precision`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet", ".json": "json"}


class UsageError(Exception):
    """A bad flag or value: exit 2, with a pointer to the subcommand's help."""


def _count(text: str, least: int, what: str) -> int:
    """A count on the command line: a whole number, as an integer or an integral
    float (``1e5``); the words are the Rust CLI's (rust/cli/src/args.rs)."""
    t = text.strip().replace("_", "")
    n: int | None
    try:
        n = int(t)
    except ValueError:
        try:
            x = float(t)
        except ValueError:
            n = None
        else:
            if math.isfinite(x) and x < 0:
                raise ValueError(f"must be {what} >= {least}, not negative") from None
            if math.isfinite(x) and not x.is_integer():
                raise ValueError(f"must be {what} (a whole number >= {least})") from None
            n = int(x) if math.isfinite(x) and 0 <= x < 2.0**64 else None
    if n is not None and n < 0:
        raise ValueError(f"must be {what} >= {least}, not negative")
    if n is None or n >= 2**64:
        raise ValueError(f"must be {what} (a whole number >= {least}, e.g. 1000 or 1e5)")
    if n < least:
        raise ValueError(f"must be {what} >= {least}")
    return n


def _flag(what: str, least: int, told: int | None = None) -> Any:
    """An argparse type: a count >= ``least``, refused in the words of a count >=
    ``told`` (0 paths passes on to the scene key's own check, but ">= 1" is the rule)."""
    def parse(text: str) -> int:
        try:
            return _count(text, least, what)
        except ValueError as e:
            if told is None:
                raise argparse.ArgumentTypeError(str(e)) from None
            try:
                _count(text, told, what)
            except ValueError as e2:
                raise argparse.ArgumentTypeError(str(e2)) from None
            raise AssertionError("unreachable: a count >= told is >= least") from None
    return parse


def _seconds(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and x >= 0):
        raise argparse.ArgumentTypeError("must be a number of seconds >= 0")
    return x


class _Parser(argparse.ArgumentParser):
    """argparse with the Rust CLI's error line: the flag, the value and what is
    allowed, then where the help is."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)

    def _get_value(self, action: argparse.Action, arg_string: str) -> Any:
        try:
            return super()._get_value(action, arg_string)
        except argparse.ArgumentError as e:
            flag = action.option_strings[-1] if action.option_strings else action.dest
            raise UsageError(f"{flag} = '{arg_string}': {e.message}") from None


def _formatter(prog: str) -> argparse.HelpFormatter:
    # One line per flag, as clap prints them.
    return argparse.HelpFormatter(prog, max_help_position=28, width=10_000)


def _ensemble(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", metavar="<SCENE>", help="The scene: a TOML file, or a built-in "
                   "name (`stochpore scenes` lists them).")
    # A count of 0 passes to the plan, which names the scene key (ensemble.paths = 0).
    p.add_argument("--paths", metavar="<N>", type=_flag("a number of paths", 0, 1),
                   help="Paths to simulate (a whole number >= 1; 1e5 is accepted) [default: "
                   "the scene's ensemble.paths, 1000 if it gives none].")
    p.add_argument("--seed", metavar="<N>", type=_flag("a seed", 0),
                   help="Seed of the noise (a whole number >= 0): the same seed gives the "
                   "same tables [default: the scene's ensemble.seed, 1 if it gives none].")
    p.add_argument("--threads", metavar="<N>", type=_flag("a number of threads", 1),
                   help="Worker threads (a whole number >= 1) [default: all cores].")
    p.add_argument("--chunk", metavar="<N>", type=_flag("a number of paths per work item", 0, 1),
                   help="Most paths per parallel work item (>= 1; smaller runs split finer "
                   "so every thread has work) [default: the scene's ensemble.chunk, 1024].")


def parser() -> argparse.ArgumentParser:
    from . import __version__

    top = _Parser(prog="stochpore", formatter_class=_formatter,
                  description="Stochastic pore-collapse ensembles (SI units)")
    top.add_argument("-V", "--version", action="version", version=f"stochpore {__version__}")
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", formatter_class=_formatter, help="Run a scene (a TOML file "
                         "or a built-in name) and print or write its tables.")
    _ensemble(run)
    run.add_argument("--out", metavar="<FILE>", help="Output file: .csv, .parquet or .json "
                     "[default: print a summary].")
    run.add_argument("-q", "--quiet", action="store_true",
                     help="No progress bar and no summary.")
    run.add_argument("--checkpoint", metavar="<FILE>", help="Save the run's accumulators to "
                     "FILE now and then (atomically) and when it ends.")
    run.add_argument("--checkpoint-every", metavar="<SECS>", type=_seconds,
                     help="Least seconds between two checkpoint saves (a number >= 0) "
                     "[default: 60].")
    run.add_argument("--resume", action="store_true", help="Continue from the checkpoint "
                     "FILE (to --paths, which may exceed its paths).")
    sweep = sub.add_parser("sweep", formatter_class=_formatter, help="Run a scene over every "
                           "combination of --set values; one tidy table.")
    _ensemble(sweep)
    sweep.add_argument("--set", metavar="<KEY=V1,V2>", action="append", required=True,
                       help="A dotted scene key and its values: --set loading.P=1e9,2e9 "
                       "(repeatable).")
    sweep.add_argument("--out", metavar="<FILE>", help="Output file: .csv, .parquet or .json "
                       "[default: CSV on stdout].")
    sweep.add_argument("--table", default="moments", choices=["moments", "events", "histograms"],
                       help="Which table of each run.")
    sweep.add_argument("-q", "--quiet", action="store_true")
    check = sub.add_parser("check", formatter_class=_formatter,
                           help="Validate a scene and print its plan.")
    _ensemble(check)
    check.add_argument("--json", action="store_true", help="Print the plan as JSON.")
    scenes = sub.add_parser("scenes", help="List the built-in scenes, or `scenes show NAME`.")
    show = scenes.add_subparsers(dest="action").add_parser("show", help="Print a built-in "
                                                           "scene's TOML.")
    show.add_argument("name")
    sub.add_parser("materials", help="List the built-in materials and their sources.")
    bench = sub.add_parser("bench", add_help=False, help="The package's benchmarks against "
                           "numpy: `bench throughput` (python -m stochpore.bench), `bench "
                           "work-precision SCENE` (error against wall time per solver), "
                           "`bench mlmc SCENE` (MLMC against single-level runs per RMSE) or "
                           "`bench thermal SCENE` (a hot-spot ensemble at equal error); "
                           "`--help` after the kind lists its options.")
    bench.add_argument("kind", choices=["throughput", "work-precision", "mlmc", "thermal"])
    bench.add_argument("args", nargs=argparse.REMAINDER)
    return top


def _format(out: str | None) -> str | None:
    if out is None:
        return None
    fmt = FORMATS.get(Path(out).suffix.lower())
    if fmt is None:
        from .errors import SceneError

        raise SceneError(f"--out = {out}: the output format comes from the suffix: .csv, "
                         f".parquet or .json")
    return fmt


def _scene(a: argparse.Namespace) -> Any:
    """The scene of the command. A count of 0 is the scene key's to refuse, as in the
    Rust CLI, so that the message names ``ensemble.paths`` or ``ensemble.chunk``."""
    from ._scene import as_scene

    scene = as_scene(a.scene)
    zero = {k: 0 for k in ("paths", "chunk") if getattr(a, k) == 0}
    return scene.replace(ensemble=zero) if zero else scene


def _write_table(frame: Any, path: str, fmt: str) -> None:
    if fmt == "json":
        from ._result import json_columns

        Path(path).write_text(json.dumps(json_columns(frame)), encoding="utf-8")
    elif fmt == "csv":
        frame.write_csv(path)
    else:
        frame.write_parquet(path)


def _run(a: argparse.Namespace) -> None:
    from ._run import execute

    _format(a.out)
    for flag, given in (("--resume", a.resume or None),
                        ("--checkpoint-every", a.checkpoint_every)):
        if given is not None and a.checkpoint is None:
            raise UsageError(f"{flag} needs --checkpoint <FILE>")
    res, summary = execute(_scene(a), paths=a.paths, seed=a.seed, threads=a.threads,
                           progress=not a.quiet, chunk=a.chunk, checkpoint=a.checkpoint,
                           checkpoint_every=60.0 if a.checkpoint_every is None
                           else a.checkpoint_every, resume=a.resume,
                           summary=None if a.quiet or a.out else a.scene)
    if not a.quiet:
        for w in res.plan.get("warnings", []):
            print(f"stochpore: warning: {w}", file=sys.stderr)
    if a.out:
        files = res.write(a.out)
        if not a.quiet:
            for f in files:
                print(f"wrote {f}", file=sys.stderr)
    elif summary:
        print(summary, end="")


def _sweep(a: argparse.Namespace) -> None:
    from . import _native
    from .sweep import sweep

    fmt = _format(a.out)
    axes = [_native.sweep_axis(s) for s in a.set]
    table = sweep(_scene(a), axes, paths=a.paths, seed=a.seed, threads=a.threads,
                  table=a.table, progress=not a.quiet)
    if a.out and fmt:
        _write_table(table, a.out, fmt)
        if not a.quiet:
            print(f"wrote {a.out} ({table.height} rows)", file=sys.stderr)
    else:
        print(table.write_csv(), end="")


def _check(a: argparse.Namespace) -> None:
    scene = _scene(a)
    if a.json:
        print(json.dumps(scene.plan(paths=a.paths, seed=a.seed, threads=a.threads,
                                    chunk=a.chunk), indent=2))
    else:
        print(scene.describe(paths=a.paths, threads=a.threads), end="")


def _dispatch(a: argparse.Namespace) -> int:
    from . import _native

    if a.command == "run":
        _run(a)
    elif a.command == "sweep":
        _sweep(a)
    elif a.command == "check":
        _check(a)
    elif a.command == "scenes" and a.action == "show":
        print(_native.builtin_scene_toml(a.name), end="")
    elif a.command == "scenes":
        for name, summary in _native.builtin_scenes():
            print(f"{name:<12} {summary}")
    elif a.command == "materials":
        print(_native.materials_table(), end="")
    elif a.kind == "thermal":
        from .thermal_bench import main as thermal_main

        return thermal_main(a.args)
    elif a.kind == "mlmc":
        from .mlmc_bench import main as mlmc_main

        return mlmc_main(a.args)
    elif a.kind == "work-precision":
        # The package exports a function of the module's name: import the module.
        from .work_precision import main as work_precision_main

        return work_precision_main(a.args)
    else:
        from .bench import main as bench_main

        return bench_main(a.args)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv`` (without the program name); returns the exit
    code (and exits with it when ``argv`` is None, as the console script)."""
    from .errors import SimulationError

    args = list(sys.argv[1:] if argv is None else argv)
    sub = next((x for x in args[:1] if not x.startswith("-")), None)
    try:
        code = _dispatch(parser().parse_args(args))
    except SystemExit as e:  # --help and --version
        code = e.code if isinstance(e.code, int) else EXIT_OK
    except UsageError as e:
        where = f"stochpore {sub} --help" if sub else "stochpore --help"
        print(f"stochpore: error: {e} (see `{where}`)", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("stochpore: interrupted", file=sys.stderr)
        code = EXIT_INTERRUPTED
    except SimulationError as e:
        print(f"stochpore: error: {e}", file=sys.stderr)
        code = EXIT_FAILURE
    except (ValueError, FileNotFoundError, PermissionError) as e:
        print(f"stochpore: error: {e}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except OSError as e:
        print(f"stochpore: error: {e}", file=sys.stderr)
        code = EXIT_FAILURE
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
