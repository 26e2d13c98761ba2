"""Benchmark: stochpore against the numpy and numba baselines on the same scene.

Run it as ``python -m stochpore.bench`` or as a script path::

    python -m stochpore.bench --paths 100000 --threads 1 2 --repeat 3

All implementations integrate the same model with the same scheme on the same step
grid (see :mod:`stochpore.baselines.pore` and :mod:`stochpore.baselines.pore_numba`,
the latter with numba's ``prange`` at each ``--threads`` count; it needs
``pip install stochpore[bench]`` and is left out without numba), in one process, one
after the other. Each is timed ``--repeat`` times and the best time is reported. Cost is
counted in path-steps (paths x steps); ``speed-up`` is the numpy time per path-step over
the implementation's. stochpore also computes skewness, kurtosis, min/max and quantile
sketches of the scene's variables, which the baselines do not: this favours them slightly.

The same run then times the engine on a flow scene (``--flow-scene``, default j2-creep:
ns per path-step) and a thermal scene (``--thermal-scene``, default hmx-hotspot, fixed
steps of the scene's dt so the step count is known: ns per path-step and per point-step,
a point being one of the temperature grid's nodes, ``shells`` in the plan), at each
``--threads`` count. These rows have no baseline; they track the engine's own speed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

import stochpore


def _load_baseline() -> Any:
    """The baseline module beside this file (also when run as a plain script)."""
    if __package__:
        from .baselines import pore

        return pore
    import importlib.util

    name = "_stochpore_bench_baseline"
    if name in sys.modules:
        return sys.modules[name]
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "baselines", "pore.py")
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict[str, Any]:
    info: dict[str, Any] = {
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "numpy": np.__version__,
        "stochpore": stochpore.__version__,
        # The copy the isothermal kernel runs (AVX-512, AVX2 or the baseline).
        "simd": "{} x{}".format(*stochpore.simd_level()),
    }
    if hasattr(os, "sched_getaffinity"):
        info["cpus_available"] = len(os.sched_getaffinity(0))
    if hasattr(os, "getloadavg"):
        info["load_average"] = [round(x, 2) for x in os.getloadavg()]
    return info


def _best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _numba_rows(scene_dict: dict[str, Any], paths: int, args: Any) -> list[dict[str, Any]]:
    """The numba baseline at each thread count (none without numba, or for a scene it
    does not cover)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return []
    from stochpore.baselines import pore_numba

    try:
        # Compile (not timed).
        pore_numba.simulate_numba(scene_dict, paths=64, seed=args.seed)
    except ValueError as e:
        print(f"numba: {e}; no numba rows", file=sys.stderr)
        return []
    rows = []
    for k in args.threads:
        pore_numba.set_threads(k)
        sec, res = _best(
            lambda: pore_numba.simulate_numba(scene_dict, paths=paths, seed=args.seed),
            args.repeat,
        )
        rows.append({"implementation": "numba", "threads": k, "paths": int(res.paths),
                     "steps": int(res.steps), "seconds": sec})
    return rows


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="stochpore bench throughput",
        description="Time stochpore against a vectorised numpy Euler-Maruyama baseline.",
    )
    p.add_argument("--scene", default="iso-bench", help="built-in name or TOML path")
    p.add_argument("--paths", type=int, default=100_000, help="stochpore paths")
    p.add_argument(
        "--numpy-paths",
        type=int,
        default=None,
        help="numpy paths (default: --paths; the cost per path-step is flat above ~1e4)",
    )
    length = p.add_mutually_exclusive_group()
    length.add_argument(
        "--steps", type=int, default=None, help="run to t_end = steps * dt (default: the scene's)"
    )
    length.add_argument("--t-end", type=float, default=None, help="shorten t_end (s)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="stochpore threads")
    p.add_argument("--repeat", type=int, default=3, help="timings per case; the best is kept")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--json", metavar="FILE", default=None, help="write the figures as JSON")
    p.add_argument("--flow-scene", default="j2-creep", help="flow scene of the model rows")
    p.add_argument("--flow-paths", type=int, default=2000, help="paths of the flow rows")
    p.add_argument("--thermal-scene", default="hmx-hotspot",
                   help="thermal scene of the model rows")
    p.add_argument("--thermal-paths", type=int, default=64, help="paths of the thermal rows")
    p.add_argument("--thermal-steps", type=int, default=1000,
                   help="fixed steps of the thermal rows (t_end = steps * dt)")
    p.add_argument("--no-models", action="store_true",
                   help="leave out the flow and thermal rows")
    return p


def _scene(name: str) -> Any:
    return stochpore.Scene.load(name) if os.path.exists(name) else stochpore.Scene.builtin(name)


def _model_rows(args: Any) -> list[dict[str, Any]]:
    """The engine alone on the flow and the thermal scene, per thread count."""
    thermal = _scene(args.thermal_scene)
    dt = thermal.to_dict()["solver"]["dt"]
    thermal = thermal.replace(solver={"adaptive": False},
                              output={"t_end": args.thermal_steps * dt})
    cases = [(args.flow_scene, _scene(args.flow_scene), args.flow_paths),
             (args.thermal_scene, thermal, args.thermal_paths)]
    rows = []
    for name, scene, paths in cases:
        stochpore.run(scene, paths=8, seed=args.seed, threads=1, progress=False)
        for k in args.threads:
            sec, res = _best(
                lambda k=k, scene=scene, paths=paths: stochpore.run(
                    scene, paths=paths, seed=args.seed, threads=k, progress=False
                ),
                args.repeat,
            )
            plan = res.plan
            path_steps = int(plan["paths"]) * int(plan["steps"])
            row = {"scene": name, "threads": k, "paths": int(plan["paths"]),
                   "steps": int(plan["steps"]), "seconds": sec,
                   "ns_per_path_step": sec / path_steps * 1e9}
            if "shells" in plan:
                row["points"] = int(plan["shells"])
                row["ns_per_point_step"] = row["ns_per_path_step"] / row["points"]
            rows.append(row)
    return rows


def _print_model_rows(rows: list[dict[str, Any]]) -> None:
    print()
    print(f"{'scene':<15}{'threads':>8}{'paths':>8}{'steps':>8}{'points':>8}{'seconds':>10}"
          f"{'ns/path-step':>14}{'ns/point-step':>15}")
    for r in rows:
        points = f"{r['points']:>8}" if "points" in r else f"{'':>8}"
        per_point = (f"{r['ns_per_point_step']:>15.2f}" if "ns_per_point_step" in r
                     else f"{'':>15}")
        print(f"{r['scene']:<15}{r['threads']:>8}{r['paths']:>8}{r['steps']:>8}{points}"
              f"{r['seconds']:>10.3f}{r['ns_per_path_step']:>14.1f}{per_point}")


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    counts = (("paths", args.paths), ("repeat", args.repeat), ("flow-paths", args.flow_paths),
              ("thermal-paths", args.thermal_paths), ("thermal-steps", args.thermal_steps))
    bad = [(f"--{name}", v) for name, v in counts if v < 1] + [
        ("--threads", k) for k in args.threads if k < 1]
    if args.numpy_paths is not None and args.numpy_paths < 1:
        bad.append(("--numpy-paths", args.numpy_paths))
    if bad:
        print("bench: " + "; ".join(f"{n} = {v}: must be a whole number >= 1" for n, v in bad),
              file=sys.stderr)
        return 2
    if not 0 <= args.seed < 2**64:
        print(f"bench: --seed = {args.seed}: must be a whole number from 0 to 2^64 - 1",
              file=sys.stderr)
        return 2
    baseline = _load_baseline()

    scene = (
        stochpore.Scene.load(args.scene)
        if os.path.exists(args.scene)
        else stochpore.Scene.builtin(args.scene)
    )
    if args.steps is not None:
        scene = scene.replace(output={"t_end": args.steps * scene.to_dict()["solver"]["dt"]})
    elif args.t_end is not None:
        scene = scene.replace(output={"t_end": args.t_end})
    scene_dict = scene.to_dict()
    np_paths = args.numpy_paths if args.numpy_paths is not None else args.paths

    info = machine_info()
    print("machine: " + ", ".join(f"{k} {v}" for k, v in info.items()))
    solver = scene_dict["solver"]
    print(
        f"scene: {args.scene}, {solver['method']}, dt {solver['dt']:g} s, "
        f"t_end {scene_dict['output']['t_end']:g} s, best of {args.repeat}"
    )

    # Warm-up (page faults, thread pool start), not timed.
    stochpore.run(scene, paths=64, seed=args.seed, threads=1, progress=False)

    rows: list[dict[str, Any]] = []
    steps = None
    for k in args.threads:
        sec, res = _best(
            lambda k=k: stochpore.run(
                scene, paths=args.paths, seed=args.seed, threads=k, progress=False
            ),
            args.repeat,
        )
        steps = int(res.plan["steps"])
        paths = int(res.plan["paths"])
        rows.append({"implementation": "stochpore", "threads": k, "paths": paths,
                     "steps": steps, "seconds": sec})
    sec, bres = _best(
        lambda: baseline.simulate_numpy(scene_dict, paths=np_paths, seed=args.seed), args.repeat
    )
    if steps is not None and bres.steps != steps:
        print(f"bench: step grids differ (stochpore {steps}, numpy {bres.steps})",
              file=sys.stderr)
        return 1
    numba_rows = _numba_rows(scene_dict, np_paths, args)
    rows += numba_rows
    rows.append({"implementation": "numpy", "threads": 1, "paths": int(bres.paths),
                 "steps": int(bres.steps), "seconds": sec})

    for r in rows:
        r["path_steps"] = r["paths"] * r["steps"]
        r["ns_per_path_step"] = r["seconds"] / r["path_steps"] * 1e9
    ref = rows[-1]["ns_per_path_step"]
    for r in rows:
        r["speedup_vs_numpy"] = ref / r["ns_per_path_step"]

    head = ("implementation", "threads", "paths", "path-steps", "seconds", "ns/path-step",
            "speed-up vs numpy")
    print()
    print(f"{head[0]:<15}{head[1]:>8}{head[2]:>10}{head[3]:>13}{head[4]:>10}"
          f"{head[5]:>14}{head[6]:>19}")
    for r in rows:
        print(f"{r['implementation']:<15}{r['threads']:>8}{r['paths']:>10}"
              f"{r['path_steps']:>13.3e}{r['seconds']:>10.3f}{r['ns_per_path_step']:>14.2f}"
              f"{r['speedup_vs_numpy']:>18.2f}x")

    sp = [r for r in rows if r["implementation"] == "stochpore"]
    pick = next((r for r in sp if r["threads"] == 2), max(sp, key=lambda r: r["threads"]))
    ratio = pick["speedup_vs_numpy"]
    print()
    print(f"ratio, stochpore on {pick['threads']} thread(s) to numpy: {ratio:.2f}x "
          f"({'faster' if ratio >= 1 else 'slower'} per path-step)")
    vs_numba = None
    same = [r for r in rows if r["implementation"] == "numba" and r["threads"] == pick["threads"]]
    if same:
        vs_numba = same[0]["ns_per_path_step"] / pick["ns_per_path_step"]
        print(f"ratio, stochpore to numba, both on {pick['threads']} thread(s): {vs_numba:.2f}x")
    elif not numba_rows:
        print("numba: not installed, no numba rows (pip install stochpore[bench])")

    model_rows = [] if args.no_models else _model_rows(args)
    if model_rows:
        _print_model_rows(model_rows)

    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"machine": info, "scene": args.scene, "scene_dict": scene_dict,
                       "repeat": args.repeat, "rows": rows, "model_rows": model_rows,
                       "ratio_vs_numpy": {"threads": pick["threads"], "speedup": ratio},
                       "ratio_vs_numba": vs_numba},
                      f, indent=2)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
