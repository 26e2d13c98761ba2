"""The numpy baseline (python/stochpore/baselines/pore.py) against the engine, and the
benchmark script end to end. The modules are loaded from the repository by path, since
the installed wheel may predate them. Nothing here is timed."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import stochpore

PKG = Path(__file__).resolve().parents[1] / "python" / "stochpore"


def _load(name: str):
    mod_name = f"_test_stochpore_{name.replace('/', '_')}"
    if mod_name in sys.modules:
        return sys.modules[mod_name]
    spec = importlib.util.spec_from_file_location(mod_name, PKG / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module


baseline = _load("baselines/pore")
bench = _load("bench")


def _engine_columns(res, var: str) -> dict[str, np.ndarray]:
    m = res.moments.filter(res.moments["variable"] == var).sort("t")
    return {c: m[c].to_numpy() for c in ("t", "n", "mean", "std", "sem", "kurt")}


def _iso(**sections) -> dict:
    d = stochpore.Scene.builtin("iso-bench").to_dict()
    for k, v in sections.items():
        d[k] = v
    return d


# --- (a) deterministic agreement ----------------------------------------------------------

DETERMINISTIC = {
    # The noise-free iso-bench pore collapses at about 1.19 ns.
    "step": _iso(noise={"kind": "none"}),
    # Breakpoints off the output grid (multiples of 30 ps) become extra knots.
    "ramp": _iso(noise={"kind": "none"}, loading={"kind": "ramp", "P": 1.2e9, "rise": 3.45e-10}),
    "pulse": _iso(noise={"kind": "none"},
                  loading={"kind": "pulse", "P": 1.5e9, "duration": 4.1e-10}),
    "table": _iso(noise={"kind": "none"},
                  loading={"kind": "table", "times": [1e-10, 5.05e-10, 9e-10],
                           "values": [0.0, 2e9, 5e8]}),
    # Expansion under tension, then yield holds it (v = 0 by the Coulomb projection).
    "tension": _iso(noise={"kind": "none"},
                    loading={"kind": "table", "times": [0.0, 2e-10, 2.1e-10],
                             "values": [-1e9, -1e9, 0.0]}),
    # Explicit output times and a dt that does not divide the spans.
    "times-list": _iso(
        noise={"kind": "none"},
        solver={"method": "euler", "dt": 0.7e-12},
        output={**_iso()["output"], "times": [0.0, 2.5e-10, 7e-10, 1.1e-9, 1.4e-9],
                "t_end": 1.4e-9},
    ),
    # A named material (Y and eta derived at T0), alpha0 geometry, viscous creep.
    "hmx": {
        **stochpore.Scene.builtin("hmx-step").to_dict(),
        "noise": {"kind": "none"},
        "solver": {"method": "euler", "dt": 1e-13},
        "output": {**stochpore.Scene.builtin("hmx-step").to_dict()["output"],
                   "t_end": 5e-10, "times": 11},
    },
}


@pytest.mark.parametrize("case", list(DETERMINISTIC))
def test_noise_free_baseline_matches_engine_to_rounding(case):
    scene = stochpore.Scene.from_dict(DETERMINISTIC[case])
    res = stochpore.run(scene, threads=1, progress=False)
    b = baseline.simulate_numpy(scene.to_dict(), paths=50, seed=0)
    assert b.steps == res.plan["steps"]
    assert b.paths == 1 and np.all(b.n == 1)
    ea, ev = _engine_columns(res, "a"), _engine_columns(res, "v")
    np.testing.assert_array_equal(b.t, ea["t"])
    # Same algorithm on the same grid: only the rounding of the formulas differs.
    np.testing.assert_allclose(b.mean_a, ea["mean"], rtol=1e-12, atol=0)
    v_scale = np.max(np.abs(ev["mean"]))
    assert v_scale > 0  # the pore moves in every case
    np.testing.assert_allclose(b.mean_v, ev["mean"], rtol=0, atol=1e-12 * v_scale)
    ev_frac = res.events.sort("t")["fraction"].to_numpy()
    np.testing.assert_array_equal(b.collapsed, ev_frac)


def test_noise_free_cases_exercise_collapse_and_rest():
    """The deterministic cases cover a collapse and a pore held at rest by yield."""
    step = baseline.simulate_numpy(DETERMINISTIC["step"])
    assert step.collapsed[0] == 0 and step.collapsed[-1] == 1
    a_min = 0.01 * DETERMINISTIC["step"]["geometry"]["a0"]
    assert step.mean_a[-1] == a_min and step.mean_v[-1] == 0.0
    held = baseline.simulate_numpy(DETERMINISTIC["tension"])
    assert held.mean_a[-1] > 1e-6  # expanded
    assert held.mean_v[-1] == 0.0 and held.mean_v[-2] == 0.0  # and stopped by yield
    assert held.mean_a[-1] == held.mean_a[-2]


# --- (b) statistical agreement ------------------------------------------------------------

# White noise: gain 2 sigma sqrt(1/a - 1/b) = 2 sigma sqrt(0.5 / a0) at a0, so sigma = 10
# gives about the spread of the uniform sigma0 = 1e4 (gain 2 ln 2 sigma0).
STOCHASTIC = {
    "uniform": {"noise": {"kind": "constant", "sigma0": 1e4, "spatial": "uniform"}},
    "white": {"noise": {"kind": "constant", "sigma0": 10.0, "spatial": "white"}},
    "uniform-drop": {"output": {"collapsed": "drop"}},
}
N = 4000


@pytest.mark.parametrize("case", list(STOCHASTIC))
def test_noisy_baseline_agrees_statistically(case):
    # The full iso-bench horizon (1.5 ns), so that the collapsed fraction runs from 0
    # to about 0.7 and the collapse comparison is not vacuous; 4000 paths x 1500 steps
    # takes ~0.2 s on either side.
    scene = stochpore.Scene.builtin("iso-bench").replace(**STOCHASTIC[case])
    res = stochpore.run(scene, paths=N, seed=3, threads=2, progress=False)
    b = baseline.simulate_numpy(scene.to_dict(), paths=N, seed=4)
    assert b.steps == res.plan["steps"] and b.paths == N
    ev_tab = res.events.sort("t")
    frac = ev_tab["fraction"].to_numpy()
    assert frac[-1] > 0.3 and b.collapsed[-1] > 0.3

    # Collapsed fraction: two binomial proportions, pooled standard error.
    p = 0.5 * (frac + b.collapsed)
    se = np.sqrt(p * (1 - p) * 2 / N)
    assert np.all(np.abs(frac - b.collapsed) <= 5 * se), (frac, b.collapsed)

    for var, mean, varb in (("a", b.mean_a, b.var_a), ("v", b.mean_v, b.var_v)):
        e = _engine_columns(res, var)
        np.testing.assert_array_equal(e["t"], b.t)
        # t = 0: every path at (a0, 0).
        assert e["std"][0] == 0 and varb[0] == 0 and e["mean"][0] == mean[0]
        k = slice(1, None)
        n_e, n_b = e["n"][k].astype(float), b.n[k].astype(float)
        if case.endswith("drop"):
            # Only open paths count; n follows the collapsed fraction.
            assert np.all(n_b == np.round(N * (1 - b.collapsed[k])))
        se_mean = np.sqrt(e["std"][k] ** 2 / n_e + varb[k] / n_b)
        z = (e["mean"][k] - mean[k]) / se_mean
        assert np.all(np.abs(z) <= 5), (var, z)
        # Variances (they carry the noise gain): se(s^2) = sigma^2 sqrt((kurt + 2) / n),
        # with the engine's excess kurtosis standing for the distribution's. From about
        # 0.5 ns, as the first paths plunge, v turns heavy-tailed (kurtosis 10 to 1000s,
        # set by a handful of paths) and a sample kurtosis is no guide to the error of a
        # variance, so v's variance is compared up to 0.45 ns (kurtosis below ~1 there).
        ok = np.ones(n_e.size, dtype=bool)
        if var == "v":
            ok = b.t[k] <= 4.5e-10
            assert ok.sum() == 15
        s2_e = e["std"][k] ** 2
        s2 = 0.5 * (s2_e + varb[k])
        se_var = s2 * np.sqrt((e["kurt"][k] + 2.0) * (1 / n_e + 1 / n_b))
        zv = ((s2_e - varb[k]) / se_var)[ok]
        assert np.all(np.abs(zv) <= 5), (var, zv)


def test_record_false_gives_only_the_last_time():
    scene = _iso(output={**_iso()["output"], "t_end": 1e-10})
    full = baseline.simulate_numpy(scene, paths=64, seed=9)
    last = baseline.simulate_numpy(scene, paths=64, seed=9, record=False)
    assert full.t.size == 51 and last.t.size == 1 and last.t[0] == full.t[-1]
    assert last.mean_a[0] == full.mean_a[-1] and last.var_v[0] == full.var_v[-1]


def test_heun_scene_is_refused():
    with pytest.raises(ValueError, match="solver.method"):
        baseline.simulate_numpy(stochpore.Scene.builtin("hmx-step").to_dict(), paths=8)


# --- (c) the benchmark end to end ---------------------------------------------------------


def test_bench_main_prints_a_row_per_implementation(capsys, tmp_path):
    out_json = tmp_path / "bench.json"
    rc = bench.main(["--paths", "256", "--t-end", "1e-10", "--repeat", "1",
                     "--flow-paths", "64", "--thermal-paths", "8", "--thermal-steps", "20",
                     "--json", str(out_json)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "numpy" in out and "cpu_count" in out
    rows = [line.split() for line in out.splitlines()
            if line.startswith(("stochpore ", "numba ", "numpy "))]
    # The numba rows (one per thread count) appear only where numba is installed.
    numba = [("numba", "1"), ("numba", "2")] if importlib.util.find_spec("numba") else []
    assert [(r[0], r[1]) for r in rows] == [("stochpore", "1"), ("stochpore", "2"),
                                            *numba, ("numpy", "1")]
    steps = 100  # 50 output intervals of 2 ps, dt = 1 ps
    for r in rows:
        assert int(r[2]) == 256 and math.isclose(float(r[3]), 256 * steps)
        assert float(r[4]) > 0 and float(r[5]) > 0
    assert rows[-1][6] == "1.00x"
    fig = json.loads(out_json.read_text())
    assert [r["implementation"] for r in fig["rows"]] == [r[0] for r in rows]
    assert all(r["path_steps"] == 256 * steps for r in fig["rows"])
    assert fig["ratio_vs_numpy"]["threads"] == 2
    # The flow and thermal rows: each scene at each thread count, the thermal one at
    # fixed steps (at least the 20 asked for, on the output grid) and per grid point.
    models = fig["model_rows"]
    assert [(r["scene"], r["threads"]) for r in models] == [
        ("j2-creep", 1), ("j2-creep", 2), ("hmx-hotspot", 1), ("hmx-hotspot", 2)]
    for r in models:
        assert r["ns_per_path_step"] > 0
        assert math.isclose(r["seconds"] / (r["paths"] * r["steps"]) * 1e9,
                            r["ns_per_path_step"])
    thermal = [r for r in models if r["scene"] == "hmx-hotspot"]
    assert all(r["paths"] == 8 and r["steps"] >= 20 and r["points"] > 1 for r in thermal)
    assert all(math.isclose(r["ns_per_point_step"] * r["points"], r["ns_per_path_step"])
               for r in thermal)
    assert all(r["paths"] == 64 and "points" not in r for r in models
               if r["scene"] == "j2-creep")


def test_bench_numpy_paths_and_steps_options(capsys):
    rc = bench.main(["--paths", "128", "--numpy-paths", "64", "--steps", "50",
                     "--threads", "1", "--repeat", "1", "--no-models"])
    assert rc == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()
            if line.startswith(("stochpore ", "numpy "))]
    assert [(r[0], int(r[2]), float(r[3])) for r in rows] == [
        ("stochpore", 128, 128 * 50), ("numpy", 64, 64 * 50)]


def test_bench_rejects_bad_sizes(capsys):
    assert bench.main(["--paths", "0"]) == 2
