"""Benchmark of the flow model: stochpore at 1 and 2 threads against the numpy
baseline (:mod:`stochpore.baselines.flow`), measured side by side in one run.

    python -m stochpore.flow_bench --paths 20000 --repeat 3

Both integrate the built-in ``j2-creep`` scene (J2 Perzyna creep under constant
stress, deviatoric noise, Euler-Maruyama) on the same step grid. Cost is counted in
path-steps (paths x steps); the best of ``--repeat`` timings is reported. stochpore
also streams skewness, kurtosis, min/max, quantile sketches, the work-window
statistics and their histograms, which the baseline does not: this favours numpy.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

import stochpore

from . import _args
from .baselines import flow as flow_baseline


def _best(fn: Any, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m stochpore.flow_bench", description=__doc__)
    ap.add_argument("--scene", default="j2-creep", help="built-in name or TOML path")
    ap.add_argument("--paths", type=_args.cli_count, default=20000)
    ap.add_argument("--numpy-paths", type=_args.cli_count, default=None,
                    help="paths for the numpy run (default: --paths)")
    ap.add_argument("--threads", type=_args.cli_count, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=_args.cli_count, default=3)
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    a = ap.parse_args(argv)
    scene = (stochpore.Scene.load(a.scene) if a.scene.endswith(".toml")
             else stochpore.Scene.builtin(a.scene))
    plan = scene.plan(paths=a.paths)
    steps = plan["steps"]
    d = scene.to_dict()
    np_paths = a.numpy_paths or a.paths
    t_np = _best(lambda: flow_baseline.simulate_flow_numpy(d, np_paths, seed=1), a.repeat)
    rate_np = np_paths * steps / t_np
    rows: list[dict[str, Any]] = [
        {"impl": "numpy", "threads": 1, "paths": np_paths, "seconds": t_np,
         "path_steps_per_s": rate_np, "ratio_vs_numpy": 1.0}
    ]
    for th in a.threads:
        t = _best(lambda th=th: stochpore.run(scene, paths=a.paths, threads=th, progress=False),
                  a.repeat)
        rate = a.paths * steps / t
        rows.append({"impl": "stochpore", "threads": th, "paths": a.paths, "seconds": t,
                     "path_steps_per_s": rate, "ratio_vs_numpy": rate / rate_np})
    if a.json:
        print(json.dumps({"scene": a.scene, "steps": steps, "rows": rows}, indent=2))
    else:
        print(f"flow benchmark: scene {a.scene}, {steps} steps per path")
        print(f"{'impl':<10} {'threads':>7} {'paths':>8} {'seconds':>9} "
              f"{'path-steps/s':>14} {'vs numpy':>9}")
        for r in rows:
            print(f"{r['impl']:<10} {r['threads']:>7} {r['paths']:>8} {r['seconds']:>9.3f} "
                  f"{r['path_steps_per_s']:>14.4e} {r['ratio_vs_numpy']:>9.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
