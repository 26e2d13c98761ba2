"""Multilevel Monte Carlo from Python: the RMSE target is honoured over 20 seeds
against independent references (iso-bench mean a at 0.6 and 1 ns, j2-creep mean W_p,
a noisy thermal scene's mean T_surface before collapse), agreement with a single-level
run at the finest step, bitwise tables across threads and chunks, the level table and
diagnostics, and key-named refusals (SceneError, CLI exit 2)."""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest
import stochpore
import stochpore.cli

EPS = 1e-2
SEEDS = range(1, 21)


def iso(**ens: object) -> stochpore.Scene:
    """iso-bench to 1 ns, outputs every 0.2 ns."""
    return stochpore.Scene.builtin("iso-bench").replace(
        output={"t_end": 1e-9, "times": 6}, ensemble=dict(ens))


def mlmc_iso(**kw: object) -> stochpore.Scene:
    return iso(estimator="mlmc", rmse=EPS, mlmc_target=["a"], mlmc_times=[0.6e-9, 1e-9],
               level0_dt=2.5e-11, **kw)


def cell(res: stochpore.Result, var: str, t: float, col: str = "mean") -> float:
    m = res.moments.filter((pl.col("variable") == var) & ((pl.col("t") - t).abs() < 1e-15))
    return float(m[col][0])


def observed_rmse(scene: stochpore.Scene, var: str, times: list[float],
                  ref: dict[float, float]) -> dict[float, float]:
    """sqrt(mean over SEEDS of (estimate - reference)^2), relative to |reference|."""
    est = {t: [] for t in times}
    for seed in SEEDS:
        res = stochpore.run(scene, seed=seed, threads=2, progress=False)
        for t in times:
            est[t].append(cell(res, var, t))
    return {t: math.sqrt(np.mean((np.array(est[t]) - ref[t]) ** 2)) / abs(ref[t])
            for t in times}


def test_rmse_is_honoured_on_iso_bench() -> None:
    # Reference: heun + Richardson at 8 ps (weak bias ~2e-4 relative: 16 ps gives
    # ~7e-4 and the extrapolation is second order) on 2^17 paths; its standard error
    # (~2.1e-3 relative) is stated below and allowed for.
    ref_scene = iso(paths=1 << 17, seed=12345).replace(
        solver={"method": "heun", "dt": 8e-12, "richardson": True})
    ref = stochpore.run(ref_scene, threads=2, progress=False)
    times = [0.6e-9, 1e-9]
    r = {t: cell(ref, "a", t) for t in times}
    ref_err = {t: cell(ref, "a", t, "sem") / abs(r[t]) for t in times}
    got = observed_rmse(mlmc_iso(), "a", times, r)
    for t in times:
        assert ref_err[t] < 0.25 * EPS
        limit = math.hypot(1.2 * EPS, 2 * ref_err[t])
        assert got[t] <= limit, f"a at {t}: observed RMSE {got[t]:.3e} > {limit:.3e}"


def test_rmse_is_honoured_on_j2_creep_work() -> None:
    # Stress control, H = 0, m = 1: lambda = (q - sigma_y)/(f_ref eta_v) = 0.02 1/s is
    # constant and sigma : n = q, so E W_p(t) = q lambda t exactly (the noise term is
    # an Ito integral of mean 0): the reference has no error.
    sc = stochpore.Scene.builtin("j2-creep").replace(
        output={"work_windows": []},
        ensemble={"estimator": "mlmc", "rmse": EPS, "mlmc_target": ["W_p"],
                  "mlmc_times": [5.0, 10.0], "level0_dt": 0.5})
    q, lam = 1.2e8, 0.02
    got = observed_rmse(sc, "W_p", [5.0, 10.0], {5.0: q * lam * 5.0, 10.0: q * lam * 10.0})
    for t, e in got.items():
        assert e <= 1.2 * EPS, f"W_p at {t}: observed RMSE {e:.3e}"


def thermal(**ens: object) -> stochpore.Scene:
    """hmx-hotspot with fixed steps, 8 shells and 3x its noise, to 3 ns (before any
    collapse: the first comes after about 4 ns)."""
    return stochpore.Scene.builtin("hmx-hotspot").replace(
        physics={"shells": 8}, noise={"sigma0": 1e5},
        solver={"adaptive": False, "dt": 2e-10},
        output={"t_end": 3e-9, "times": 4, "profiles": False, "sample_paths": 0},
        ensemble=dict(ens))


def test_rmse_is_honoured_on_thermal_surface_temperature() -> None:
    # Reference: heun at 2.5e-11 s (1/8 of level 0; MLMC's own bias estimate at that
    # step is < 1e-3 relative) on 16384 paths, its standard error stated and allowed for.
    ref = stochpore.run(thermal(paths=16384, seed=777).replace(
        solver={"method": "heun", "dt": 2.5e-11}), threads=2, progress=False)
    t = 3e-9
    r = cell(ref, "T_surface", t)
    ref_err = cell(ref, "T_surface", t, "sem") / r
    sc = thermal(estimator="mlmc", rmse=EPS, mlmc_target=["T_surface"], mlmc_times=[t],
                 level0_dt=2e-10)
    got = observed_rmse(sc, "T_surface", [t], {t: r})[t]
    assert ref_err < 0.3 * EPS
    limit = math.hypot(1.2 * EPS, 2 * ref_err)
    assert got <= limit, f"T_surface: observed RMSE {got:.3e} > {limit:.3e}"


def test_mean_agrees_with_single_level_at_the_finest_step() -> None:
    ml = stochpore.run(mlmc_iso(), threads=2, progress=False)
    finest = int(ml.levels["level"].max())  # type: ignore[arg-type]
    dt = 2.5e-11 / 2**finest
    sl = stochpore.run(iso(paths=40000, seed=99).replace(solver={"dt": dt}),
                       threads=2, progress=False)
    for t in (0.6e-9, 1e-9):
        d = cell(ml, "a", t) - cell(sl, "a", t)
        tol = 4 * math.hypot(cell(ml, "a", t, "sem"), cell(sl, "a", t, "sem"))
        assert abs(d) <= tol, f"a at {t}: {d:.3e} > {tol:.3e}"


def test_tables_bitwise_across_threads_and_chunks() -> None:
    a = stochpore.run(mlmc_iso(chunk=64), threads=1, progress=False)
    b = stochpore.run(mlmc_iso(chunk=4096), threads=2, progress=False)
    for name in ("moments", "events", "levels", "mlmc"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.columns == y.columns
        for c in x.columns:
            if x[c].dtype == pl.Float64:
                assert (x[c].fill_null(-1.0).to_numpy().view(np.uint64)
                        == y[c].fill_null(-1.0).to_numpy().view(np.uint64)).all(), (name, c)
            else:
                assert x[c].to_list() == y[c].to_list(), (name, c)


def test_level_table_diagnostics_and_plot(tmp_path) -> None:
    res = stochpore.run(mlmc_iso(mlmc_moments=["mean", "std"]), threads=2, progress=False)
    lv = res.levels
    assert set(lv.columns) >= {"level", "dt", "n", "cost", "t", "variable", "mean_p",
                               "var_p", "mean_y", "var_y"}
    levels = lv["level"].unique().sort().to_list()
    assert levels == list(range(len(levels))) and len(levels) >= 3
    # Steps per sample: 40 at level 0, then 40 (2^l + 2^(l-1)).
    per = lv.unique("level", keep="first").sort("level")
    assert per["cost"].to_list() == [40.0] + [40.0 * (2**k + 2 ** (k - 1))
                                              for k in levels[1:]]
    d = res.diagnostics["mlmc"]
    assert d["levels"] == len(levels) and d["gamma"] == pytest.approx(1.0)
    assert d["beta"] > 1.0, d
    # Mean and std both meet the target: se and bias within eps / sqrt 2.
    for q in d["quantities"]:
        if q["moment"] in ("mean", "std"):
            assert q["met"] == 1 and q["se"] <= q["eps"] / math.sqrt(2) * 1.01, q
    # Quantiles and histograms are omitted, and the plan says why.
    assert not res.quantile_columns and res.histograms.height == 0
    assert "quantiles" in res.plan["mlmc"]["omitted"]
    assert res.moments["sem"].null_count() == 0
    import matplotlib

    matplotlib.use("Agg")
    axes = res.plot_levels()
    assert len(axes) == 3
    axes[0].figure.savefig(tmp_path / "levels.png")
    assert (tmp_path / "levels.png").stat().st_size > 0


@pytest.mark.parametrize("ens, key", [
    ({"rmse": 0.01}, "ensemble.rmse"),
    ({"estimator": "mlmc"}, "ensemble.estimator"),
    ({"estimator": "mlmc", "rmse": 2.0}, "ensemble.rmse"),
    ({"estimator": "mlmc", "rmse_abs": float("nan")}, "ensemble.rmse_abs"),
    ({"estimator": "mlmc", "rmse": 0.01, "levels_max": 99}, "ensemble.levels_max"),
    ({"estimator": "mlmc", "rmse": 0.01, "level0_dt": -1.0}, "ensemble.level0_dt"),
    ({"estimator": "mlmc", "rmse": 0.01, "mlmc_target": ["v", "nope"]}, "ensemble.mlmc_target"),
    ({"estimator": "mlmc", "rmse": 0.01, "mlmc_pilot": 10}, "ensemble.mlmc_pilot"),
])
def test_bad_settings_name_the_key(ens: dict, key: str) -> None:
    with pytest.raises((stochpore.SceneError, ValueError), match=key.replace(".", r"\.")):
        stochpore.run(iso(**ens), progress=False)


def test_cli_check_prints_the_level_plan_and_refuses_bad_keys(tmp_path, capsys) -> None:
    good = tmp_path / "good.toml"
    good.write_text(mlmc_iso().to_toml())
    assert stochpore.cli.main(["check", str(good)]) == 0
    out = capsys.readouterr().out
    assert "mlmc level 0" in out and "mlmc level 2" in out and "mlmc omits" in out
    bad = tmp_path / "bad.toml"
    bad.write_text(mlmc_iso().to_toml().replace("rmse = 0.01", "rmse = -3.0"))
    assert stochpore.cli.main(["run", str(bad)]) == 2
    assert "ensemble.rmse" in capsys.readouterr().err


def test_plain_mc_pieces_refuse_an_mlmc_scene() -> None:
    # A fixed range of paths is no MLMC work unit: its rounds are (test_mlmc_distributed).
    from stochpore import _native

    with pytest.raises(stochpore.SceneError, match="rounds of level batches"):
        _native.pilot(mlmc_iso()._native)


def test_thermal_profiles_are_mlmc_means_per_shell() -> None:
    # The shells are the same at every level, so each (t, shell) cell telescopes like
    # any other: the MLMC profile agrees with a single-level run at the finest step.
    t = 3e-9
    sc = thermal(estimator="mlmc", rmse=EPS, mlmc_target=["T_surface"], mlmc_times=[t],
                 level0_dt=2e-10).replace(output={"profiles": True})
    ml = stochpore.run(sc, seed=3, threads=2, progress=False)
    pr = ml.profile_table
    assert pr.height == 4 * pr["shell"].n_unique() and pr["shell"].n_unique() >= 8
    assert (ml.profiles(t)["T_sem"] > 0).all()
    assert not ml.moments["variable"].str.starts_with("T[").any()
    dt = 2e-10 / 2 ** int(ml.levels["level"].max())  # type: ignore[operator]
    sl = stochpore.run(thermal(paths=4096, seed=99).replace(
        solver={"dt": dt}, output={"profiles": True}), threads=2, progress=False)
    assert sl.profile_table.height == pr.height
    a, b = ml.profiles(t).sort("shell"), sl.profiles(t).sort("shell")
    for col in ("T", "r"):
        d = (a[f"{col}_mean"] - b[f"{col}_mean"]).abs().to_numpy()
        tol = 4 * np.hypot(a[f"{col}_sem"].to_numpy(), b[f"{col}_sem"].to_numpy())
        assert (d <= tol).all(), (col, d, tol)


def test_flow_work_table_is_omitted_with_the_reason() -> None:
    # j2-creep's default windows (0.5, 1 s): dW_p[w] is undefined before t = w (n = 0,
    # as in a plain run), then an MLMC mean like any cell; E dW_p[w] = q lambda w
    # exactly (see the RMSE test above), so the estimate is within 4 of its sem.
    sc = stochpore.Scene.builtin("j2-creep").replace(
        ensemble={"estimator": "mlmc", "rmse": 2e-2, "mlmc_target": ["W_p"],
                  "mlmc_times": [10.0], "level0_dt": 0.5})
    res = stochpore.run(sc, threads=2, progress=False)
    assert res.work.height == 0
    assert "work table" in res.plan["mlmc"]["omitted"]
    for w in (0.5, 1.0):
        dw = res.moments.filter(pl.col("variable") == f"dW_p[{w:g}]")
        early, late = dw.filter(pl.col("t") < w), dw.filter(pl.col("t") >= w)
        assert early.height > 0 and (early["n"] == 0).all()
        assert early["mean"].null_count() == early.height
        assert late.height > 0 and (late["n"] > 0).all() and (late["sem"] > 0).all()
        err = (late["mean"] - 1.2e8 * 0.02 * w).abs() / late["sem"]
        assert err.max() < 4.5, err  # type: ignore[operator]
    neg = res.moments.filter(pl.col("variable").str.starts_with("neg_W_p["))
    assert neg.height > 0
