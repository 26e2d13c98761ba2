"""Step control on flow scenes through the Python face and the CLI: the [solver] keys
pore scenes take (brownian = "tree", adaptive steps, Richardson extrapolation).

Oracle: J2 Perzyna creep under a constant pure shear q = 1.2e8 Pa with linear
hardening H = 1e9 Pa. For J2 associated flow sqrt(2/3) |n| = 1, so
kappa' = (q - sigma_y - H kappa) / (f_ref eta_v): kappa(t) = kappa_inf (1 - exp(-b t)),
b = H / (f_ref eta_v) = 1 1/s, kappa_inf = (q - sigma_y) / H = 0.02, and
E W_p = q kappa (the noise has mean 0 and does not enter kappa). Euler's discrete
mean is q kappa_inf (1 - (1 - b h)^n) exactly. Tolerances are 5 standard errors.
"""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import pytest
import stochpore
from polars.testing import assert_frame_equal
from stochpore import Scene, SceneError

Q, SIGMA_Y, H, F_REF, ETA_V = 1.2e8, 1e8, 1e9, 1e8, 10.0
B = H / (F_REF * ETA_V)
KAPPA_INF = (Q - SIGMA_Y) / H


def creep(sigma: float = 1e-5, paths: int = 1024, **solver) -> dict:
    """The hardening creep over 1 s (Pa, s); `solver` adds [solver] keys."""
    return {
        "model": "flow",
        "yield": {"kind": "von_mises", "sigma_y": SIGMA_Y, "H": H},
        "viscosity": {"law": "perzyna", "eta_v": ETA_V, "f_ref": F_REF},
        "loading": {"control": "stress", "kind": "constant",
                    "value": [0, 0, 0, 0, 0, Q / math.sqrt(3)]},
        "noise": {"structure": "deviatoric", "sigma": sigma},
        "solver": {"method": "euler", "dt": 0.25, **solver},
        "ensemble": {"paths": paths, "seed": 3},
        "output": {"t_end": 1.0, "times": 2,
                   "variables": ["eps_p_xy", "W_p", "kappa", "steps", "rejected"]},
    }


def final(res: stochpore.Result, var: str) -> dict:
    m = res.moments
    r = m.filter((m["variable"] == var) & (m["t"] == 1.0))
    assert r.height == 1
    return r.row(0, named=True)


def euler_mean_w_p(h: float) -> float:
    return Q * KAPPA_INF * (1 - (1 - B * h) ** round(1 / h))


def test_richardson_extrapolates_the_mean_plastic_work():
    exact = Q * KAPPA_INF * (1 - math.exp(-B))
    plain = stochpore.run(Scene.from_dict(creep()), threads=2, progress=False)
    rich = stochpore.run(Scene.from_dict(creep(richardson=True)), threads=2, progress=False)
    assert rich.plan["richardson"] and rich.plan["weak_order"] == 2.0
    assert plain.plan["weak_order"] == 1.0
    p, r = final(plain, "W_p"), final(rich, "W_p")
    assert abs(p["mean"] - euler_mean_w_p(0.25)) < 5 * p["sem"]
    want = 2 * euler_mean_w_p(0.125) - euler_mean_w_p(0.25)
    assert abs(r["mean"] - want) < 5 * r["sem"]
    # Closer to the exact mean at the same dt by the discrete ratio (17.5 here).
    assert abs(r["mean"] - exact) < abs(p["mean"] - exact) / 10


def ramp(**solver) -> dict:
    """No hardening; q ramps from sigma_y to 1.5e8 Pa over 0.5 s, then holds to 4 s:
    lambda = 0.1 t 1/s, then 0.05 1/s, so kappa(4 s) = 0.0125 + 0.175 = 0.1875 and
    Euler's error is the left-point rule's on the ramp alone, 0.025 dt."""
    d = creep(paths=64)
    d["solver"] = {"method": "euler", "dt": 0.5, **solver}
    d["yield"]["H"] = 0.0
    xy = [0, 0, 0, 0, 0, 1 / math.sqrt(3)]
    d["loading"] = {"control": "stress", "kind": "ramp", "from": [1e8 * x for x in xy],
                    "to": [1.5e8 * x for x in xy], "rise": 0.5}
    d["output"]["t_end"] = 4.0
    return d


def at_end(res: stochpore.Result, var: str) -> float:
    m = res.moments
    return m.filter((m["variable"] == var) & (m["t"] == 4.0))["mean"].item()


def test_adaptive_steps_meet_the_tolerance_with_fewer_steps_than_fixed():
    kappa = 0.1875
    fixed = stochpore.run(Scene.from_dict(ramp(dt=1 / 32)), threads=1, progress=False)
    assert abs(at_end(fixed, "kappa") - kappa - (-0.025 / 32)) < 1e-12
    last = math.inf
    for rtol in (1e-2, 1e-3):
        s = Scene.from_dict(ramp(adaptive=True, rtol=rtol))
        assert s.plan()["adaptive"]
        res = stochpore.run(s, threads=1, progress=False)
        err, steps = abs(at_end(res, "kappa") - kappa), at_end(res, "steps")
        assert err <= rtol * kappa  # the stated tolerance
        assert err < last
        last = err
        assert at_end(res, "rejected") > 0
        # Fixed steps as accurate: dt = err / 0.025 over 4 s.
        assert 3 * steps < 4 / (err / 0.025), (steps, err)


@pytest.mark.parametrize("solver", [
    {"brownian": "tree"},
    {"adaptive": True, "dt_max": 0.25, "rtol": 1e-4},
    {"adaptive": True, "brownian": "tree"},
    {"richardson": True},
])
def test_step_modes_reproducible_for_any_threads_and_chunk(solver):
    s = Scene.from_dict(creep(sigma=0.02, paths=320, **solver))
    a = stochpore.run(s, threads=1, chunk=64, progress=False)
    b = stochpore.run(s, threads=2, chunk=192, progress=False)
    for x, y in [(a.moments, b.moments), (a.events, b.events)]:
        assert_frame_equal(x, y, check_exact=True)


def bad(**solver) -> dict:
    d = copy.deepcopy(creep())
    d["solver"].update(solver)
    return d


@pytest.mark.parametrize(("solver", "start"), [
    ({"adaptive": True, "rtol": 2.0}, "solver.rtol = 2: must be < 1"),
    ({"rtol": 1e-3}, "solver.rtol = 0.001: applies to adaptive steps only"),
    ({"adaptive": True, "atol": -1.0}, "solver.atol = -1: must be > 0"),
    ({"adaptive": True, "dt_min": 1.0}, "solver.dt_min = 1: exceeds the largest step"),
    ({"adaptive": True, "dt_max": float("nan")}, "solver.dt_max = NaN"),
    ({"adaptive": True, "richardson": True}, "solver.richardson = true: extrapolates"),
])
def test_bad_step_values_are_scene_errors_starting_with_the_key(solver, start):
    with pytest.raises(SceneError) as info:
        Scene.from_dict(bad(**solver))
    assert str(info.value).startswith(start), str(info.value)


@pytest.mark.parametrize(("solver", "frags"), [
    ({"brownian": "forest"}, ["solver.brownian", "forest", "stream", "tree"]),
    ({"adaptive": "yes"}, ["solver.adaptive", "true or false"]),
    ({"rtoll": 1e-3}, ["solver.rtoll"]),
])
def test_bad_step_types_are_scene_errors_naming_the_key(solver, frags):
    with pytest.raises(SceneError) as info:
        Scene.from_dict(bad(**solver))
    for f in frags:
        assert f in str(info.value), str(info.value)


def test_richardson_with_a_target_is_refused():
    d = creep(richardson=True)
    d["ensemble"]["target_sem"] = {"relative": 0.01, "variables": ["W_p"]}
    with pytest.raises(SceneError, match=r"^solver\.richardson = true: makes two runs"):
        Scene.from_dict(d)


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("stochpore")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "stochpore.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120)


def test_cli_bad_step_value_exits_2_and_a_good_one_runs(tmp_path: Path):
    good = Scene.from_dict(creep(paths=64, adaptive=True, brownian="tree"))
    p = tmp_path / "adaptive.toml"
    p.write_text(good.to_toml())
    r = cli("run", str(p), "--quiet", "--out", str(tmp_path / "a.csv"))
    assert r.returncode == 0, r.stderr
    p.write_text(good.to_toml().replace("adaptive = true", "adaptive = true\nrtol = 2.0"))
    for verb in ("run", "check"):
        r = cli(verb, str(p), "--quiet") if verb == "run" else cli(verb, str(p))
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith("stochpore: error: solver.rtol = 2"), r.stderr
