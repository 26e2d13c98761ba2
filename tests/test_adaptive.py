"""Adaptive steps and Richardson extrapolation from Python and the CLI: scene keys,
their errors, step counts, the extrapolated moments and the work-precision verb."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import polars as pl
import pytest
import stochpore
from _helpers import rust_cli
from stochpore import work_precision
from stochpore.errors import SceneError
from stochpore.work_precision import COLUMNS, speedup

T = 4e-10


def iso(**solver: object) -> stochpore.Scene:
    return stochpore.Scene.builtin("iso-bench").replace(
        solver={"method": "platen15", "dt": 2e-11, **solver},
        output={"t_end": T, "times": 3, "variables": ["a"]})


@pytest.mark.parametrize(("solver", "key", "match"), [
    ({"rtol": 1e-3}, "solver.rtol", "adaptive = true"),
    ({"dt_min": 1e-15}, "solver.dt_min", "adaptive = true"),
    ({"adaptive": True, "rtol": 1.5}, "solver.rtol", "< 1"),
    ({"adaptive": True, "rtol": float("nan")}, "solver.rtol", ""),
    ({"adaptive": True, "atol": -1e-9}, "solver.atol", "> 0"),
    ({"adaptive": True, "dt_min": 1e-10}, "solver.dt_min", "exceeds"),
    ({"adaptive": True, "dt_min": 1e-20}, "solver.dt_min", "halve at most"),
    ({"adaptive": True, "method": "euler"}, "solver.method", "embedded"),
    ({"adaptive": True, "method": "implicit"}, "solver.method", "embedded"),
    ({"adaptive": True, "richardson": True}, "solver.richardson", "adaptive"),
])
def test_bad_adaptive_settings_name_the_key(solver: dict[str, object], key: str,
                                            match: str) -> None:
    with pytest.raises(SceneError, match=key) as e:
        iso(**solver).plan()
    assert match in str(e.value)


def test_quasi_static_refuses_adaptive_steps() -> None:
    # Scenes are checked against the plan when built.
    with pytest.raises(SceneError, match="solver.adaptive"):
        stochpore.Scene.builtin("iso-bench").replace(
            physics={"inertia": False}, material={"Y": 0.0}, noise={"kind": "none"},
            solver={"method": "heun", "dt": 1e-12, "adaptive": True})


def test_richardson_refuses_a_target_sem() -> None:
    with pytest.raises(SceneError, match="solver.richardson"):
        iso(richardson=True).replace(ensemble={"target_sem": {"relative": 0.01}})


def test_adaptive_runs_count_their_steps() -> None:
    sc = iso(adaptive=True, rtol=1e-3)
    plan = sc.plan()
    assert plan["adaptive"]["rtol"] == 1e-3
    assert plan["adaptive"]["dt_min"] == pytest.approx(2e-11 / 2**16)
    res = stochpore.run(sc, paths=256, threads=2, progress=False)
    assert {"steps", "rejected"} <= set(res.variables)
    d = res.diagnostics["steps"]
    # 20 base steps to 0.4 ns; refinement only adds steps.
    assert d["accepted_min"] >= round(T / 2e-11)
    assert d["accepted_total"] == pytest.approx(d["accepted_mean"] * 256)
    fixed = stochpore.run(iso(), paths=256, threads=2, progress=False)
    assert fixed.diagnostics["steps"] is None
    # The adaptive mean agrees with a fine fixed-step run within 5 sem.
    fine = stochpore.run(iso(dt=1e-12, method="heun"), paths=256, threads=2, progress=False)
    a, b = (r.moments.filter((pl.col("variable") == "a") & (pl.col("t") == T))
            for r in (res, fine))
    assert abs(a["mean"][0] - b["mean"][0]) < 5 * (a["sem"][0] ** 2 + b["sem"][0] ** 2) ** 0.5


def test_richardson_moments_are_the_extrapolation_of_two_runs() -> None:
    base = iso(brownian="tree", method="heun", dt=1.6e-11)
    res = stochpore.run(base.replace(solver={"richardson": True}), paths=512, progress=False)
    assert res.plan["richardson"] is True
    assert res.plan["weak_order"] == 2.0  # heun with friction: 1, plus 1
    coarse = stochpore.run(base, paths=512, progress=False)
    fine = stochpore.run(base.replace(solver={"dt": 8e-12}), paths=512, progress=False)

    def at(r: stochpore.Result, col: str) -> float:
        m = r.moments.filter((pl.col("variable") == "a") & (pl.col("t") == T))
        return float(m[col][0])

    assert at(res, "mean") == 2 * at(fine, "mean") - at(coarse, "mean")
    assert at(res, "std") == pytest.approx(
        (2 * at(fine, "std") ** 2 - at(coarse, "std") ** 2) ** 0.5, rel=1e-14)
    assert at(res, "q50") == at(fine, "q50")


def test_work_precision_rows_for_tolerances_and_richardson() -> None:
    t = work_precision(iso(), solvers=["heun"], dts=[2e-11, 1e-11], paths=128, t=T,
                       threads=2, rtols=[1e-2], adaptive=["platen15"], richardson=["heun"],
                       baseline=True)
    assert t.columns == COLUMNS
    assert set(t["solver"]) == {"heun", "platen15-adaptive", "heun-richardson", "numpy-euler"}
    ad = t.filter(pl.col("solver") == "platen15-adaptive")
    assert ad["rtol"][0] == 1e-2 and ad["steps"][0] >= T / 2e-11
    rich = t.filter(pl.col("solver") == "heun-richardson")
    assert rich["strong_error"].is_nan().all() and (rich["wall_s"] > 0).all()
    s = speedup(t, 1.0)  # every row meets a 100 % target: the cheapest wins
    assert s["best"] is not None and s["speedup"] is None  # no euler row to pair numpy with
    with pytest.raises(ValueError, match="rtols"):
        work_precision(iso(), rtols=[2.0], paths=64)


def _cli() -> list[str]:
    exe = shutil.which("stochpore")
    return [exe] if exe else [sys.executable, "-m", "stochpore.cli"]


def test_cli_bench_work_precision(tmp_path: os.PathLike[str]) -> None:
    out = os.path.join(tmp_path, "wp.csv")
    png = os.path.join(tmp_path, "wp.png")
    r = subprocess.run(
        [*_cli(), "bench", "work-precision", "iso-bench", "--t", str(T), "--paths", "128",
         "--threads", "2", "--solvers", "euler,heun", "--dts", "2e-11,1e-11",
         "--target", "0.5", "--out", out, "--plot", png],
        capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "speedup over numpy at equal weak error" in r.stdout
    table = pl.read_csv(out)
    assert set(table["solver"]) == {"euler", "heun", "numpy-euler"}
    assert os.path.getsize(png) > 10_000
    bad = subprocess.run([*_cli(), "bench", "work-precision", "no-such-scene"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "no-such-scene" in bad.stderr


def test_rust_cli_bench_times_the_engine_without_python() -> None:
    binary = str(rust_cli())
    # No Python on the way: the binary times the engine itself.
    env = {**os.environ, "PATH": "/nonexistent"}
    r = subprocess.run([binary, "bench", "throughput", "iso-bench", "--paths", "128",
                        "--threads", "1", "--repeat", "1"], capture_output=True, text=True,
                       env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    row = r.stdout.splitlines()[-1].split()
    assert "ns per path-step" in r.stdout and row[0] == "1" and float(row[2]) > 0, r.stdout
    # The report against numpy is the Python package's; the binary says where it is.
    r = subprocess.run([binary, "bench", "work-precision", "iso-bench"], capture_output=True,
                       text=True, env=env, timeout=60)
    assert r.returncode == 2 and "python -m stochpore.work_precision" in r.stderr, r.stderr


def test_work_precision_example_runs(tmp_path) -> None:
    # A copy, so that the committed figure stays the full run's.
    src = os.path.join(os.path.dirname(__file__), "..", "examples", "work_precision.py")
    script = os.path.join(tmp_path, "work_precision.py")
    shutil.copy(src, script)
    r = subprocess.run([sys.executable, script, "--paths", "128", "--quick"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert os.path.getsize(os.path.join(tmp_path, "work_precision.png")) > 10_000
