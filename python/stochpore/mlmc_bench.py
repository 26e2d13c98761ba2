"""Cost against error of multilevel Monte Carlo, side by side with the best single-level
engine runs and the numpy Euler baseline (``python -m stochpore.mlmc_bench SCENE``, or
``stochpore bench mlmc SCENE``).

For each target RMSE eps (relative to the quantity) on the mean and std of one
variable at one time:

- ``mlmc``: the engine's MLMC estimator (``[ensemble] estimator = "mlmc"``), timed.
- ``euler`` and ``heun+richardson``: single-level engine runs that meet the same RMSE:
  the paths N make the standard errors of mean and std <= eps / sqrt 2 (N = 2 var /
  eps^2, and (kurt + 2) var / (2 eps_std^2) for the std), the step t / 2^k keeps the
  weak bias <= eps / sqrt 2 (k >= bias_k0: no step coarser than the measured ones).
  Euler's bias is measured here on coupled tree paths (t/32, t/64, t/128 by default)
  with its fitted order; heun + Richardson's step is the work-precision
  benchmark's (16 ps at 1e-3, README) scaled with its weak order 2.
  With ``single=("euler", "heun")`` plain heun is a candidate too, its bias measured
  the same way (the right choice where heun's weak bias is already small at coarse
  steps, as on thermal scenes before collapse).
- ``numpy-euler``: :func:`stochpore.baselines.pore.simulate_numpy` at Euler's step, on
  isothermal scenes (the baseline's model); omitted on others.

A run that would take longer than the budget is timed on fewer paths and scaled
linearly in paths (``extrapolated`` = True). The reference is the MLMC run at the
smallest eps. Times are wall seconds on the same machine in one process; speed-ups are
ratios of those.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from . import _args
from ._run import run
from ._scene import Scene, as_scene

__all__ = ["mlmc_bench", "plot_mlmc_bench", "main"]


def _cell(res: Any, var: str, t: float, col: str) -> float:
    m = res.moments.filter((pl.col("variable") == var)
                           & ((pl.col("t") - t).abs() <= 1e-9 * abs(t)))
    return float(m[col][0])


def _timed(scene: Scene, threads: int | None, **kw: Any) -> tuple[Any, float]:
    start = time.perf_counter()
    res = run(scene, progress=False, threads=threads, **kw)
    return res, time.perf_counter() - start


def _bias_model(base: Scene, solver: dict[str, Any], k0: int, var: str, t: float,
                threads: int | None, paths: int,
                batches: int = 8) -> tuple[float, float, float, float]:
    """A single-level solver's weak bias of the mean from three runs at t/2^k0, t/2^(k0+1)
    and t/2^(k0+2) on the same Brownian paths (the tree: halving dt refines the same
    path), so their differences D_1, D_2 are resolved far below the paths' spread:
    order p = log2(D_1 / D_2) and bias(dt_1) = D_1 / (1 - 2^-p). ``batches`` seeds give
    the standard error. Returns (dt_1, |bias(dt_1)|, its sem, p)."""
    dts = [t / 2 ** (k0 + i) for i in range(3)]
    diffs = []
    for b in range(batches):
        m = []
        for dt in dts:
            r, _ = _timed(base.replace(solver={**solver, "dt": dt, "brownian": "tree"},
                                       ensemble={"paths": paths // batches,
                                                 "seed": 1000 + b}), threads)
            m.append(_cell(r, var, t, "mean"))
        diffs.append((m[0] - m[1], m[1] - m[2]))
    d = np.array(diffs)
    d1, d2 = d.mean(axis=0)
    se1 = d[:, 0].std(ddof=1) / math.sqrt(batches)
    p = math.log2(d1 / d2) if d1 * d2 > 0 and abs(d2) > 2 * d[:, 1].std(ddof=1) / math.sqrt(
        batches) else 1.0
    p = min(max(p, 0.5), 3.0)
    scale = 1.0 / (1.0 - 2.0**-p)
    return dts[0], abs(d1) * scale, se1 * scale, p


def _step_for(model: tuple[float, float, float, float], want: float, t: float) -> float:
    """The largest t / 2^k, no coarser than dt_1, whose modelled bias b_1 (dt / dt_1)^p
    is <= want. Steps above dt_1 were not measured: before the asymptotic range the
    bias can cross zero (Euler under dry friction on examples/hotspot-weak-noisy.toml
    is 2e-5 at t/16 but 3e-3 at t/8), so the power law is not extrapolated there."""
    dt1, b1, _, p = model
    dt = dt1 * (want / max(b1, 1e-300)) ** (1.0 / p)
    return min(dt1, t / 2.0 ** max(1, math.ceil(math.log2(t / dt))))


def _richardson_step(e: float, t: float, dt_at_1e3: float) -> float:
    """heun + Richardson's step for relative RMSE e: ``dt_at_1e3`` (the step the
    work-precision benchmark measured to meet 1e-3 on mean and std) scaled with the
    extrapolation's weak order 2, as the largest t / 2^k (k >= 2) not above it.
    Resolving that bias here would need more paths than the runs it sizes (its
    coupled differences at 125 ps carry ~4e-4 relative noise at 2^17 paths)."""
    dt = dt_at_1e3 * math.sqrt(e / 1e-3)
    return t / 2.0 ** max(2, math.ceil(math.log2(t / dt)))


def _paths_needed(var: float, kurt: float, eps_m: float, eps_s: float, std: bool) -> int:
    n = 2 * var / eps_m**2
    if std:
        n = max(n, (kurt + 2) * var / (2 * eps_s**2))
    return max(64, math.ceil(n))


def _engine_row(scene: Scene, solver: dict[str, Any], paths: int, steps: float,
                threads: int | None, budget: float, ns_step: float) -> dict[str, Any]:
    """Time `paths` paths (or a fraction of them, scaled, past the budget)."""
    predicted = paths * steps * ns_step * 1e-9
    run_paths = paths if predicted <= budget else max(4096, int(paths * budget / predicted))
    run_paths = min(run_paths, paths)
    _, wall = _timed(scene.replace(solver=solver, ensemble={"paths": run_paths}), threads)
    return {"wall_s": wall * paths / run_paths, "extrapolated": run_paths < paths}


def mlmc_bench(
    scene: Scene | str = "iso-bench",
    eps: Sequence[float] = (1e-2, 3e-3, 1e-3),
    t: float = 1e-9,
    variable: str = "a",
    std: bool = True,
    level0_dt: float = 1e-10,
    mlmc_method: str = "heun",
    rh_dt_at_1e3: float = 16e-12,
    threads: int | None = None,
    budget_s: float = 60.0,
    numpy_budget_s: float = 20.0,
    seed: int = 1,
    single: Sequence[str] = ("euler",),
    bias_k0: int = 5,
) -> pl.DataFrame:
    """Wall time (s) per target RMSE ``eps`` (relative; on the mean, and with ``std``
    the std, of ``variable`` at time ``t`` (s)) of MLMC, the best single-level engine
    runs and the numpy Euler baseline; see the module text for how each is sized.
    Returns one row per (eps, method): ``dt`` (s), ``paths``, ``steps`` (per path),
    ``wall_s``, ``extrapolated``, ``speedup`` (that method's wall time over MLMC's).
    ``single``: the plain single-level schemes ("euler", "heun") whose weak bias is
    measured at t/2^bias_k0, t/2^(bias_k0+1), t/2^(bias_k0+2) and which are timed beside
    heun + Richardson."""
    bad = [m for m in single if m not in ("euler", "heun")]
    if bad or not single:
        raise ValueError(f"single = {list(single)!r}: a non-empty list of 'euler', 'heun'")
    base = as_scene(scene).replace(output={"t_end": t, "times": 2, "sample_paths": 0},
                                   ensemble={"seed": seed})
    eps = sorted(eps, reverse=True)
    moments = ["mean", "std"] if std else ["mean"]
    rows: list[dict[str, Any]] = []
    ml_runs = {}
    for e in eps:
        sc = base.replace(solver={"method": mlmc_method},
                          ensemble={"estimator": "mlmc", "rmse": e, "mlmc_target": [variable],
                                    "mlmc_times": [t], "mlmc_moments": moments,
                                    "level0_dt": level0_dt})
        res, wall = _timed(sc, threads)
        d = res.diagnostics["mlmc"]
        ml_runs[e] = res
        rows.append({"eps": e, "method": "mlmc", "dt": level0_dt / 2 ** (d["levels"] - 1),
                     "paths": d["samples"], "steps": d["path_steps"] / d["samples"],
                     "wall_s": wall, "extrapolated": False, "levels": d["levels"],
                     "alpha": d["alpha"], "alpha_bias": d["alpha_bias"], "beta": d["beta"],
                     "gamma": d["gamma"]})
    ref = ml_runs[eps[-1]]
    m_ref, s_ref = _cell(ref, variable, t, "mean"), _cell(ref, variable, t, "std")
    # Kurtosis and the engine's cost per path-step from a plain Euler pilot.
    pilot_dt = level0_dt / 4
    pilot, wall = _timed(base.replace(solver={"method": "euler", "dt": pilot_dt},
                                      ensemble={"paths": 1 << 16}), threads)
    kurt = _cell(pilot, variable, t, "kurt")
    ns_step = wall * 1e9 / ((1 << 16) * t / pilot_dt)
    models = {m: _bias_model(base, {"method": m}, bias_k0, variable, t, threads, 1 << 15)
              for m in dict.fromkeys(["euler", *single])}
    euler = models["euler"]
    iso = str(base.plan()["variant"]).startswith("isothermal")
    from .baselines.pore import simulate_numpy

    numpy_ns: dict[float, float] = {}
    for e in eps:
        em, es = e * abs(m_ref), e * s_ref
        n = _paths_needed(s_ref**2, kurt, em, es, std)
        ml_wall = next(r["wall_s"] for r in rows if r["eps"] == e and r["method"] == "mlmc")
        dt_e = _step_for(euler, em / math.sqrt(2), t)
        dt_rh = _richardson_step(e, t, rh_dt_at_1e3)
        candidates = []
        for m in single:
            dt_m = _step_for(models[m], em / math.sqrt(2), t)
            candidates.append((m, {"method": m, "dt": dt_m}, dt_m, t / dt_m))
        candidates.append(("heun+richardson", {"method": "heun", "dt": dt_rh,
                                               "richardson": True}, dt_rh, 3 * t / dt_rh))
        for method, solver, dt, steps in candidates:
            timing = _engine_row(base, solver, n, steps, threads, budget_s,
                                 ns_step * (2 if "heun" in method else 1))
            rows.append({"eps": e, "method": method, "dt": dt, "paths": n, "steps": steps,
                         **timing})
        # numpy Euler at Euler's step: its cost per path-step measured once per step.
        d = base.replace(solver={"method": "euler", "dt": dt_e}).to_dict()
        if not iso:
            pass
        elif dt_e not in numpy_ns:
            probe = 2048
            start = time.perf_counter()
            simulate_numpy(d, paths=probe, seed=seed, record=False)
            numpy_ns[dt_e] = (time.perf_counter() - start) * 1e9 / (probe * t / dt_e)
        if iso:
            predicted = numpy_ns[dt_e] * 1e-9 * n * t / dt_e
            if predicted <= numpy_budget_s:
                start = time.perf_counter()
                simulate_numpy(d, paths=n, seed=seed, record=False)
                wall_np, extra = time.perf_counter() - start, False
            else:
                wall_np, extra = predicted, True
            rows.append({"eps": e, "method": "numpy-euler", "dt": dt_e, "paths": n,
                         "steps": t / dt_e, "wall_s": wall_np, "extrapolated": extra})
        for r in rows:
            if r["eps"] == e:
                r["speedup"] = r["wall_s"] / ml_wall
    table = pl.DataFrame(rows).with_columns(
        (pl.col("paths").cast(pl.Float64) * pl.col("steps")).alias("path_steps"))
    return table.with_columns(
        pl.lit(euler[3]).alias("euler_order"),
        pl.lit(euler[1] / abs(m_ref)).alias("euler_bias_at_t_32"),
        pl.lit(models[single[-1]][3]).alias(f"{single[-1]}_order"),
    )


def slopes(table: pl.DataFrame, column: str = "wall_s") -> dict[str, float]:
    """Per method, the least-squares slope of log(column) against log(eps)."""
    out = {}
    for (method,), g in table.group_by("method", maintain_order=True):
        if g.height >= 2:
            out[str(method)] = float(np.polyfit(np.log(g["eps"].to_numpy()),
                                                np.log(g[column].to_numpy()), 1)[0])
    return out


def plot_mlmc_bench(table: pl.DataFrame, path: str | Path, title: str = "") -> Path:
    """Log-log wall time against eps per method, with the fitted slopes in the legend;
    extrapolated points are hollow."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    fits = slopes(table)
    for i, (method, g) in enumerate(table.group_by("method", maintain_order=True)):
        g = g.sort("eps")
        c = f"C{i}"
        ax.loglog(g["eps"], g["wall_s"], "-", color=c,
                  label=f"{method[0]} (slope {fits.get(str(method[0]), float('nan')):.2f})")
        for e, w, x in g.select("eps", "wall_s", "extrapolated").iter_rows():
            ax.loglog([e], [w], "o", color=c, mfc="none" if x else c)
    ax.invert_xaxis()
    ax.set_xlabel("target RMSE eps (relative)")
    ax.set_ylabel("wall time (s)")
    ax.set_title(title or "cost against error (hollow: extrapolated)")
    ax.legend(fontsize="small")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="stochpore bench mlmc", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", nargs="?", default="iso-bench")
    p.add_argument("--eps", type=_args.cli_floats, default=[1e-2, 3e-3, 1e-3],
                   help="target relative RMSEs, comma-separated")
    p.add_argument("--t", type=float, default=1e-9, help="time of the target cell (s)")
    p.add_argument("--variable", default="a")
    p.add_argument("--mean-only", action="store_true", help="target the mean only")
    p.add_argument("--level0-dt", type=float, default=1e-10, help="MLMC level-0 step (s)")
    p.add_argument("--mlmc-method", default="heun", help="the MLMC levels' scheme")
    p.add_argument("--rh-dt", type=float, default=16e-12,
                   help="heun + Richardson's step at eps = 1e-3 (s)")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--budget", type=float, default=60.0,
                   help="longest engine run timed in full (s); longer ones are scaled")
    p.add_argument("--numpy-budget", type=float, default=20.0)
    p.add_argument("--single", type=lambda v: v.split(","), default=["euler"],
                   help="plain single-level schemes sized by their measured bias, "
                        "comma-separated (euler, heun)")
    p.add_argument("--bias-k0", type=int, default=5,
                   help="single-level bias measured at t/2^k0, t/2^(k0+1), t/2^(k0+2)")
    p.add_argument("--png", default=None, help="write the log-log plot here")
    a = p.parse_args(argv)
    table = mlmc_bench(a.scene, a.eps, a.t, a.variable, not a.mean_only, a.level0_dt,
                       a.mlmc_method, a.rh_dt, a.threads, a.budget, a.numpy_budget,
                       single=a.single, bias_k0=a.bias_k0)
    with pl.Config(tbl_rows=100, tbl_cols=20, tbl_width_chars=160):
        print(table.select("eps", "method", "dt", "paths", "steps", "path_steps", "wall_s",
                           "extrapolated", "speedup"))
    print("fitted slopes of log wall against log eps:",
          ", ".join(f"{k} {v:.2f}" for k, v in slopes(table).items()))
    print("fitted slopes of log path-steps against log eps:",
          ", ".join(f"{k} {v:.2f}" for k, v in slopes(table, "path_steps").items()))
    row = table.row(0, named=True)
    for r in table.filter(pl.col("method") == "mlmc").iter_rows(named=True):
        print(f"mlmc at eps {r['eps']:g}: {r['levels']} levels, fitted alpha {r['alpha']:.2f} "
              f"(bias test {r['alpha_bias']:.2f}), beta {r['beta']:.2f}, gamma {r['gamma']:.2f}")
    print(f"euler bias at t/32: {row['euler_bias_at_t_32']:.2e} relative, fitted order "
          f"{row['euler_order']:.2f}; heun+richardson step: {a.rh_dt:g} s at 1e-3, "
          f"scaled as eps^(1/2)")
    e = min(a.eps)
    last = table.filter(pl.col("eps") == e)
    for m in last["method"].to_list():
        if m == "mlmc":
            continue
        r = last.filter(pl.col("method") == m).row(0, named=True)
        mark = " (extrapolated)" if r["extrapolated"] else ""
        print(f"eps {e:g}: MLMC is {r['speedup']:.1f}x faster than {m}{mark}")
    engine = last.filter(~pl.col("method").is_in(["mlmc", "numpy-euler"]))
    best = engine.sort("wall_s").row(0, named=True)
    print(f"eps {e:g}: best single level is {best['method']} (dt {best['dt']:.3e} s, "
          f"{best['paths']} paths, {best['wall_s']:.3g} s): MLMC is {best['speedup']:.1f}x "
          f"faster")
    if a.png:
        print(f"wrote {plot_mlmc_bench(table, a.png, f'{a.scene}: {a.variable} at t = {a.t:g} s')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
