"""The flow model (`model = "flow"`) through the public faces: Scene, run, Result
(moments, events, work), the CLI, the numpy baseline, the benchmark and the triaxial
example. Oracles are analytic (MODEL.md section 2); statistical tolerances are 5
standard errors derived here, with fixed seeds."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import polars as pl
import pytest
import stochpore
from polars.testing import assert_frame_equal
from scipy.stats import norm
from stochpore import Scene, SceneError, flow_bench
from stochpore.baselines import flow as flow_baseline

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def stress_scene(structure: str = "deviatoric", sigma: float = 0.02, **output) -> dict:
    """J2 creep under constant pure shear q = 1.2e8 Pa: lambda = 0.02 1/s."""
    return {
        "model": "flow",
        "yield": {"kind": "von_mises", "sigma_y": 1e8},
        "viscosity": {"law": "perzyna", "eta_v": 10.0, "f_ref": 1e8},
        "loading": {"control": "stress", "kind": "constant",
                    "value": [0, 0, 0, 0, 0, 1.2e8 / math.sqrt(3)]},
        "noise": {"structure": structure, "sigma": sigma},
        "solver": {"method": "euler", "dt": 0.5},
        "ensemble": {"paths": 4000, "seed": 3},
        "output": {"t_end": 2.0, "times": 3,
                   "variables": ["eps_p_xy", "eps_p_xx", "eps_p_v", "W_p", "kappa"], **output},
    }


def row(res: stochpore.Result, var: str, t: float) -> dict:
    r = res.moments.filter((pl.col("variable") == var) & (pl.col("t") == t))
    assert r.height == 1, (var, t)
    return r.row(0, named=True)


def test_builtin_flow_scenes_load_and_run():
    names = dict(stochpore.builtin_scenes())
    assert {"j2-creep", "dp-triaxial"} <= set(names)
    for name in ("j2-creep", "dp-triaxial"):
        s = Scene.builtin(name)
        assert s.to_dict()["model"] == "flow"
        # The example files are the built-ins.
        assert Scene.load(EXAMPLES / f"{name}.toml") == s
    res = stochpore.run("j2-creep", paths=128, threads=2, progress=False)
    assert res.plan["model"] == "flow"
    assert {"eps_p_xy", "W_p", "dW_p[0.5]", "neg_W_p[1]"} <= set(res.variables)
    assert res.moments.columns[:4] == ["t", "variable", "n", "mean"]
    assert {"q05", "q50", "q95"} <= set(res.moments.columns)
    assert res.work.height > 0 and "ft_slope" in res.work.columns
    assert "yield" in res.events["event"].to_list()
    # Work windows keep their histograms; the 0/1 indicators' are dropped.
    assert set(res.histograms["variable"].unique()) == {"dW_p[0.5]", "dW_p[1]"}


def test_dict_toml_round_trip_and_replace():
    s = Scene.from_dict(stress_scene())
    assert Scene.from_toml(s.to_toml()) == s
    assert Scene.from_dict(s.to_dict()) == s
    quiet = s.replace(noise={"sigma": 0.0})
    assert quiet != s
    res = stochpore.run(quiet, threads=1, progress=False)
    assert res.plan["paths"] == 1 and res.plan["variant"] == "flow-deterministic"
    # Deterministic creep: eps_p_xy = lambda N_xy t = 0.02 * (sqrt(3)/2) * 2.
    assert row(res, "eps_p_xy", 2.0)["mean"] == pytest.approx(0.02 * math.sqrt(3), rel=1e-12)
    assert "flow" in repr(s) or "stress" in repr(s)


@pytest.mark.parametrize("structure", ["isotropic", "deviatoric", "normal_plane"])
def test_constant_stress_mean_and_variance_at_coarse_dt(structure):
    """Euler-Maruyama is exact in distribution here: dt = 0.5 s (4 steps)."""
    res = stochpore.run(Scene.from_dict(stress_scene(structure)), threads=2, progress=False)
    lam, sigma, t, n = 0.02, 0.02, 2.0, 4000
    # Per unit sigma^2 t: xy variance (1/2 isotropic, 1/2 deviatoric, 0 normal-plane: the
    # flow direction is pure xy shear), xx (1, 2/3, 1), tr (3, 0, 3).
    var = {"isotropic": (0.5, 1.0, 3.0), "deviatoric": (0.5, 2 / 3, 0.0),
           "normal_plane": (0.0, 1.0, 3.0)}[structure]
    means = (lam * math.sqrt(3) / 2 * t, 0.0, 0.0)
    for name, v, mu in zip(("eps_p_xy", "eps_p_xx", "eps_p_v"), var, means, strict=True):
        r = row(res, name, t)
        want_var = sigma**2 * v * t
        tol = 5 * math.sqrt(want_var / n) + 1e-12 * abs(mu) + 1e-15
        assert abs(r["mean"] - mu) <= tol, (name, r)
        if want_var == 0:
            assert r["std"] < 1e-12 * mu + 1e-15
        else:
            assert abs(r["std"] ** 2 - want_var) < 5 * want_var * math.sqrt(2 / (n - 1)), (name, r)
    # Hardening comes from the drift alone: kappa = lambda t on every path.
    k = row(res, "kappa", t)
    assert k["mean"] == pytest.approx(lam * t, rel=1e-12) and k["std"] < 1e-12


def test_negative_work_probability_and_ft_slope_in_the_work_table():
    res = stochpore.run("j2-creep", paths=4000, threads=2, progress=False)
    lam, sigma, q = 0.02, 0.02, 1.2e8
    w = res.work
    assert w.height >= 30
    p_want = norm.cdf(-(lam / sigma) * (1.5 * w["window"]).sqrt())
    assert ((w["p_neg"] - p_want).abs() < 5 * w["p_neg_sem"]).all()
    slope = 3 * lam / (sigma**2 * q)
    assert ((w["ft_slope"] - slope).abs() < 5 * w["ft_slope_sem"]).all()
    assert ((w["ft_slope_gauss"] - slope).abs() < 5 * w["ft_slope_gauss_sem"]).all()
    # The indicator variable's moments are the same statistic.
    r = row(res, "neg_W_p[0.5]", 10.0)
    last = w.filter((pl.col("t") == 10.0) & (pl.col("window") == 0.5)).row(0, named=True)
    assert r["mean"] == last["p_neg"]


@pytest.mark.parametrize("name", ["j2-creep", "dp-triaxial"])
def test_reproducible_for_any_threads_and_chunk(name):
    paths = 320 if name == "j2-creep" else 130
    a = stochpore.run(name, paths=paths, threads=1, chunk=64, progress=False)
    b = stochpore.run(name, paths=paths, threads=2, chunk=256, progress=False)
    for x, y in [(a.moments, b.moments), (a.events, b.events), (a.work, b.work),
                 (a.histograms, b.histograms)]:
        assert_frame_equal(x, y, check_exact=True)
    c = stochpore.run(name, paths=paths, threads=2, seed=2, progress=False)
    assert not a.moments.equals(c.moments)


def test_triaxial_mixed_control_failure_and_dilatancy():
    scene = Scene.builtin("dp-triaxial")
    d = scene.to_dict()
    res = stochpore.run(scene, paths=128, threads=2, progress=False)
    t_end, rate, pc = 1000.0, 1e-4, 1e5
    # Lateral stress held exactly, axial strain prescribed exactly, on every path.
    sxx = row(res, "sigma_xx", t_end)
    assert sxx["mean"] == -pc and sxx["min"] == sxx["max"] == -pc
    ezz = row(res, "eps_zz", t_end)
    assert ezz["min"] == ezz["max"] == pytest.approx(-rate * t_end, rel=1e-12)
    # Noise-free: q tends to the Mohr-Coulomb failure q_f (outer cone) plus the
    # Perzyna overstress; the late volumetric plastic rate follows the dilatancy:
    # d eps_p_v / d eps_zz = 3 beta / (beta - 1/sqrt(3)).
    det = stochpore.run(scene.replace(noise={"sigma": 0.0}), threads=1, progress=False)
    phi = math.radians(d["yield"]["friction_angle"])
    big_m = 6 * math.sin(phi) / (3 - math.sin(phi))
    q_f = big_m * pc / (1 - big_m / 3)
    q_end = row(det, "q", t_end)["mean"]
    assert q_f < q_end < 1.05 * q_f, (q_end, q_f)
    psi = math.radians(d["flow"]["dilatancy_angle"])
    beta = 2 * math.sin(psi) / (math.sqrt(3) * (3 - math.sin(psi)))
    ev = [row(det, "eps_p_v", t)["mean"] for t in (800.0, 1000.0)]
    ez = [row(det, "eps_zz", t)["mean"] for t in (800.0, 1000.0)]
    slope = (ev[1] - ev[0]) / (ez[1] - ez[0])
    assert slope == pytest.approx(3 * beta / (beta - 1 / math.sqrt(3)), rel=0.02)
    assert row(det, "eps_v", t_end)["mean"] > 0  # dense sand dilates
    # The noisy mean stays near the deterministic curve; the band is not empty.
    qn = row(res, "q", t_end)
    assert abs(qn["mean"] - q_end) < 0.05 * q_end and qn["std"] > 0


def bad(section: str, key: str, value) -> dict:
    d = copy.deepcopy(stress_scene())
    d[section] = {**d[section], key: value}
    return d


@pytest.mark.parametrize(
    ("section", "key", "value", "frags"),
    [
        ("loading", "value", [[1.0, 2.0, 0.0], [2.5, 1.0, 0.0], [0.0, 0.0, 1.0]],
         ["loading.value[0][1] = 2", "not symmetric"]),
        ("loading", "value", [0, 0, float("nan"), 0, 0, 1e8], ["loading.value.zz = NaN"]),
        ("loading", "value", [1.0, 2.0, 3.0], ["loading.value = [1, 2, 3] (3 numbers)"]),
        ("loading", "value", "big", ["loading.value"]),
        ("yield", "sigma_yy", 1.0, ["yield.sigma_yy", "unknown key; [yield] takes kind, sigma_y"]),
        ("viscosity", "eta_v", -1.0, ["viscosity.eta_v = -1", "must be > 0"]),
        ("noise", "sigma", float("inf"), ["noise.sigma = inf"]),
        ("output", "variables", ["q", "nope"], ['output.variables[1] = "nope"']),
    ],
)
def test_bad_input_is_a_scene_error_naming_the_key(section, key, value, frags):
    with pytest.raises(SceneError) as info:
        Scene.from_dict(bad(section, key, value))
    assert isinstance(info.value, ValueError)
    for f in frags:
        assert f in str(info.value), str(info.value)


def test_negative_modulus_and_missing_elasticity():
    d = stress_scene()
    d["loading"] = {"control": "triaxial", "confining": 1e5, "axial_rate": 1e-4}
    with pytest.raises(SceneError, match="elasticity = missing"):
        Scene.from_dict(d)
    d["elasticity"] = {"G": -1e6, "K": 1e7}
    with pytest.raises(SceneError, match=r"elasticity\.G = -1e6"):
        Scene.from_dict(d)


def stiff(method: str) -> Scene:
    return Scene.from_dict({
        "model": "flow",
        "elasticity": {"E": 2e11, "nu": 0.3},
        "yield": {"kind": "von_mises", "sigma_y": 1e8},
        "viscosity": {"law": "perzyna", "eta_v": 1e-9},
        "loading": {"control": "strain", "kind": "ramp", "from": [0] * 6,
                    "to": [0, 0, 0, 0, 0, 0.01], "rise": 1.0},
        "solver": {"method": method, "dt": 1e-3},
        "output": {"t_end": 1.0, "times": 5, "variables": ["q", "eps_p_xy"]},
    })


def test_tiny_eta_v_explicit_refused_with_dt_estimate_implicit_runs():
    limit = 2 * 1e8 * 1e-9 / (3 * 2e11 / 2.6)
    s = stiff("euler")
    plan = s.plan()
    assert plan["stability"]["dt_limit"] == pytest.approx(limit, rel=1e-12)
    assert any("refuses" in w for w in plan["warnings"])
    with pytest.raises(SceneError, match=r"solver\.dt = 1e-3") as info:
        stochpore.run(s, threads=1, progress=False)
    assert f"{limit:.3e}" in str(info.value)
    res = stochpore.run(stiff("implicit"), threads=1, progress=False)
    assert row(res, "q", 1.0)["mean"] == pytest.approx(1e8, rel=1e-6)


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("stochpore")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "stochpore.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120)


def test_cli_run_check_and_files(tmp_path: Path):
    out = tmp_path / "creep.csv"
    r = cli("run", "j2-creep", "--paths", "128", "--threads", "2", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    for name in ("creep.csv", "creep.events.csv", "creep.work.csv", "creep.histograms.csv"):
        assert (tmp_path / name).exists(), name
    work = pl.read_csv(tmp_path / "creep.work.csv")
    assert {"t", "window", "p_neg", "ft_slope"} <= set(work.columns)
    js = tmp_path / "creep.json"
    assert cli("run", "j2-creep", "--paths", "64", "--out", str(js), "--quiet").returncode == 0
    doc = json.loads(js.read_text())
    assert {"plan", "moments", "events", "work"} <= set(doc)
    r = cli("check", str(EXAMPLES / "dp-triaxial.toml"), "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["model"] == "flow" and info["control"] == "triaxial"
    r = cli("run", "j2-creep", "--paths", "64", "--threads", "1")
    assert r.returncode == 0 and "p_neg" in r.stdout


def test_cli_refuses_stiff_explicit_scene(tmp_path: Path):
    p = tmp_path / "stiff.toml"
    p.write_text(stiff("euler").to_toml())
    for cmd in (["run", str(p), "--quiet"],):
        r = cli(*cmd)
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith("stochpore: error: solver.dt"), r.stderr
    r = cli("check", str(p))
    assert r.returncode == 0 and "refuses" in r.stdout


def test_numpy_baseline_agrees_in_distribution():
    d = stress_scene("isotropic")
    d["loading"] = {"control": "stress", "kind": "ramp", "from": [0] * 6,
                    "to": [-1e7, -1e7, -1e7, 0, 0, 1.6e8 / math.sqrt(3)], "rise": 1.0}
    d["solver"]["dt"] = 0.05
    res = stochpore.run(Scene.from_dict(d), threads=2, progress=False)
    base = flow_baseline.simulate_flow_numpy(Scene.from_dict(d).to_dict(), 4000, seed=9)
    assert list(base.times) == sorted(res.moments["t"].unique().to_list())
    for var in ("eps_p_xy", "eps_p_xx", "W_p", "kappa"):
        for k, t in enumerate(base.times):
            r = row(res, var, float(t))
            se = math.sqrt((r["std"] ** 2 + base.std[var][k] ** 2) / 4000)
            assert abs(r["mean"] - base.mean[var][k]) <= 5 * se + 1e-12 * abs(r["mean"]), (var, t)
    d["loading"] = {"control": "triaxial", "confining": 1e5, "axial_rate": 1e-4}
    d["elasticity"] = {"E": 5e7, "nu": 0.25}
    with pytest.raises(ValueError, match="loading.control"):
        flow_baseline.simulate_flow_numpy(d, 10)


def test_flow_benchmark_runs(capsys):
    assert flow_bench.main(["--paths", "256", "--repeat", "1", "--threads", "1", "2"]) == 0
    out = capsys.readouterr().out
    assert "numpy" in out and out.count("stochpore") >= 2


def test_triaxial_example_writes_a_png(tmp_path: Path):
    png = tmp_path / "t.png"
    r = subprocess.run([sys.executable, str(EXAMPLES / "triaxial.py"), "--paths", "64",
                        "--threads", "2", "--out", str(png)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_result_plot_of_a_flow_variable():
    import matplotlib

    matplotlib.use("Agg")
    scene = Scene.builtin("j2-creep").replace(output={"sample_paths": 3})
    res = stochpore.run(scene, paths=64, threads=1, progress=False)
    assert res.paths["path"].n_unique() == 3
    ax = res.plot("eps_p_xy")
    assert ax.get_xlabel() == "t (s)"
    assert ax.get_ylabel().startswith("eps_p_xy")
    ax = res.plot("q")
    assert ax.get_ylabel() == "q (MPa)"  # scaled for reading
