"""The thermal benchmark: the cost of a noisy hot-spot ensemble at equal error.

Each row is one way to compute mean and 0.95 quantile of T_surface at the scene's
output times:

* ``nodes``: the engine's Gauss-Legendre field (``physics.shells = "auto"``) on
  adaptive steps: for base steps of 1, 4 and 16 times the scene's ``solver.dt``,
  rtol is tightened until the error meets the target, the cheapest of those is kept,
  and its shells are then loosened (``spatial_rtol`` 2 target) if the error allows;
* ``cells``: the old piecewise-constant cells on the same steps, doubling the count
  until the error meets the target;
* ``engine-fixed`` ``cells``: those cells on fixed-step Heun, the way thermal scenes
  ran before adaptive steps became their default, halving the step until the target;
* ``numpy``: :mod:`stochpore.baselines.thermal`, the same model vectorised over
  paths and points (fixed-step Heun).

Errors cover space and time discretisation and are paired: every engine run uses
``brownian = "tree"`` with the same seed, so each integrates the same Brownian path
per path index, and the error is the largest relative gap over output times to a
reference run (128 nodes, rtol 1e-6) on those paths. The numpy baseline draws its own
normals; its discretisation error at a fixed step is that of the engine's fixed-step
Heun with the same field at that step (measured here, paired), and its wall time at
the step that meets the target is extrapolated from its measured cost per
path-step (marked ``extrapolated``).

Wall times are of runs on ``paths`` paths, scaled linearly to ``--per`` paths (both
engines and numpy cost the same per path).

Command line::

    stochpore bench thermal hmx-hotspot --paths 256 --target 1e-3
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import polars as pl

from . import _args
from ._run import run
from ._scene import Scene, as_scene

COLUMNS = ["method", "discretization", "points", "rtol", "dt", "wall_s", "wall_per_s",
           "mean_error", "q95_error", "meets", "extrapolated"]

REFERENCE_POINTS = 128
REFERENCE_RTOL = 1e-6


def _setup(scene: Scene, paths: int, seed: int, physics: dict[str, Any],
           solver: dict[str, Any]) -> Scene:
    return scene.replace(
        physics=physics,
        solver={"brownian": "tree", **solver},
        ensemble={"paths": paths, "seed": seed},
        output={"variables": ["T_surface"], "quantiles": [0.95], "sample_paths": 0,
                "histogram_bins": 0, "profiles": False, "quantile_accuracy": 1e-4},
    )


def _series(res: Any) -> tuple[np.ndarray, np.ndarray]:
    m = res.moments.filter(pl.col("variable") == "T_surface").sort("t")
    return m["mean"].to_numpy(), m["q95"].to_numpy()


def _timed(scene: Scene, threads: int | None) -> tuple[Any, float]:
    # The plan first: the auto-shells pilots run once per physics and are
    # memoised, so the timed run pays for the ensemble alone, as a long run would.
    # Short runs are repeated (best of up to 3) against the shared machine's noise.
    scene.plan(threads=threads)
    best, spent, res = math.inf, 0.0, None
    while res is None or (spent < 2.0 and spent < 3 * best):
        start = time.perf_counter()
        res = run(scene, threads=threads, progress=False)
        wall = time.perf_counter() - start
        best, spent = min(best, wall), spent + wall
    return res, best


def bench_thermal(
    scene: Scene | str = "hmx-hotspot",
    paths: int = 256,
    target: float = 1e-3,
    seed: int = 11,
    threads: int | None = None,
    per: int = 10_000,
    numpy_paths: int = 64,
    numpy_steps: int = 200,
) -> pl.DataFrame:
    """Cost at equal error of the noisy thermal ensemble; see the module's doc.

    Parameters
    ----------
    scene : a thermal scene (step loading, constant uniform noise) or a built-in name.
    paths : paths of every engine run (the errors are paired, so few suffice).
    target : relative error to meet on mean and q95 of T_surface at every output time.
    per : wall times are reported per this many paths (``wall_per_s``).
    numpy_paths, numpy_steps : size of the numpy timing run.

    Returns one row per configuration tried (columns :data:`COLUMNS`); ``meets``
    marks those that meet the target (the ratios take the cheapest of each method).
    """
    sc = as_scene(scene)
    base_dt = float(sc.to_dict()["solver"]["dt"])
    ref, _ = _timed(_setup(sc, paths, seed, {"shells": REFERENCE_POINTS,
                                             "discretization": "nodes"},
                           {"adaptive": True, "rtol": REFERENCE_RTOL, "dt": base_dt}),
                    threads)
    ref_mean, ref_q95 = _series(ref)
    keep = np.abs(ref_mean) > 0

    def errors(res: Any) -> tuple[float, float]:
        mean, q95 = _series(res)
        return (float(np.max(np.abs(mean - ref_mean)[keep] / np.abs(ref_mean[keep]))),
                float(np.max(np.abs(q95 - ref_q95)[keep] / np.abs(ref_q95[keep]))))

    rows: list[dict[str, Any]] = []

    def row(method: str, disc: str, points: int, rtol: float | None, dt: float,
            wall: float, err: tuple[float, float], extrapolated: bool = False) -> bool:
        meets = max(err) <= target
        rows.append({"method": method, "discretization": disc, "points": points,
                     "rtol": rtol, "dt": dt, "wall_s": wall,
                     "wall_per_s": wall * per / paths, "mean_error": err[0],
                     "q95_error": err[1], "meets": meets, "extrapolated": extrapolated})
        return meets

    # The new field on adaptive steps: the base step (the largest the controller
    # takes) is widened and rtol tightened until the error meets the target, and the
    # cheapest setting that meets it is kept; then its shells are loosened as far as
    # the target allows (auto shells at spatial_rtol = target / 2, then 2 target).
    def nodes(spatial_rtol: float, rtol: float, dt: float) -> tuple[bool, float, Any]:
        s = _setup(sc, paths, seed, {"shells": "auto", "spatial_rtol": spatial_rtol,
                                     "discretization": "nodes"},
                   {"adaptive": True, "rtol": rtol, "dt": dt})
        res, wall = _timed(s, threads)
        points = int(res.plan["shells"])
        return row("engine", "nodes", points, rtol, dt, wall, errors(res)), wall, res

    best: tuple[float, float, float] | None = None  # (wall, rtol, dt)
    for factor in (1, 4, 16):
        dt = base_dt * factor
        for rtol in (1e-3, 3e-4, 1e-4, 3e-5, 1e-5):
            meets, wall, _ = nodes(0.5 * target, rtol, dt)
            if meets:
                if best is None or wall < best[0]:
                    best = (wall, rtol, dt)
                break
    nodes_rtol, nodes_dt = (best[1], best[2]) if best else (1e-5, base_dt)
    if best is not None:
        nodes(2.0 * target, nodes_rtol, nodes_dt)
    # The old cells on the same steps, doubling until the error meets the target.
    for n in (32, 64, 128, 256, 512, 1024, 2048, 4096):
        s = _setup(sc, paths, seed, {"shells": n, "discretization": "cells"},
                   {"adaptive": True, "rtol": nodes_rtol, "dt": nodes_dt})
        res, wall = _timed(s, threads)
        if row("engine", "cells", n, nodes_rtol, nodes_dt, wall, errors(res)):
            break
    # The old cells as thermal scenes ran before adaptive steps were their default:
    # fixed-step Heun, halving the step until the target; the cells double only
    # where halving stalls (the spatial error then dominates).
    cells_n = int(rows[-1]["points"])
    fixed_done = False
    for n in (cells_n, 2 * cells_n):
        last = math.inf
        for k in range(7):
            dt = base_dt / 2**k
            s = _setup(sc, paths, seed, {"shells": n, "discretization": "cells"},
                       {"adaptive": False, "dt": dt})
            res, wall = _timed(s, threads)
            err = errors(res)
            fixed_done = row("engine-fixed", "cells", n, None, dt, wall, err)
            if fixed_done or max(err) > 0.7 * last:
                break
            last = max(err)
        if fixed_done:
            break
    # numpy: the fixed step that meets the target, by the engine's paired fixed-step
    # Heun on the same field; then its own cost per path-step at that step.
    from .baselines.thermal import simulate_thermal_numpy

    cheapest = min((r for r in rows if r["discretization"] == "nodes" and r["meets"]),
                   key=lambda r: r["wall_s"], default=rows[0])
    points = int(cheapest["points"]) - 1  # without the surface node
    dt, err = base_dt, (math.inf, math.inf)
    for _ in range(8):
        s = _setup(sc, paths, seed, {"shells": points, "discretization": "nodes"},
                   {"adaptive": False, "dt": dt})
        res, _ = _timed(s, threads)
        err = errors(res)
        if max(err) <= target:
            break
        dt *= 0.5
    start = time.perf_counter()
    nb = simulate_thermal_numpy(sc.to_dict(), paths=numpy_paths, seed=seed, points=points,
                                dt=dt, max_steps=numpy_steps)
    per_path_step = (time.perf_counter() - start) / (numpy_paths * nb.steps)
    t_end = float(sc.to_dict()["output"]["t_end"])
    wall = per_path_step * paths * math.ceil(t_end / dt)
    row("numpy", "nodes", nb.points, None, dt, wall, err, extrapolated=True)
    return pl.DataFrame(rows, schema={c: None for c in COLUMNS}, orient="row")


def _ratio(df: pl.DataFrame, method: str, disc: str) -> float | None:
    best = df.filter((pl.col("method") == method) & (pl.col("discretization") == disc)
                     & pl.col("meets"))
    new = df.filter((pl.col("method") == "engine") & (pl.col("discretization") == "nodes")
                    & pl.col("meets"))
    if best.is_empty() or new.is_empty():
        return None
    return float(best["wall_s"].min()) / float(new["wall_s"].min())


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="stochpore bench thermal",
                                description="Cost of a noisy hot-spot ensemble at equal "
                                "error: the nodal field, the old cells and numpy.")
    p.add_argument("scene", nargs="?", default="hmx-hotspot")
    p.add_argument("--paths", type=_args.cli_count, default=256)
    p.add_argument("--target", type=float, default=1e-3)
    p.add_argument("--seed", type=_args.cli_count, default=11)
    p.add_argument("--threads", type=_args.cli_count, default=None)
    p.add_argument("--per", type=_args.cli_count, default=10_000)
    a = p.parse_args(argv)
    df = bench_thermal(a.scene, paths=a.paths, target=a.target, seed=a.seed,
                       threads=a.threads, per=a.per)
    with pl.Config(tbl_rows=-1, tbl_cols=-1, fmt_float="mixed", tbl_width_chars=200):
        print(df)
    names = {("cells", "engine"): "old cells on the same adaptive steps",
             ("cells", "engine-fixed"): "old cells on fixed steps",
             ("nodes", "numpy"): "numpy (extrapolated)"}
    for (disc, method), name in names.items():
        r = _ratio(df, method, disc)
        print(f"nodes vs {name} at error <= {a.target:g}: "
              + (f"{r:.1f}x faster" if r is not None else "target not met"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
