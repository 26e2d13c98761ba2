"""The MLMC bias test against pre-asymptotic levels (project issue 13): Euler levels
on a thermal pore before collapse decay much faster than Euler's weak order 1 at
coarse steps, and a bias extrapolated with the fitted alpha (about 3) stopped at 3
levels with a true bias above eps. With alpha capped at the scheme's weak order the
run meets its RMSE against a coupled-path oracle of its bias; the diagnostics report
the fit, the cap, Giles's consistency check and the kurtosis of Y_l."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import polars as pl
import stochpore

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
T = 3e-9
EPS = 1e-3


def precollapse(**solver: object) -> stochpore.Scene:
    return stochpore.Scene.load(EXAMPLES / "hotspot-precollapse.toml").replace(
        solver={"method": "euler", **solver},
        output={"t_end": T, "times": 2, "sample_paths": 0})


def mean_at(res: stochpore.Result) -> float:
    m = res.moments.filter((pl.col("variable") == "T_surface")
                           & ((pl.col("t") - T).abs() < 1e-15))
    return float(m["mean"][0])


def bias_oracle(dt: float, batches: int = 8, paths: int = 512) -> tuple[float, float]:
    """Euler's weak bias E T(dt) - E T(0) at step dt (s), with its standard error:
    the mean of T(dt) - T(dt/8) on the same tree paths (halving the step refines one
    Brownian path), in seeded batches for the error, times 8/7, the rest of the
    order-1 series sum_k c dt 2^-k beyond dt/8. The measured differences on this
    scene fall by 2.5-3 per halving at these steps, faster than order 1, so 8/7 does
    not understate the tail."""
    d = []
    for b in range(batches):
        m = [mean_at(stochpore.run(precollapse(dt=h, brownian="tree").replace(
            ensemble={"paths": paths, "seed": 500 + b}), threads=2, progress=False))
            for h in (dt, dt / 8)]
        d.append(m[0] - m[1])
    x = np.array(d) * 8 / 7
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(batches))


def test_euler_levels_meet_the_rmse_against_the_bias_oracle() -> None:
    sc = precollapse().replace(ensemble={
        "estimator": "mlmc", "rmse": EPS, "mlmc_target": ["T_surface"],
        "mlmc_times": [T], "level0_dt": 3.75e-10, "seed": 11})
    res = stochpore.run(sc, threads=2, progress=False)
    q = res.mlmc.filter(pl.col("moment") == "mean").row(0, named=True)
    levels = int(q["levels"])
    # The fit is reported as it is; the bias test used at most the weak order.
    assert q["weak_order"] == 1.0 and q["alpha_bias"] <= 1.0, q
    if q["alpha"] > 1.0:
        assert "exceeds the scheme's weak order 1" in q["notes"], q
    # The fitted alpha of 3 had stopped the run at 3 levels (t/32).
    assert levels >= 4, q
    dt_l = 3.75e-10 / 2 ** (levels - 1)
    bias, bias_se = bias_oracle(dt_l)
    # The RMSE the run promised, with the oracle's bias (less 4 of its standard
    # errors: the oracle's noise must not fail a run that meets its target).
    eps = q["eps"]
    got = math.hypot(q["se"], max(0.0, abs(bias) - 4 * bias_se))
    assert got <= eps, f"rmse {got:.3e} (se {q['se']:.2e}, oracle bias {bias:.2e} " \
        f"+- {bias_se:.1e}) > eps {eps:.3e} at {levels} levels"
    # And the oracle resolves the bias it checks: its error is well below eps.
    assert bias_se < 0.1 * eps, bias_se
    # The stop the fitted alpha gave (3 levels, t/32) misses the target by the
    # same measure, even granting the oracle 4 standard errors.
    old, old_se = bias_oracle(3.75e-10 / 4, paths=4096)
    assert math.hypot(q["se"], abs(old) - 4 * old_se) > eps, (old, old_se)


def test_diagnostics_report_consistency_and_kurtosis() -> None:
    sc = precollapse().replace(ensemble={
        "estimator": "mlmc", "rmse": 1e-2, "mlmc_target": ["T_surface"],
        "mlmc_times": [T], "level0_dt": 3.75e-10, "seed": 11})
    res = stochpore.run(sc, threads=2, progress=False)
    lv = res.levels.filter(pl.col("variable") == "T_surface")
    # Level 0 has no correction: no kurtosis and no check.
    k, c = lv["kurt_y"].to_numpy(), lv["consistency"].to_numpy()
    assert math.isnan(k[0]) and math.isnan(c[0])
    k, c = k[1:], c[1:]
    assert np.isfinite(k).all() and np.isfinite(c).all(), (k, c)
    # A kurtosis is at least 1 (Jensen); the levels of one coupled model pass
    # Giles's check (|E P_l - E P_(l-1) - E Y_l| within 3 standard errors).
    assert (k >= 1.0).all() and (c <= 1.0).all(), (k, c)
    q = res.mlmc.filter(pl.col("moment") == "mean").row(0, named=True)
    assert q["consistency"] == float(c.max()) and q["kurtosis"] == float(k.max())
    assert "consistency check fails" not in q["notes"]
