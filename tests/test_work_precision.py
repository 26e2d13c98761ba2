"""The work-precision report: one shared Brownian sample, paired errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest
import stochpore
from stochpore.work_precision import COLUMNS


@pytest.fixture(scope="module")
def table(tmp_path_factory: pytest.TempPathFactory) -> tuple[pl.DataFrame, Path]:
    png = tmp_path_factory.mktemp("wp") / "wp.png"
    scene = stochpore.Scene.builtin("iso-bench").replace(material={"Y": 0.0})
    t = stochpore.work_precision(scene, solvers=("euler", "heun"), dts=[2e-12, 1e-12, 5e-13],
                                 paths=200, t=6e-10, threads=2, plot=png)
    return t, png


def test_report_columns_and_plot(table: tuple[pl.DataFrame, Path]) -> None:
    t, png = table
    assert t.columns == COLUMNS
    assert set(t["solver"]) == {"euler", "heun", "numpy-euler"}
    assert png.exists() and png.stat().st_size > 10_000
    # steps per path: powers of two on the tree grid, the baseline's own grid
    eng = t.filter(pl.col("solver") != "numpy-euler")
    assert all(int(s) & (int(s) - 1) == 0 for s in eng["steps"])
    assert (t["wall_s"] > 0).all()


def test_paired_errors_shrink_at_the_strong_order(table: tuple[pl.DataFrame, Path]) -> None:
    """Without yield, Euler-Maruyama's strong error halves with dt (order 1),
    and the paired sem is far below the error, which the unpaired baseline
    rows cannot reach."""
    t, _ = table
    e = t.filter(pl.col("solver") == "euler").sort("dt", descending=True)
    err = e["strong_error"].to_numpy()
    ratios = err[:-1] / err[1:]
    assert ((ratios > 1.6) & (ratios < 2.5)).all(), ratios
    assert (e["strong_sem"] < 0.3 * e["strong_error"]).all()
    base = t.filter(pl.col("solver") == "numpy-euler")
    assert base["strong_error"].is_nan().all()
    assert (base["mean_sem"].to_numpy() > 10 * e["mean_sem"].to_numpy()).all()
    # Heun beats Euler at equal dt
    h = t.filter(pl.col("solver") == "heun").sort("dt", descending=True)
    assert (h["strong_error"].to_numpy() < err).all()
    assert np.isfinite(t["mean_rel"].to_numpy()).all()


def test_bad_steps_are_refused() -> None:
    with pytest.raises(ValueError, match=r"dts = \[0\.0\]"):
        stochpore.work_precision("iso-bench", dts=[0.0], paths=64)


def test_fixed_rows_of_an_adaptive_scene_take_fixed_steps() -> None:
    """A scene that asks for adaptive steps (as hmx-hotspot does) must not turn the
    report's fixed-step rows, or its reference, adaptive: each fixed row takes the tree
    grid's fixed count (doubling as dt halves, no rejections), and Euler's paired strong
    error still halves with dt."""
    scene = stochpore.Scene.builtin("iso-bench").replace(
        material={"Y": 0.0}, solver={"method": "heun", "adaptive": True, "rtol": 1e-2})
    t = stochpore.work_precision(scene, solvers=("euler",), dts=[2e-12, 1e-12, 5e-13],
                                 paths=200, t=6e-10, threads=2, baseline=False,
                                 rtols=[1e-2], adaptive=("heun",))
    e = t.filter(pl.col("solver") == "euler").sort("dt", descending=True)
    assert e["steps"].to_list() == [512.0, 1024.0, 2048.0]
    assert (e["rejected"] == 0).all()
    err = e["strong_error"].to_numpy()
    assert ((err[:-1] / err[1:] > 1.6) & (err[:-1] / err[1:] < 2.5)).all(), err
    a = t.filter(pl.col("solver") == "heun-adaptive")
    assert a.height == 1 and a["rtol"][0] == 1e-2
