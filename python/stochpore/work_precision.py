"""Work-precision reports: error against wall time for each solver, measured
on one shared Brownian sample.

Every engine run uses ``brownian = "tree"``, so all dt and all solvers integrate
the same Brownian path of each (seed, path index). Errors are against a
reference run on those paths (the finest dt over 8, by default with ``heun``),
so they are paired: the standard error of a weak error is that of a mean of
per-path differences, far below the spread of the ensemble itself.

The numpy Euler-Maruyama baseline (:mod:`stochpore.baseline`) draws its own
normals, so its rows have no strong error and their weak errors carry the
unpaired standard error.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from ._run import run
from ._scene import Scene

COLUMNS = [
    "solver", "dt", "steps", "threads", "wall_s", "strong_error", "strong_sem",
    "mean_error", "mean_sem", "std_error", "std_sem", "mean_rel", "std_rel",
]


def _values(scene: Scene, method: str, dt: float, t: float, var: str, paths: int, seed: int,
            threads: int | None) -> tuple[np.ndarray, float, int]:
    """Per-path values of `var` at time t (path order), wall time (s), steps."""
    sc = scene.replace(
        solver={"method": method, "dt": dt, "brownian": "tree"},
        output={"t_end": t, "times": 2, "variables": [var], "sample_paths": paths,
                "histogram_bins": 0, "profiles": False},
    )
    start = time.perf_counter()
    res = run(sc, paths=paths, seed=seed, threads=threads, progress=False)
    wall = time.perf_counter() - start
    p = res.paths.filter((pl.col("t") == t) & (pl.col("variable") == var)).sort("path")
    return p["value"].to_numpy(), wall, int(res.plan["steps"])


def _std_diff(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """std(x) - std(y) and its standard error, paired (delta method on the
    per-path squared deviations)."""
    n = len(x)
    sx, sy = x.std(ddof=1), y.std(ddof=1)
    u, w = (x - x.mean()) ** 2, (y - y.mean()) ** 2
    se_var = (u - w).std(ddof=1) / math.sqrt(n)
    return float(sx - sy), float(se_var / (sx + sy)) if sx + sy > 0 else float("nan")


def work_precision(
    scene: Scene | str,
    solvers: Sequence[str] = ("euler", "heun", "implicit"),
    dts: Sequence[float] | None = None,
    paths: int = 1000,
    seed: int = 1,
    t: float | None = None,
    variable: str = "a",
    reference: tuple[str, float] | None = None,
    threads: int | None = None,
    baseline: bool | None = None,
    plot: str | Path | None = None,
) -> pl.DataFrame:
    """Error against cost for each solver and step.

    Parameters
    ----------
    scene : a Scene or a built-in name.
    solvers : engine methods to measure.
    dts : steps (s) to try; default the scene's dt times 1, 1/2, 1/4, 1/8.
    paths, seed : the shared sample (every run sees the same Brownian paths).
    t : the time (s) the errors are taken at; default the scene's t_end.
    variable : the output variable compared (default the pore radius ``a``, m).
    reference : (method, dt) of the reference run; default heun at min(dts) / 8.
    threads : engine threads (default: all cores).
    baseline : also run the numpy Euler-Maruyama baseline at each dt (default: for
        isothermal scenes with ``variable = "a"``).
    plot : write a log-log plot of |error| against wall time to this PNG.

    Returns
    -------
    polars.DataFrame with one row per (solver, dt): ``steps`` per path, ``wall_s``,
    ``strong_error`` = mean |x - x_ref| and ``strong_sem``, ``mean_error`` =
    mean(x) - mean(x_ref) and ``mean_sem``, ``std_error`` = std(x) - std(x_ref) and
    ``std_sem`` (all in the variable's unit), and ``mean_rel`` / ``std_rel``, the
    weak errors relative to the reference mean and std.
    """
    if not isinstance(scene, Scene):
        scene = Scene.builtin(scene)
    d = scene.to_dict()
    t = float(t if t is not None else d["output"]["t_end"])
    dts = list(dts) if dts is not None else [d["solver"]["dt"] / 2**k for k in range(4)]
    if not dts or any(not (dt > 0 and math.isfinite(dt)) for dt in dts):
        raise ValueError(f"work_precision: dts = {dts!r}: steps must be finite and > 0 (s)")
    ref_method, ref_dt = reference or ("heun", min(dts) / 8)
    x_ref, _, _ = _values(scene, ref_method, ref_dt, t, variable, paths, seed, threads)
    m_ref, s_ref = float(x_ref.mean()), float(x_ref.std(ddof=1))
    rows: list[dict[str, Any]] = []
    for method in solvers:
        for dt in dts:
            x, wall, steps = _values(scene, method, dt, t, variable, paths, seed, threads)
            diff = x - x_ref
            std_e, std_se = _std_diff(x, x_ref)
            rows.append({
                "solver": method, "dt": dt, "steps": steps,
                "threads": threads or 0, "wall_s": wall,
                "strong_error": float(np.abs(diff).mean()),
                "strong_sem": float(np.abs(diff).std(ddof=1) / math.sqrt(paths)),
                "mean_error": float(diff.mean()),
                "mean_sem": float(diff.std(ddof=1) / math.sqrt(paths)),
                "std_error": std_e, "std_sem": std_se,
            })
    isothermal = not d.get("physics", {}).get("thermal", False)
    if baseline if baseline is not None else (isothermal and variable == "a"):
        rows.extend(_baseline_rows(scene, dts, t, paths, seed, m_ref, s_ref))
    table = pl.DataFrame(rows).with_columns(
        (pl.col("mean_error") / m_ref).alias("mean_rel"),
        (pl.col("std_error") / s_ref).alias("std_rel"),
    ).select(COLUMNS)
    if plot is not None:
        plot_work_precision(table, plot)
    return table


def _baseline_rows(scene: Scene, dts: Sequence[float], t: float, paths: int, seed: int,
                   m_ref: float, s_ref: float) -> list[dict[str, Any]]:
    from .baseline import simulate_numpy

    rows = []
    se_ref_m = s_ref / math.sqrt(paths)
    for dt in dts:
        d = scene.replace(solver={"method": "euler", "dt": dt},
                          output={"t_end": t, "times": 2}).to_dict()
        start = time.perf_counter()
        r = simulate_numpy(d, paths=paths, seed=seed, record=False)
        wall = time.perf_counter() - start
        m, s = float(r.mean_a[-1]), math.sqrt(float(r.var_a[-1]))
        rows.append({
            "solver": "numpy-euler", "dt": dt, "steps": r.steps, "threads": 1, "wall_s": wall,
            "strong_error": float("nan"), "strong_sem": float("nan"),
            "mean_error": m - m_ref, "mean_sem": math.hypot(s / math.sqrt(paths), se_ref_m),
            "std_error": s - s_ref,
            "std_sem": math.hypot(s, s_ref) / math.sqrt(2 * (paths - 1)),
        })
    return rows


def plot_work_precision(table: pl.DataFrame, path: str | Path) -> Path:
    """Log-log |error| against wall time, one line per solver, for the strong
    error and the weak errors of the mean and the std. Writes a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (col, se, title) in zip(axes, [
        ("strong_error", "strong_sem", "strong error  E|x - x_ref|"),
        ("mean_error", "mean_sem", "weak error of the mean"),
        ("std_error", "std_sem", "weak error of the std"),
    ], strict=True):
        for i, (name, g) in enumerate(table.group_by("solver", maintain_order=True)):
            g = g.filter(pl.col(col).is_not_nan()).sort("wall_s")
            if g.height == 0:
                continue
            err = g[col].abs().to_numpy()
            ax.errorbar(g["wall_s"].to_numpy(), err, yerr=g[se].to_numpy(), marker="o",
                        capsize=2, color=f"C{i}", label=str(name[0]))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s)")
        ax.set_title(title, fontsize="medium")
        ax.legend(fontsize="small")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
