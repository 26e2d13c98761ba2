"""The thermal, energy and quasi-static variants from Python: closed-form
oracles, the small-inertia limit, equipartition, events and profiles, the
hard cases, and the errors of scenes these variants cannot run.

Rust-side tests (rust/core/tests/thermal.rs) cover convergence in the shell
count, the energy balance at fine dt and the eta = 0 closed-form temperature.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import polars as pl
import pytest
import stochpore
from stochpore import Scene, SceneError, run

A0, ALPHA0 = 1e-6, 1.3
VOL = A0**3 / (ALPHA0 - 1.0)


def pore(**sections: dict[str, Any]) -> Scene:
    """An isothermal pore; `sections` replace keys section by section."""
    d: dict[str, Any] = {
        "model": "pore",
        "material": {"rho": 1900.0, "Y": 0.0, "eta": 1.0},
        "geometry": {"a0": A0, "alpha0": ALPHA0},
        "loading": {"kind": "step", "P": 6e6},
        "noise": {"kind": "none"},
        "solver": {"method": "euler", "dt": 1e-10},
        "ensemble": {"paths": 1000, "seed": 5},
        "output": {"t_end": 1.5e-7, "times": 3, "variables": ["a"]},
    }
    for k, v in sections.items():
        d[k] = {**d.get(k, {}), **v}
    return Scene.from_dict(d)


def col(res: stochpore.Result, var: str, c: str = "mean") -> np.ndarray:
    return res.moments.filter(pl.col("variable") == var).sort("t")[c].to_numpy()


# ---------------------------------------------------------------------------------------
# Quasi-static variant: deterministic closed forms (MODEL.md, inertia-free oracles)
# ---------------------------------------------------------------------------------------


def test_quasi_static_u_of_t_with_yield():
    # u = ln(alpha/(alpha-1)) relaxes to 3P/(2Y): u(t) = 3P/(2Y) - (3P/(2Y) - u0) e^(-Y t/(2 eta))
    y, eta, p = 1e8, 50.0, 3e8
    t_end = 4.0 * 2 * eta / y
    times = list(np.linspace(0.0, t_end, 9))
    sc = pore(material={"Y": y, "eta": eta}, loading={"P": p}, physics={"inertia": False},
              solver={"method": "heun", "dt": t_end / 20000},
              output={"t_end": t_end, "times": times, "variables": ["alpha"]})
    res = run(sc)
    assert res.plan["variant"] == "quasi-static"
    alpha = col(res, "alpha")
    u = np.log(alpha / (alpha - 1.0))
    u0, u_inf = math.log(ALPHA0 / (ALPHA0 - 1.0)), 3 * p / (2 * y)
    assert u_inf > u0  # above the threshold: the pore shrinks, u grows
    expect = u_inf - (u_inf - u0) * np.exp(-y * np.array(times) / (2 * eta))
    np.testing.assert_allclose(u, expect, rtol=1e-8, atol=0)


def test_quasi_static_alpha_of_t_without_yield():
    # Y = 0: alpha(t) = [1 - ((alpha0 - 1)/alpha0) exp(-3 P t/(4 eta))]^-1
    eta, p = 20.0, 5e8
    t_end = 3.0 * 4 * eta / (3 * p)
    times = list(np.linspace(0.0, t_end, 7))
    sc = pore(material={"eta": eta}, loading={"P": p}, physics={"inertia": False},
              solver={"method": "heun", "dt": t_end / 20000},
              output={"t_end": t_end, "times": times, "variables": ["alpha"], "collapse": 1e-3})
    alpha = col(run(sc), "alpha")
    expect = 1.0 / (1.0 - (ALPHA0 - 1) / ALPHA0 * np.exp(-3 * p * np.array(times) / (4 * eta)))
    np.testing.assert_allclose(alpha, expect, rtol=1e-8, atol=0)


# ---------------------------------------------------------------------------------------
# Quasi-static variant: the small-inertia limit under noise
# ---------------------------------------------------------------------------------------

SIGMA = 2e3  # Pa s^0.5
N_QS = 20000
T_QS = 1.5e-7  # s; 4 eta / (3 P) = 2.2e-7 s, velocity relaxation ~2e-10 s


def naive_quasi_static(reading: str) -> tuple[float, float]:
    """Mean of a at T_QS (and its sem) for the overdamped equation read
    naively: 'ito' (no noise-induced drift) or 'stratonovich' (+ s s'/2).
    Euler-Maruyama in numpy with absorbing collapse, as the engine."""
    eta, p, sig = 1.0, 6e6, SIGMA
    rng = np.random.default_rng(11)
    steps, n = 1000, 3 * N_QS
    h = T_QS / steps
    a = np.full(n, A0)
    alive = np.ones(n, bool)

    def gain(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b = np.cbrt(a**3 + VOL)
        mob = a / (4 * eta * (1 - (a / b) ** 3))
        return -mob * p, mob * 2 * sig * np.log(b / a)

    for _ in range(steps):
        mu, s = gain(a)
        if reading == "stratonovich":
            e = 1e-6 * a
            mu = mu + 0.5 * s * (gain(a + e)[1] - s) / e
        new = np.where(alive, a + mu * h + s * math.sqrt(h) * rng.standard_normal(n), a)
        dead = new <= 0.01 * A0
        alive &= ~dead
        a = np.where(dead, 0.01 * A0, new)
    return float(a.mean()), float(a.std(ddof=1) / math.sqrt(n))


def test_quasi_static_matches_the_inertial_model_in_the_small_inertia_limit():
    """The velocity relaxes ~1e3 times faster than the pore moves. The
    quasi-static SDE with its noise-induced drift reproduces the inertial
    model's mean and std of a within 5 standard errors; both naive readings of
    the overdamped equation miss it by more."""
    noise = {"kind": "constant", "sigma0": SIGMA}
    out = {"t_end": T_QS, "times": 3}
    qs = run(pore(physics={"inertia": False}, noise=noise, solver={"dt": T_QS / 1000},
                  output=out), paths=N_QS, threads=2, progress=False)
    # Heun resolves the velocity (lambda dt = 0.05 at a0); paths stay above the
    # radius where that dt would be explicitly unstable.
    inert = run(pore(noise=noise, solver={"method": "heun", "dt": 1.1e-11}, output=out),
                paths=N_QS, threads=2, progress=False)
    assert qs.plan["variant"] == "quasi-static"
    assert "noise-induced" in " ".join(qs.plan["reasons"])
    for k in (1, 2):
        m_q, m_i = col(qs, "a")[k], col(inert, "a")[k]
        se = math.hypot(col(qs, "a", "sem")[k], col(inert, "a", "sem")[k])
        assert abs(m_q - m_i) < 5 * se, (k, m_q, m_i, se)
        s_q, s_i = col(qs, "a", "std")[k], col(inert, "a", "std")[k]
        se_std = math.hypot(s_q, s_i) / math.sqrt(2 * N_QS)
        assert abs(s_q - s_i) < 5 * se_std, (k, s_q, s_i, se_std)
    m_i, se_i = col(inert, "a")[2], col(inert, "a", "sem")[2]
    for reading in ("ito", "stratonovich"):
        m, se = naive_quasi_static(reading)
        assert abs(m - m_i) > 5 * math.hypot(se, se_i), (reading, m, m_i)


# ---------------------------------------------------------------------------------------
# Consistent fluctuation-dissipation noise: equipartition
# ---------------------------------------------------------------------------------------


def test_fdt_noise_equipartitions_the_velocity():
    """Y = 0, P = 0: <M v^2 / 2> = theta / 2 with M = 4 pi rho a^3 (1 - a/b)."""
    theta = 1e-19  # J: the pore wanders ~1e-8 m over the run
    eta, rho = 1e-3, 1900.0
    lam = 4 * eta * 2.4 / (rho * A0**2)  # damping rate at a0 (1/s), 1 + x + x^2 ~ 2.4
    dt = 0.05 / lam
    t_end = 30.0 / lam
    sc = pore(material={"rho": rho, "eta": eta}, loading={"P": 0.0},
              noise={"kind": "fdt", "theta": theta}, solver={"method": "heun", "dt": dt},
              output={"t_end": t_end, "times": [0.0, 20 / lam, 25 / lam, t_end],
                      "variables": ["kinetic", "a"]})
    n = 4000
    res = run(sc, paths=n, threads=2, progress=False)
    assert res.plan["variant"] == "isothermal-energy"
    a = col(res, "a")
    assert abs(a[-1] / A0 - 1) < 0.05  # the pore wanders little: a fixed mass
    for k in (1, 2, 3):
        kin, sem = col(res, "kinetic")[k], col(res, "kinetic", "sem")[k]
        # Heun's stationary variance is off by O((lambda dt)^2) ~ 3e-3: far below 5 sem
        assert abs(kin - theta / 2) < 5 * sem, (k, kin / (theta / 2), sem / (theta / 2))


def test_draft_fd_noise_equals_constant_noise_at_its_strength():
    """Isothermal: sigma^2 = c_fd 2 T0 eta (b - a) + sigma_m^2 at each radius.
    With a pore held still by its yield stress plus small noise, the velocity
    spread after one step equals the constant-noise one at the strength the
    formula gives at a0."""
    eta, t0, c_fd, sig_m = 2.0, 300.0, 1e3, 50.0
    b0 = A0 * (ALPHA0 / (ALPHA0 - 1)) ** (1 / 3)
    sigma = math.sqrt(c_fd * 2 * t0 * eta * (b0 - A0) + sig_m**2)
    common = {"material": {"eta": eta}, "loading": {"P": 0.0}, "physics": {"T0": t0},
              "solver": {"method": "euler", "dt": 1e-13},
              "output": {"t_end": 1e-13, "times": 2, "variables": ["v"]}}
    fd = run(pore(noise={"kind": "draft_fd", "c_fd": c_fd, "sigma_m": sig_m}, **common),
             paths=2000, progress=False)
    cst = run(pore(noise={"kind": "constant", "sigma0": sigma}, **common),
              paths=2000, progress=False)
    # One Euler step from rest: v = g(a0) dW, the same streams: equal to rounding.
    np.testing.assert_allclose(col(fd, "v", "std")[1], col(cst, "v", "std")[1], rtol=1e-12)


# ---------------------------------------------------------------------------------------
# Thermal scenes: events, profiles, energy diagnostics
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hotspot() -> stochpore.Result:
    sc = Scene.builtin("hmx-hotspot").replace(
        physics={"shells": 24}, solver={"dt": 4e-12}, output={"times": 11}
    )
    return run(sc, paths=128, threads=2, progress=False)


def test_hotspot_events_and_hitting_times(hotspot: stochpore.Result):
    e = hotspot.events
    assert set(e["event"].unique()) == {"collapse", "melting", "ignition"}
    last = e.group_by("event").agg(pl.col("fraction").last(), pl.col("t_hit_mean").last(),
                                   pl.col("count").last())
    fr = dict(zip(last["event"], last["fraction"], strict=True))
    # the hot layer melts and ignites before the pore closes
    assert fr["melting"] > 0.5 and fr["ignition"] >= fr["melting"]
    hit = dict(zip(last["event"], last["t_hit_mean"], strict=True))
    assert hit["ignition"] < hit["melting"] < hit["collapse"]
    for name in ("collapse", "melting", "ignition"):
        sub = e.filter(pl.col("event") == name).sort("t")
        c = sub["count"].to_numpy().astype(int)
        assert (np.diff(c) >= 0).all()  # first hits accumulate
        reached = sub.filter(pl.col("count") > 0)
        assert (reached["t_hit_q95"] <= reached["t"]).all()
        f = sub["fraction"].to_numpy()
        np.testing.assert_allclose(sub["sem"].to_numpy(), np.sqrt(f * (1 - f) / 128), rtol=1e-12)


def test_hotspot_profiles(hotspot: stochpore.Result):
    t_mid = float(hotspot.moments["t"].unique().sort()[5])
    prof = hotspot.profiles(t_mid)
    # 24 Gauss-Legendre nodes (6 panels) and the surface point m = 0
    assert prof.height == 25
    assert prof["shell"].to_list() == list(range(25))
    assert prof["m"][0] == 0.0
    # Lagrangian coordinates grow outwards; the hot layer is at the surface
    assert (np.diff(prof["m"].to_numpy()) > 0).all()
    assert (np.diff(prof["R0"].to_numpy()) > 0).all()
    temp = prof["T_mean"].to_numpy()
    assert temp[0] > temp[-1] >= 300.0
    assert (prof["T_q05"] <= prof["T_q95"]).all()
    # T_surface is the surface point's own temperature
    ts = hotspot.moments.filter((pl.col("variable") == "T_surface") & (pl.col("t") == t_mid))
    assert ts["mean"][0] == pytest.approx(temp[0], rel=1e-12)
    with pytest.raises(ValueError, match="not an output time"):
        hotspot.profiles(t_mid * 1.01 + 1e-12)


def test_thermal_runs_report_the_energy_balance(hotspot: stochpore.Result):
    assert {"work", "balance"} <= set(hotspot.variables)
    d = hotspot.diagnostics["energy_balance"]
    assert d is not None and math.isfinite(d["relative"])
    # with noise the balance books the random stress's work, and closes
    assert "noise_work" in hotspot.variables
    assert d["contains"] == "work + noise_work - kinetic - heat"
    assert d["relative"] < 1e-3, d


# ---------------------------------------------------------------------------------------
# Hard cases
# ---------------------------------------------------------------------------------------


def cold_hmx(**o: Any) -> Scene:
    return Scene.from_dict({
        "model": "pore", "material": {"name": "HMX"},
        "geometry": {"a0": 5e-6, "alpha0": 1.3}, "loading": {"kind": "step", "P": 2e9},
        "physics": {"thermal": True, "shells": 16, "T0": 300.0},
        "solver": o.get("solver", {"method": "heun", "dt": 1e-12}),
        "output": {"t_end": 2e-9, "times": 5, "variables": ["a", "T_surface", "T_max"]},
    })


def test_cold_stiff_hmx_explicit_refuses_with_the_stable_dt():
    sc = cold_hmx()
    plan = sc.plan()
    limit = plan["stability"]["dt_limit_at_a0"]
    assert limit < 1e-12  # 5.7e4 Pa s at 300 K
    with pytest.raises(SceneError, match=r"solver\.dt.*explicit stability limit") as e:
        run(sc)
    assert f"{limit:.3e}" in str(e.value)


def test_cold_stiff_hmx_implicit_is_stable_at_100x_the_limit():
    limit = cold_hmx().plan()["stability"]["dt_limit_at_a0"]
    res = run(cold_hmx(solver={"method": "implicit", "dt": 100 * limit}))
    a = col(res, "a")
    assert np.isfinite(res.moments["mean"].to_numpy()).all()
    assert (np.diff(a) <= 0).all() and a[-1] < A0 * 5  # creeps inward
    ref = run(cold_hmx(solver={"method": "implicit", "dt": 2 * limit}))
    np.testing.assert_allclose(a, col(ref, "a"), rtol=1e-4)


def test_melting_drops_the_yield_and_viscosity_without_blowing_up():
    sc = Scene.builtin("hmx-hotspot").replace(
        noise={"kind": "none"}, physics={"shells": 24}, solver={"dt": 4e-12},
        output={"times": 21, "profiles": False})
    res = run(sc)
    ev = res.events.filter(pl.col("event") == "melting").sort("t")
    assert ev["fraction"][-1] == 1.0
    t_melt = ev["t_hit_mean"][-1]
    m = res.moments
    assert np.isfinite(m["mean"].to_numpy()).all()
    after = m.filter((pl.col("variable") == "T_surface") & (pl.col("t") > t_melt))
    assert (after["mean"] >= 550.0).all()
    # collapse after melting, with the stopping state reported
    ec = res.events.filter(pl.col("event") == "collapse").sort("t")
    assert ec["fraction"][-1] == 1.0 and ec["t_hit_mean"][-1] > t_melt


def test_near_total_collapse_freezes_finite_state():
    sc = Scene.builtin("hmx-hotspot").replace(
        noise={"kind": "none"}, physics={"shells": 16}, solver={"dt": 4e-12},
        output={"times": 5, "profiles": False, "collapse": 1e-3,
                "variables": ["a", "v", "T_surface", "T_max", "kinetic", "heat", "work"]})
    res = run(sc)
    m = res.moments
    assert np.isfinite(m["mean"].to_numpy()).all()
    assert col(res, "a")[-1] == pytest.approx(1e-3 * 1e-5, rel=1e-15)
    assert col(res, "v")[-1] == 0.0
    # a collapsed path keeps the temperatures and energies it had at the
    # crossing a = a_min (MODEL.md: it stops there)
    assert col(res, "T_surface")[-1] == col(res, "T_surface")[-2]
    assert col(res, "kinetic")[-1] > 0


def test_step_from_rest_rayleigh_limit_in_the_thermal_variant():
    """Y1 = 0, eta = 0 (a closed-form thermal plan): t_c -> 0.914681 a0 sqrt(rho/P)."""
    p, rho = 1e9, 2700.0
    t_r = 0.914681 * A0 * math.sqrt(rho / p)
    dev = []
    for k in (10.0, 40.0):
        sc = Scene.from_dict({
            "model": "pore", "material": {"name": "Al-6061", "Y1": 0.0},
            "geometry": {"a0": A0, "b0": k * A0}, "loading": {"kind": "step", "P": p},
            "physics": {"thermal": True, "shells": 8},
            "solver": {"method": "heun", "dt": 2e-14},
            "output": {"t_end": 1.02 * t_r, "times": 3, "variables": ["a"],
                       "collapse": 1e-3}})
        res = run(sc)
        assert res.plan["variant"] == "thermal-closed-form"
        ev = res.events.filter(pl.col("event") == "collapse")
        assert ev["fraction"][-1] == 1.0
        tc = ev["t_hit_mean"][-1]
        # finite b: t/t_R lies in [sqrt(1 - a0/b_min), 1], b_min^3 = V (as for the
        # isothermal test in test_physics.py), plus one step
        b_min = ((k * A0) ** 3 - A0**3) ** (1 / 3)
        assert math.sqrt(1 - A0 / b_min) * t_r - 2e-14 <= tc <= t_r + 2e-14, (k, tc / t_r)
        dev.append(abs(tc / t_r - 1))
    assert dev[1] < dev[0] / 2, dev  # tends to t_R as alpha0 -> 1


def test_stick_slip_near_the_threshold_arrests_exactly():
    """Al-6061 (rate-independent) just above its cold threshold (2.70e8 Pa): the
    pore moves, overshoots the static radius by inertia, heats, and stops for
    good: v = 0 exactly after the arrest, a and the temperatures frozen, no
    chattering."""
    sc = Scene.builtin("hmx-hotspot").replace(
        material={"name": "Al-6061"}, noise={"kind": "none"}, loading={"P": 2.8e8},
        physics={"shells": 16}, solver={"dt": 2e-11},
        output={"t_end": 2e-7, "times": 7, "profiles": False,
                "variables": ["a", "v", "T_max", "heat"]})
    res = run(sc)
    assert res.plan["variant"] == "thermal-closed-form"
    a, v, tmax = col(res, "a"), col(res, "v"), col(res, "T_max")
    assert a[1] < 1e-5  # it moved
    assert (v[-4:] == 0.0).all()
    assert a[-4] == a[-1] and tmax[-4] == tmax[-1] > 300.0
    # it stopped beyond the static radius: alpha_eq = 1/(1 - exp(-3P/(2Y(T0))))
    vol = (1e-5) ** 3 / (ALPHA0 - 1)
    alpha_end = (a[-1] ** 3 + vol) / vol
    y0 = 2.76e8
    alpha_eq = 1 / (1 - math.exp(-3 * 2.8e8 / (2 * y0)))
    assert alpha_end < alpha_eq < ALPHA0
    assert res.events.filter(pl.col("event") == "collapse")["fraction"][-1] == 0.0


# ---------------------------------------------------------------------------------------
# Scenes the variants refuse, each naming the key
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(("sections", "match"), [
    ({"output": {"variables": ["a", "T_surface"]}}, r"output\.variables = T_surface.*thermal"),
    ({"output": {"T_ign": 600.0}}, r"output\.T_ign.*thermal"),
    ({"physics": {"thermal": True, "shells": 1}, "material": {"name": "HMX"}},
     r"physics\.shells = 1"),
    ({"physics": {"thermal": True}, "material": {"name": "HMX", "Y": 1e8, "eta": None}},
     r"material\.Y = 1e8.*thermal"),
    ({"physics": {"inertia": False}, "material": {"Y": 1e7},
      "noise": {"kind": "constant", "sigma0": 1e3}}, r"physics\.inertia.*Y = 0"),
    ({"physics": {"inertia": False}, "noise": {"kind": "constant", "sigma0": 1e3},
      "solver": {"method": "heun"}}, r"solver\.method = heun.*Stratonovich"),
    ({"physics": {"inertia": "sometimes"}}, r"physics\.inertia"),
    ({"noise": {"kind": "fdt", "sigma0": 1.0}}, r"noise\.sigma0.*fdt"),
    ({"noise": {"kind": "fdt", "theta": -1.0}}, r"noise\.theta = -1"),
    ({"noise": {"kind": "draft_fd"}}, r"noise\.c_fd = missing"),
])
def test_bad_variant_settings(sections: dict[str, Any], match: str):
    d = pore().to_dict()
    for k, v in sections.items():
        d[k] = {**d.get(k, {}), **v}
        d[k] = {kk: vv for kk, vv in d[k].items() if vv is not None}
    with pytest.raises(SceneError, match=match):
        Scene.from_dict(d).plan()


def test_check_reports_the_expected_steps_of_adaptive_thermal_runs():
    # The estimate is the noise-free path's accepted steps; a noisy run's mean step
    # count must be of that size (noise adds refinements, collapse ends paths early).
    sc = Scene.builtin("hmx-hotspot").replace(ensemble={"paths": 32},
                                              output={"profiles": False})
    text = sc.describe()
    m = re.search(r"expected steps\s+about (\d+) per path", text)
    assert m, text
    expected = float(m.group(1))
    res = run(sc, progress=False)
    steps = res.moments.filter(pl.col("variable") == "steps").sort("t")["mean"][-1]
    assert 0.5 * expected <= steps <= 2.0 * expected, (steps, expected)
    assert "expected steps" not in Scene.builtin("iso-bench").describe()
