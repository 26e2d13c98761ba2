"""Work-precision reports: error against wall time for each solver, measured
on one shared Brownian sample.

Errors are paired. Every engine run that measures an error uses
``brownian = "tree"``, so all steps, tolerances and solvers integrate the same
Brownian path of each (seed, path index); adaptive steps refine that tree below
their base steps. Errors are against a reference run on those paths (by default
Heun at the finest step over 8), so the standard error of a weak error is that
of a mean of per-path differences, far below the spread of the ensemble.

Wall times are those of production runs: the same solver, step and paths with
the fast sequential Brownian stream and no per-path output, timed apart.

The numpy Euler-Maruyama baseline (:mod:`stochpore.baselines.pore`) integrates the
same scheme on the same grid as the engine's ``euler`` (the two agree to
rounding without noise), but draws its own normals. Its rows carry its own,
unpaired weak errors; its discretization bias at a step is the engine Euler's
paired one at that step, which is what :func:`speedup` uses.

Command line::

    stochpore bench work-precision iso-bench --t 1e-9 --target 1e-3 --plot wp.png
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from . import _args
from ._run import run
from ._scene import Scene, as_scene

COLUMNS = [
    "solver", "dt", "rtol", "steps", "rejected", "threads", "wall_s", "strong_error",
    "strong_sem", "mean_error", "mean_sem", "std_error", "std_sem", "mean_rel", "std_rel",
]


# Step-control keys a run sets itself: a scene's own (hmx-hotspot asks for adaptive
# steps) must not leak into a fixed-step row, or into a tolerance row's settings.
_STEP_CONTROL = ("adaptive", "rtol", "atol", "dt_min", "dt_max", "richardson")


def _setup(scene: Scene, solver: dict[str, Any], t: float, var: str, paths: int,
           sample: bool) -> Scene:
    out: dict[str, Any] = {"t_end": t, "times": 2, "variables": [var],
                           "sample_paths": paths if sample else 0, "histogram_bins": 0,
                           "profiles": False}
    d = scene.to_dict()
    kept = {k: v for k, v in d.get("solver", {}).items() if k not in _STEP_CONTROL}
    d["solver"] = {**kept, **solver}
    return Scene.from_dict(d).replace(output=out, ensemble={"paths": paths})


def _solver(method: str, dt: float, rtol: float | None, brownian: str) -> dict[str, Any]:
    s: dict[str, Any] = {"method": method, "dt": dt, "brownian": brownian,
                         "adaptive": rtol is not None}
    if rtol is not None:
        s["rtol"] = rtol
    return s


def _values(scene: Scene, solver: dict[str, Any], t: float, var: str, paths: int, seed: int,
            threads: int | None) -> tuple[np.ndarray, float, float]:
    """Per-path values of `var` at time t (path order), and steps and
    rejections per path (mean), on tree paths."""
    sc = _setup(scene, {**solver, "brownian": "tree"}, t, var, paths, True)
    res = run(sc, paths=paths, seed=seed, threads=threads, progress=False)
    p = res.paths.filter((pl.col("t") == t) & (pl.col("variable") == var)).sort("path")
    steps = res.diagnostics["steps"]
    if steps is None:
        return p["value"].to_numpy(), float(res.plan["steps"]), 0.0
    return p["value"].to_numpy(), steps["accepted_mean"], steps["rejected_mean"]


def _wall(scene: Scene, solver: dict[str, Any], t: float, var: str, paths: int, seed: int,
          threads: int | None) -> float:
    """Wall time (s) of the production run: stream Brownian, no per-path output."""
    sc = _setup(scene, {**solver, "brownian": "stream"}, t, var, paths, False)
    start = time.perf_counter()
    run(sc, paths=paths, seed=seed, threads=threads, progress=False)
    return time.perf_counter() - start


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
    rtols: Sequence[float] = (),
    adaptive: Sequence[str] = ("platen15",),
    adaptive_dt: float | None = None,
    richardson: Sequence[str] = (),
) -> pl.DataFrame:
    """Error against cost for each solver and step (and tolerance).

    Parameters
    ----------
    scene : a Scene or a built-in name.
    solvers : engine methods to measure at the fixed steps ``dts``.
    dts : steps (s) to try; default the scene's dt times 1, 1/2, 1/4, 1/8.
    paths, seed : the shared sample (every run sees the same Brownian paths).
    t : the time (s) the errors are taken at; default the scene's t_end.
    variable : the output variable compared (default the pore radius ``a``, m).
    reference : (method, dt) of the reference run; default heun at min(dts) / 8.
    threads : engine threads (default: all cores).
    baseline : also run the numpy Euler-Maruyama baseline at each dt (default: for
        isothermal scenes with ``variable = "a"``).
    plot : write a log-log plot of |error| against wall time to this PNG.
    rtols : relative tolerances of adaptive runs (``solver.adaptive = true``) of
        each method in ``adaptive``, with base step ``adaptive_dt`` (s; default
        the largest of ``dts``).
    richardson : methods also run with ``solver.richardson = true`` at each dt
        (rows ``METHOD-richardson``: the extrapolated mean and std; no strong
        error, as the combination is not a path).

    Returns
    -------
    polars.DataFrame with one row per (solver, dt or rtol): ``steps`` per path
    (mean over paths for adaptive rows) and ``rejected`` steps, ``wall_s`` of the
    production run, ``strong_error`` = mean |x - x_ref| and ``strong_sem``,
    ``mean_error`` = mean(x) - mean(x_ref) and ``mean_sem``, ``std_error`` =
    std(x) - std(x_ref) and ``std_sem`` (all in the variable's unit), and
    ``mean_rel`` / ``std_rel``, the weak errors relative to the reference mean
    and std. Adaptive rows are named ``METHOD-adaptive`` and carry ``rtol``.
    """
    paths = _args.count("paths", paths, minimum=2)
    seed = _args.seed(seed, default="seed 1")
    seed = 1 if seed is None else seed
    threads = _args.threads(threads)
    if not isinstance(scene, Scene):
        scene = as_scene(scene)
    d = scene.to_dict()
    t = float(t if t is not None else d["output"]["t_end"])
    dts = list(dts) if dts is not None else [d["solver"]["dt"] / 2**k for k in range(4)]
    if not dts or any(not (dt > 0 and math.isfinite(dt)) for dt in dts):
        raise ValueError(f"work_precision: dts = {dts!r}: steps must be finite and > 0 (s)")
    if any(not (0 < r < 1) for r in rtols):
        raise ValueError(f"work_precision: rtols = {list(rtols)!r}: each must be in (0, 1)")
    ref_method, ref_dt = reference or ("heun", min(dts) / 8)
    x_ref, _, _ = _values(scene, _solver(ref_method, ref_dt, None, "tree"), t, variable,
                          paths, seed, threads)
    m_ref, s_ref = float(x_ref.mean()), float(x_ref.std(ddof=1))
    runs = [(m, dt, None) for m in solvers for dt in dts]
    base_dt = adaptive_dt if adaptive_dt is not None else max(dts)
    runs += [(m, base_dt, r) for m in adaptive for r in rtols]
    rows: list[dict[str, Any]] = []
    for method, dt, rtol in runs:
        solver = _solver(method, dt, rtol, "tree")
        x, steps, rejected = _values(scene, solver, t, variable, paths, seed, threads)
        wall = _wall(scene, solver, t, variable, paths, seed, threads)
        diff = x - x_ref
        std_e, std_se = _std_diff(x, x_ref)
        rows.append({
            "solver": method if rtol is None else f"{method}-adaptive", "dt": dt,
            "rtol": rtol, "steps": steps, "rejected": rejected,
            "threads": threads or 0, "wall_s": wall,
            "strong_error": float(np.abs(diff).mean()),
            "strong_sem": float(np.abs(diff).std(ddof=1) / math.sqrt(paths)),
            "mean_error": float(diff.mean()),
            "mean_sem": float(diff.std(ddof=1) / math.sqrt(paths)),
            "std_error": std_e, "std_sem": std_se,
        })
    for method in richardson:
        for dt in dts:
            rows.append(_richardson_row(scene, method, dt, t, variable, paths, seed, threads,
                                        x_ref))
    isothermal = not d.get("physics", {}).get("thermal", False)
    if baseline if baseline is not None else (isothermal and variable == "a"):
        rows.extend(_baseline_rows(scene, dts, t, paths, seed, m_ref, s_ref))
    table = pl.DataFrame(rows, schema_overrides={"rtol": pl.Float64}).with_columns(
        (pl.col("mean_error") / m_ref).alias("mean_rel"),
        (pl.col("std_error") / s_ref).alias("std_rel"),
    ).select(COLUMNS)
    if plot is not None:
        plot_work_precision(table, plot)
    return table


def _richardson_row(scene: Scene, method: str, dt: float, t: float, var: str, paths: int,
                    seed: int, threads: int | None, x_ref: np.ndarray) -> dict[str, Any]:
    """Errors of the extrapolated moments 2 m(dt/2) - m(dt), sqrt(2 v(dt/2) - v(dt)),
    from the two tree runs (paired with each other and the reference)."""
    xf, nf, _ = _values(scene, _solver(method, dt / 2, None, "tree"), t, var, paths, seed,
                        threads)
    xc, nc, _ = _values(scene, _solver(method, dt, None, "tree"), t, var, paths, seed, threads)
    z = 2 * xf - xc
    std_ext = math.sqrt(max(2 * xf.var(ddof=1) - xc.var(ddof=1), 0.0))
    wall = _wall(scene, {**_solver(method, dt, None, "stream"), "richardson": True}, t, var,
                 paths, seed, threads)
    diff = z - x_ref
    return {
        "solver": f"{method}-richardson", "dt": dt, "rtol": None, "steps": nf + nc,
        "rejected": 0.0, "threads": threads or 0, "wall_s": wall,
        "strong_error": float("nan"), "strong_sem": float("nan"),
        "mean_error": float(diff.mean()), "mean_sem": float(diff.std(ddof=1) / math.sqrt(paths)),
        "std_error": std_ext - float(x_ref.std(ddof=1)), "std_sem": _std_diff(z, x_ref)[1],
    }


def _baseline_rows(scene: Scene, dts: Sequence[float], t: float, paths: int, seed: int,
                   m_ref: float, s_ref: float) -> list[dict[str, Any]]:
    from .baselines.pore import simulate_numpy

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
            "solver": "numpy-euler", "dt": dt, "rtol": None, "steps": float(r.steps),
            "rejected": 0.0, "threads": 1, "wall_s": wall,
            "strong_error": float("nan"), "strong_sem": float("nan"),
            "mean_error": m - m_ref, "mean_sem": math.hypot(s / math.sqrt(paths), se_ref_m),
            "std_error": s - s_ref,
            "std_sem": math.hypot(s, s_ref) / math.sqrt(2 * (paths - 1)),
        })
    return rows


def _meets(row: dict[str, Any], target: float) -> bool:
    """Both relative weak errors within the target, by more than 2 of their
    standard errors (a row whose error the sample cannot resolve is not
    counted as meeting it)."""
    m_se = row["mean_sem"] / abs(row["mean_error"] / row["mean_rel"]) if row["mean_rel"] else 0.0
    s_se = row["std_sem"] / abs(row["std_error"] / row["std_rel"]) if row["std_rel"] else 0.0
    return (abs(row["mean_rel"]) + 2 * m_se <= target
            and abs(row["std_rel"]) + 2 * s_se <= target)


def speedup(table: pl.DataFrame, target: float) -> dict[str, Any]:
    """The cheapest engine row whose relative weak errors of the mean and the std
    are within ``target``, against the numpy baseline reaching the same target.

    numpy's bias at a step is that of the engine's ``euler`` at the same step
    (the same scheme on the same grid; its own rows are too noisy to resolve a
    bias of 1e-3): the baseline's time is its wall time at the largest step at
    which engine Euler meets the target. Returns the two rows' solver, dt, rtol
    and wall time and the ratio numpy / best (None where no row meets it).
    """
    rows = table.filter(pl.col("solver") != "numpy-euler").to_dicts()
    good = [r for r in rows if _meets(r, target)]
    best = min(good, key=lambda r: r["wall_s"]) if good else None
    euler_ok = [r["dt"] for r in rows if r["solver"] == "euler" and _meets(r, target)]
    numpy_rows = table.filter(pl.col("solver") == "numpy-euler")
    numpy = None
    if euler_ok:
        hit = numpy_rows.filter(pl.col("dt") == max(euler_ok))
        numpy = hit.to_dicts()[0] if hit.height else None
    ratio = numpy["wall_s"] / best["wall_s"] if (best and numpy) else None
    return {"target": target, "best": best, "numpy": numpy, "speedup": ratio}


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


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="stochpore bench work-precision",
        description="Error against wall time per solver on one shared Brownian sample, "
                    "with the numpy Euler-Maruyama baseline in the same run.")
    p.add_argument("scene", help="a scene file or a built-in name")
    p.add_argument("--solvers", default="euler,heun,platen15",
                   help="fixed-step methods, comma-separated (default euler,heun,platen15)")
    p.add_argument("--dts", type=_args.cli_floats, default=None,
                   help="steps in s, comma-separated (default the scene's dt x 1, 1/2, 1/4, 1/8)")
    p.add_argument("--rtols", type=_args.cli_floats, default=[],
                   help="tolerances of adaptive runs, comma-separated")
    p.add_argument("--adaptive", default="platen15",
                   help="methods run adaptively at each --rtols (default platen15)")
    p.add_argument("--adaptive-dt", type=float, default=None,
                   help="base step of the adaptive runs (s; default the largest of --dts)")
    p.add_argument("--richardson", default="",
                   help="methods also run with Richardson extrapolation at each --dts")
    p.add_argument("--paths", type=int, default=4000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--t", type=float, default=None, help="time of the errors (s)")
    p.add_argument("--variable", default="a")
    p.add_argument("--reference", default=None, help="METHOD:DT of the reference run")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--no-baseline", action="store_true", help="skip the numpy baseline")
    p.add_argument("--target", type=float, default=None,
                   help="report the speedup over numpy at this relative weak error")
    p.add_argument("--out", default=None, help="write the table (.csv or .parquet)")
    p.add_argument("--plot", default=None, help="write the log-log plot (PNG)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from .errors import SceneError

    try:
        scene = Scene.load(args.scene) if os.path.exists(args.scene) else Scene.builtin(
            args.scene)
        ref = None
        if args.reference:
            m, _, dt = args.reference.partition(":")
            ref = (m, float(dt))
        table = work_precision(
            scene, solvers=[s for s in args.solvers.split(",") if s], dts=args.dts,
            paths=args.paths, seed=args.seed, t=args.t, variable=args.variable,
            reference=ref, threads=args.threads, baseline=False if args.no_baseline else None,
            plot=args.plot, rtols=args.rtols,
            adaptive=[s for s in args.adaptive.split(",") if s], adaptive_dt=args.adaptive_dt,
            richardson=[s for s in args.richardson.split(",") if s])
    except (SceneError, ValueError, FileNotFoundError) as e:
        print(f"stochpore bench work-precision: {e}", file=sys.stderr)
        return 2
    with pl.Config(tbl_rows=-1, tbl_cols=-1, tbl_width_chars=200, fmt_float="mixed"):
        print(table.select("solver", "dt", "rtol", "steps", "wall_s", "strong_error",
                           "mean_rel", "mean_sem", "std_rel", "std_sem"))
    if args.out:
        out = Path(args.out)
        table.write_parquet(out) if out.suffix == ".parquet" else table.write_csv(out)
    if args.target is not None:
        s = speedup(table, args.target)
        b, n = s["best"], s["numpy"]
        if b is None:
            print(f"no engine row reaches relative weak error {args.target:g}")
        else:
            tol = f", rtol {b['rtol']:g}" if b["rtol"] is not None else ""
            print(f"best at {args.target:g}: {b['solver']} dt {b['dt']:g} s{tol}, "
                  f"{b['steps']:.0f} steps/path, {b['wall_s']:.3f} s")
        if n is None:
            print("numpy: engine euler (the same scheme) meets the target at none of the dts; "
                  "add smaller --dts")
        else:
            print(f"numpy euler at dt {n['dt']:g} s (where engine euler's bias meets it): "
                  f"{n['wall_s']:.3f} s")
        if s["speedup"] is not None:
            print(f"speedup over numpy at equal weak error: {s['speedup']:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
