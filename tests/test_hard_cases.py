"""Hard cases of the isothermal pore (MODEL.md section 4; issue 5, item 6).

Each test fails if the solver misbehaves, against an analytic oracle, a
conservation law, an independent integration (scipy) or a convergence order;
never against the engine's own earlier output. Statistical assertions use
fixed seeds and tolerances of 5 Monte Carlo standard errors, computed in the
test. Runs that compare step sizes use tree Brownian paths (halving dt refines
the same path), so their differences are paired per path and the standard
error of a difference is that of the per-path differences.

Cases covered elsewhere and not repeated here: cold stiff HMX (implicit at
100x the explicit limit), melting, near-total collapse of a thermal pore and
stick-slip at the threshold (test_thermal.py); the deterministic convergence
of step, ramp, pulse and table loadings against scipy (test_physics.py);
tables staying finite under strong noise for euler and heun (test_physics.py,
rust/core/tests/oracles.rs); Perzyna with tiny eta_v (flow_hard.rs).

1. Strong noise near the boundaries a -> 0 and a -> b. b^3 = a^3 + V, so
   a/b = (1 - 1/alpha)^(1/3): a -> b is a thin shell, large distension alpha
   (porosity -> 1), approached from a large alpha0 and driven further by
   tension (P < 0). alpha0 -> 1 is the opposite, a small pore in a thick shell.
2. Long horizons: 1e6 deterministic steps, energy balance and V.
3. Pulse loading and unloading: arrest (energy root), coasting (energy
   conservation, collapse time by quadrature), and the same under noise.
4. Bad inputs in these regimes: errors naming the key, never NaN or garbage.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import polars as pl
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq
from stochpore import Result, Scene, SceneError, SimulationError, run

THREADS = 2
METHODS = ["euler", "heun", "implicit", "platen15"]
RHO = 1900.0
A0 = 1e-6


def scene(d: dict[str, Any]) -> Scene:
    return Scene.from_dict({"model": "pore", **d})


def series(res: Result, var: str, col: str = "mean") -> np.ndarray:
    return res.moments.filter(pl.col("variable") == var).sort("t")[col].to_numpy()


def per_path(res: Result, var: str, n: int) -> np.ndarray:
    """(paths, output times) array of one variable from the paths table."""
    p = res.paths.filter(pl.col("variable") == var).sort(["path", "t"])
    assert p["path"].n_unique() == n
    return p["value"].to_numpy().reshape(n, -1)


def paired(x: np.ndarray) -> tuple[float, float]:
    """Mean and standard error of per-path values (a paired difference)."""
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(x.size))


# ---------------------------------------------------------------------------------------
# 1. Strong noise near the boundaries
# ---------------------------------------------------------------------------------------

# name: material, geometry (alpha0), loading, noise, collapse fraction
NOISY: dict[str, dict[str, Any]] = {
    # thick shell under compression above its threshold (9.8e7 Pa), uniform noise:
    # about half the paths collapse, others are thrown out to 4 a0
    "to-zero": {"material": {"rho": RHO, "Y": 1e8, "eta": 0.01}, "alpha0": 1.3,
                "loading": {"kind": "step", "P": 5e8},
                "noise": {"kind": "constant", "sigma0": 1e5, "spatial": "uniform"}},
    # thin shell (porosity 0.98) under tension, white noise (its gain grows as the
    # shell thins): paths expand to alpha ~ 2e8 (1 - a/b ~ 2e-9), others collapse
    "to-b-white": {"material": {"rho": RHO, "Y": 1e7, "eta": 0.01}, "alpha0": 50.0,
                   "loading": {"kind": "step", "P": -2e6},
                   "noise": {"kind": "constant", "sigma0": 100.0, "spatial": "white"}},
    # very thin shell (porosity 0.999) under tension, uniform noise: a/b -> 1 - 2.5e-6
    "to-b-uniform": {"material": {"rho": RHO, "Y": 1e6, "eta": 1e-3}, "alpha0": 1e3,
                     "loading": {"kind": "step", "P": -1e6},
                     "noise": {"kind": "constant", "sigma0": 3e4, "spatial": "uniform"}},
}
COLLAPSE = 0.02
T_NOISY = 1e-9
N_NOISY = 2000
H_NOISY = 1e-12  # runs at H, H/2, H/4


def vol(alpha0: float) -> float:
    return A0**3 / (alpha0 - 1.0)


def noisy_scene(case: str, method: str, dt: float) -> Scene:
    c = NOISY[case]
    return scene({
        "material": c["material"], "geometry": {"a0": A0, "alpha0": c["alpha0"]},
        "loading": c["loading"], "noise": c["noise"],
        "solver": {"method": method, "dt": dt, "brownian": "tree"},
        "ensemble": {"paths": N_NOISY, "seed": 11},
        "output": {"t_end": T_NOISY, "times": 11, "variables": ["a", "v", "b"],
                   "collapse": COLLAPSE, "sample_paths": N_NOISY, "quantiles": []},
    })


@cache
def noisy_run(case: str, method: str, dt: float) -> Result:
    res = run(noisy_scene(case, method, dt), threads=THREADS, progress=False)
    assert res.plan["warnings"] == [], res.plan["warnings"]
    return res


def gain_stress(case: str, a: float) -> float:
    """Noise stress gain at radius a (Pa s^0.5), MODEL.md section 1."""
    c = NOISY[case]
    b = (a**3 + vol(c["alpha0"])) ** (1 / 3)
    s = c["noise"]["sigma0"]
    if c["noise"]["spatial"] == "uniform":
        return 2.0 * math.log(b / a) * s
    return 2.0 * s * math.sqrt(1.0 / a - 1.0 / b)


@pytest.mark.parametrize("case", ["to-zero", "to-b-white"])
def test_strong_noise_dominates_the_drift(case: str):
    """The cases really are noise-dominated: over the run, the noise impulse's
    spread gain * sqrt(t) exceeds the deterministic impulse (|P| + 2 Y ln(b/a)) t
    at a0, so the noise decides which boundary a path heads for. Towards a -> 0
    the uniform gain grows like ln(b/a) and dominates further; towards a -> b
    the white gain 2 sigma0 sqrt(1/a - 1/b) falls like 1/a^2 and the tension
    takes over once the shell is thin (so paths run on to alpha ~ 1e8)."""
    c = NOISY[case]
    v, y, p = vol(c["alpha0"]), c["material"]["Y"], abs(c["loading"]["P"])

    def ratio(a: float) -> float:
        b = (a**3 + v) ** (1 / 3)
        drift = (p + 2 * y * math.log(b / a)) * T_NOISY
        return gain_stress(case, a) * math.sqrt(T_NOISY) / drift

    assert ratio(A0) > 3.0, ratio(A0)
    if case == "to-zero":
        assert ratio(2 * COLLAPSE * A0) > ratio(A0)
    else:
        assert ratio(20 * A0) < 1.0 < ratio(A0)


def check_invariants(res: Result, case: str) -> np.ndarray:
    """Physical invariants on every recorded path; returns the collapsed mask
    (paths, times)."""
    n, alpha0 = N_NOISY, NOISY[case]["alpha0"]
    a, v, b = (per_path(res, x, n) for x in ("a", "v", "b"))
    m = res.moments
    for c in ("mean", "std", "min", "max"):
        assert np.isfinite(m[c].to_numpy()).all(), c
    assert np.isfinite(a).all() and np.isfinite(v).all() and np.isfinite(b).all()
    a_min = COLLAPSE * A0
    dead = a == a_min
    assert (a > 0).all()
    assert ((a > a_min) | dead).all(), "a path below the collapse radius"
    assert (b > a).all(), "a >= b: the shell has no thickness"
    # b^3 - a^3 = V to rounding: b = a (1 + V/a^3)^(1/3) carries a few ulp, b^3
    # three times that (measured max 1e-15 b^3)
    np.testing.assert_array_less(np.abs(b**3 - a**3 - vol(alpha0)), 1e-14 * b**3)
    # collapsed paths stay frozen at the collapse radius with v = 0, never resurrected
    assert (v[dead] == 0.0).all()
    assert (dead[:, 1:] >= dead[:, :-1]).all(), "a collapsed path reopened"
    # every path is sampled, so the event counts are the frozen paths
    ev = res.events.filter(pl.col("event") == "collapse").sort("t")
    np.testing.assert_array_equal(ev["count"].to_numpy(), dead.sum(axis=0))
    assert (ev["n"].to_numpy() == n).all()
    return dead


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", list(NOISY))
def test_strong_noise_invariants_and_collapse_fraction(case: str, method: str):
    """On every recorded path: 0 < a < b, b^3 - a^3 = V, collapsed paths frozen
    at a_min with v = 0; and the collapsed fraction at t_end agrees between dt
    and dt/4 on the same Brownian paths within 5 paired standard errors (a
    solver mishandling the boundary would lose or gain collapses as dt changes)."""
    dead = {}
    for dt in (H_NOISY, H_NOISY / 4):
        dead[dt] = check_invariants(noisy_run(case, method, dt), case)
    d = dead[H_NOISY][:, -1].astype(float) - dead[H_NOISY / 4][:, -1]
    mean, se = paired(d)
    assert abs(mean) <= 5 * se, (case, method, mean, se, np.abs(d).sum())
    # and so within the (much larger) unpaired error of two independent ensembles
    f = dead[H_NOISY][:, -1].mean()
    assert abs(mean) <= 5 * math.sqrt(2 * f * (1 - f) / N_NOISY)
    if case != "to-b-uniform":
        assert 0.2 < f < 0.8, f  # a mixed ensemble: the boundary is really visited
    if case.startswith("to-b"):
        a = per_path(noisy_run(case, method, H_NOISY), "a", N_NOISY)
        alpha_max = (a.max() ** 3 + vol(NOISY[case]["alpha0"])) / vol(NOISY[case]["alpha0"])
        assert alpha_max > 1e5, alpha_max  # far into the thin-shell regime


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", ["to-zero", "to-b-white"])
def test_strong_noise_mean_converges_at_the_weak_order(case: str, method: str):
    """Richardson check on the mean of a at each output time, from runs at h,
    h/2, h/4 on the same paths: with weak order p, D1 = m(h) - m(h/2) and
    D2 = m(h/2) - m(h/4) satisfy D1 = 2^p D2 up to higher order, within 5 paired
    standard errors at every output time; p is the plan's declared weak order.
    For euler and implicit the differences are resolved (|D2| > 5 SE at the best
    resolved time, measured 12-16 SE), and there the relation of order 2
    (D1 = 4 D2) is rejected at > 4 SE (measured 7-11): a real test of order 1.
    heun and platen15 are converged below the Monte Carlo resolution here, so
    for them this only bounds the differences."""
    runs = [noisy_run(case, method, H_NOISY / 2**i) for i in range(3)]
    p = runs[0].plan["weak_order"]
    a = [per_path(r, "a", N_NOISY) / A0 for r in runs]
    d1, d2 = a[0] - a[1], a[1] - a[2]
    for k in range(1, d1.shape[1]):
        e, se_e = paired(d1[:, k] - 2**p * d2[:, k])
        assert abs(e) <= 5 * se_e, (case, method, p, k, paired(d1[:, k]), paired(d2[:, k]))
    if method in ("euler", "implicit"):
        assert p == 1.0
        z = [abs(m) / se for m, se in (paired(d2[:, k]) for k in range(1, d1.shape[1]))]
        k = 1 + int(np.argmax(z))
        assert z[k - 1] > 5, (case, method, z)
        e2, se2 = paired(d1[:, k] - 4 * d2[:, k])
        assert abs(e2) > 4 * se2, (case, method, k, e2, se2)


# ---------------------------------------------------------------------------------------
# 2. Long horizons: 1e6 deterministic steps
# ---------------------------------------------------------------------------------------

ALPHA_L = 1.3
PERIOD = 1e-8
CYCLES = 50
T_LONG = CYCLES * PERIOD
H_LONG = 5e-13  # 1e6 steps


def cyclic_scene(method: str, dt: float, y: float, eta: float, p0: float) -> Scene:
    """P = p0 cos(2 pi t / PERIOD) as a table of 32 points per period."""
    tt = np.linspace(0.0, T_LONG, CYCLES * 32 + 1)
    vals = p0 * np.cos(2 * math.pi * tt / PERIOD)
    return scene({
        "material": {"rho": RHO, "Y": y, "eta": eta}, "geometry": {"a0": A0, "alpha0": ALPHA_L},
        "loading": {"kind": "table", "times": tt.tolist(), "values": vals.tolist()},
        "noise": {"kind": "none"}, "solver": {"method": method, "dt": dt},
        "output": {"t_end": T_LONG, "times": 51,
                   "variables": ["a", "v", "b", "work", "kinetic", "heat", "balance"]},
    })


def energy_residual(res: Result) -> tuple[np.ndarray, float]:
    """|work - kinetic - heat| at the output times relative to max |work|, and the
    relative figure of Result.diagnostics."""
    w, bal = series(res, "work"), series(res, "balance")
    d = res.diagnostics["energy_balance"]
    assert d is not None
    assert d["relative"] == pytest.approx(np.abs(bal).max() / np.abs(w).max(), rel=1e-12)
    return np.abs(bal) / np.abs(w).max(), d["relative"]


def assert_volume_conserved(res: Result) -> None:
    a, b = series(res, "a"), series(res, "b")
    np.testing.assert_array_less(np.abs(b**3 - a**3 - vol(ALPHA_L)), 1e-14 * b**3)


def test_long_horizon_inviscid_energy_is_conserved():
    """Y = eta = 0 under P = p0 cos(omega t), 50 periods, 1e6 Heun steps: no heat,
    so work = kinetic exactly. A second-order scheme's energy error grows at most
    like t h^2: relative residual <= omega t (omega h)^2 (a unit constant per
    radian). Halving h divides it by 4 at every output time (truncation error,
    not an instability); and V is conserved at every output. (Its speed is the
    benchmarks' business, not a test's.)"""
    p0 = 1e6
    res = run(cyclic_scene("heun", H_LONG, 0.0, 0.0, p0), progress=False)
    assert res.plan["steps"] >= 1_000_000 and res.plan["paths"] == 1
    a = series(res, "a")
    # the pore ratchets inwards (the v^2 term) but stays open: a real long run
    assert 0.3 * A0 < a.min() < 0.9 * A0 and res.events["count"].max() == 0
    assert (series(res, "heat") == 0.0).all()
    assert_volume_conserved(res)
    rel, diag = energy_residual(res)
    omega = 2 * math.pi / PERIOD
    bound = omega * T_LONG * (omega * H_LONG) ** 2
    assert diag < bound, (diag, bound)
    # order 2 in h at every output time past the start: the residual is truncation
    # error all along the run, not an instability (which would grow with t at a
    # rate that does not scale as h^2)
    coarse, _ = energy_residual(run(cyclic_scene("heun", 2 * H_LONG, 0.0, 0.0, p0),
                                    progress=False))
    order = np.log2(coarse[5:] / rel[5:])  # measured 2.5 early, 2.1 at the end
    assert (order > 1.7).all() and (order < 2.7).all(), order


@pytest.mark.parametrize(("method", "order"), [("heun", 2), ("euler", 1), ("implicit", 1)])
def test_long_horizon_dissipative_energy_balance(method: str, order: int):
    """Yield and viscosity under the same cyclic loading (above the threshold:
    the pore moves, stops and restarts every half period), 1e6 steps: work =
    kinetic + heat to a residual below omega t (omega h)^order, heat never
    decreases (dissipation >= 0), V conserved, and halving h shrinks the
    residual by about 2^order (heun: by >= 2.5, its arrests are resolved at
    first order in time; measured 3.3)."""
    y, eta, p0 = 1e6, 1e-3, 1e7
    res = run(cyclic_scene(method, H_LONG, y, eta, p0), progress=False)
    assert res.plan["steps"] >= 1_000_000
    assert_volume_conserved(res)
    heat = series(res, "heat")
    assert heat[-1] > 0 and (np.diff(heat) >= 0).all()
    rel, diag = energy_residual(res)
    omega = 2 * math.pi / PERIOD
    bound = omega * T_LONG * (omega * H_LONG) ** order
    assert diag < bound, (diag, bound)
    coarse, _ = energy_residual(run(cyclic_scene(method, 2 * H_LONG, y, eta, p0),
                                    progress=False))
    ratio = coarse.max() / rel.max()
    assert ratio > (2.5 if order == 2 else 1.6), ratio


# ---------------------------------------------------------------------------------------
# 3. Pulse loading and unloading
# ---------------------------------------------------------------------------------------

B0_P = 2e-6
VOL_P = B0_P**3 - A0**3
P_PULSE, DUR = 1e9, 3e-10
Y_P = 1e8
TAU = A0 * math.sqrt(RHO / P_PULSE)  # inertial time, 1.38 ns


def outer(a: float) -> float:
    return (a**3 + VOL_P) ** (1 / 3)


def kinetic(a: float, v: float) -> float:
    """2 pi rho a^4 v^2 (1/a - 1/b) (J), MODEL.md."""
    return 2 * math.pi * RHO * a**4 * v * v * (1 / a - 1 / outer(a))


def yield_work(a1: float, a2: float, y: float) -> float:
    """int_a1^a2 4 pi s^2 2 Y ln(b(s)/s) ds in closed form (u = s^3)."""
    def prim(u: float) -> float:
        return (u + VOL_P) * math.log(u + VOL_P) - u * math.log(u)

    return 4 * math.pi / 3 * 2 * y / 3 * (prim(a2**3) - prim(a1**3))


@cache
def pulse_reference(y: float) -> tuple[float, float]:
    """a and v at the end of the pulse for eta = 0 (scipy, tight), the pore
    collapsing from rest (P > 2 Y ln(b0/a0))."""
    def rhs(_t, s):
        a, v = s
        b = outer(a)
        x = a / b
        acc = (2 * y * math.log(b / a) - P_PULSE
               - RHO * v * v * (2 * (1 - x) - 0.5 * (1 - x**4))) / (RHO * a * (1 - x))
        return [v, acc]

    sol = solve_ivp(rhs, (0.0, DUR), [A0, 0.0], method="DOP853", rtol=1e-13,
                    atol=[1e-14 * A0, 1e-10])
    assert sol.success
    a_d, v_d = (float(x) for x in sol.y[:, -1])
    # the solve obeys the energy integral (MODEL.md) to 1e-12
    e_d = 4 * math.pi / 3 * P_PULSE * (A0**3 - a_d**3) - yield_work(a_d, A0, y)
    assert kinetic(a_d, v_d) == pytest.approx(e_d, rel=1e-11)
    return a_d, v_d


def pulse_scene(method: str, dt: float, y: float, t_end: float, times: list[float],
                variables: list[str], noise: dict[str, Any] | None = None,
                eta: float = 0.0, paths: int = 1, collapse: float = 1e-3) -> Scene:
    return scene({
        "material": {"rho": RHO, "Y": y, "eta": eta}, "geometry": {"a0": A0, "b0": B0_P},
        "loading": {"kind": "pulse", "P": P_PULSE, "duration": DUR},
        "noise": noise or {"kind": "none"},
        # tree paths when noisy, so that halving dt refines the same path
        "solver": {"method": method, "dt": dt, "brownian": "tree" if noise else "stream"},
        "ensemble": {"paths": paths, "seed": 3},
        "output": {"t_end": t_end, "times": times, "variables": variables, "collapse": collapse,
                   "sample_paths": paths if noise else 0, "quantiles": []},
    })


# deterministic order of each scheme on this path, and its error constant C in
# err <= C (dt/tau)^order (measured C: euler 0.05, implicit 0.11, heun 0.53, platen15 <= 0.12)
PULSE_ORDER = {"euler": 1, "implicit": 1, "heun": 2, "platen15": 2}


@pytest.mark.parametrize("method", METHODS)
def test_pulse_arrest_at_the_energy_root(method: str):
    """eta = 0, Y > 0: after the pulse (P = 0) yield decelerates the pore until
    the kinetic energy at unloading is spent: a* solves
    K(a_d, v_d) = int_a*^a_d 4 pi s^2 2 Y ln(b/s) ds, with (a_d, v_d) from scipy.
    The pore then holds (P = 0 below the static threshold at a*): v = 0 exactly
    and a frozen. The arrest radius converges to a* within C (dt/tau)^order,
    at the clean order for euler, implicit and heun (platen15 meets the bound; its
    arrest step is a first-order Moreau step, so its error is not monotone)."""
    a_d, v_d = pulse_reference(Y_P)
    e_d = kinetic(a_d, v_d)
    a_star = brentq(lambda a: e_d - yield_work(a, a_d, Y_P), 0.05 * A0, a_d,
                    xtol=1e-15 * A0, rtol=1e-15)
    assert 2 * Y_P * math.log(outer(a_star) / a_star) > 0.0  # held: the threshold beats P = 0
    assert P_PULSE > 2 * Y_P * math.log(B0_P / A0)  # and the pulse did move it
    times = [0.0, DUR, 1e-9, 2e-9, 2.5e-9, 3e-9]
    errs = []
    order = PULSE_ORDER[method]
    for dt in (4e-13, 2e-13, 1e-13):
        res = run(pulse_scene(method, dt, Y_P, 3e-9, times, ["a", "v", "P"]), progress=False)
        a, v, p = series(res, "a"), series(res, "v"), series(res, "P")
        assert (p[2:] == 0.0).all() and p[0] == P_PULSE  # unloaded at DUR
        assert v[-2] == 0.0 and v[-1] == 0.0, v
        assert a[-2] == a[-1], "a moved after the arrest"
        assert (v[1:4] < 0).all()
        err = abs(a[-1] - a_star) / a_star
        assert err <= 2.0 * (dt / TAU) ** order, (method, dt, err)
        errs.append(err)
    if method != "platen15":
        for e1, e2 in zip(errs[:-1], errs[1:], strict=True):
            assert abs(math.log2(e1 / e2) - order) < 0.2, (method, errs)


def test_pulse_coast_conserves_energy_and_collapses_on_time():
    """Y = eta = 0: after unloading nothing does work, so the work stays exactly
    constant, the heat exactly 0, and the kinetic energy stays at the work done
    during the pulse, (4 pi/3) P (a0^3 - a_d^3), until collapse. The collapse
    time is DUR + int_a_min^a_d da / |v(a)| with |v| from that energy."""
    a_d, _ = pulse_reference(0.0)
    e_d = 4 * math.pi / 3 * P_PULSE * (A0**3 - a_d**3)
    # collapse at 0.05 a0, where the last steps are still resolved: the wall speed
    # grows like a^-3/2 (2e4 m/s there, a/|v| = 25 dt)
    a_min = 0.05 * A0

    def inv_speed(a: float) -> float:
        return math.sqrt(2 * math.pi * RHO * a**4 * (1 / a - 1 / outer(a)) / e_d)

    coast, _ = quad(inv_speed, a_min, a_d, epsabs=0, epsrel=1e-12, limit=200)
    t_c = DUR + coast
    dt = 1e-13
    times = [0.0, DUR, *np.linspace(DUR, t_c, 9)[1:-1].tolist(), 1.05 * t_c]
    res = run(pulse_scene("heun", dt, 0.0, 1.05 * t_c, times,
                          ["a", "v", "work", "kinetic", "heat", "balance"], collapse=0.05),
              progress=False)
    assert res.plan["variant"] == "isothermal-energy"
    a, v = series(res, "a"), series(res, "v")
    w, k, heat = series(res, "work"), series(res, "kinetic"), series(res, "heat")
    assert (heat == 0.0).all()
    assert (w[2:] == w[1]).all(), "work changed without load"
    # the engine's work at DUR is the closed form at its own a(DUR)
    assert w[1] == pytest.approx(4 * math.pi / 3 * P_PULSE * (A0**3 - a[1] ** 3), rel=1e-9)
    tol = 10 * (dt / TAU) ** 2  # Heun: the state is good to O((dt/tau)^2)
    assert a[1] == pytest.approx(a_d, rel=tol)
    for i in range(2, len(times) - 1):
        assert kinetic(a[i], v[i]) == pytest.approx(e_d, rel=tol), i
        assert k[i] == pytest.approx(e_d, rel=tol), i
    # collapsed by the end, keeping the kinetic energy it closed with
    assert a[-1] == a_min and v[-1] == 0.0
    assert k[-1] == pytest.approx(e_d, rel=1e-2)
    ev = res.events.filter(pl.col("event") == "collapse").sort("t")
    assert ev["fraction"][-1] == 1.0 and ev["fraction"][-2] == 0.0
    assert abs(ev["t_hit_mean"][-1] - t_c) < 2 * dt, (ev["t_hit_mean"][-1], t_c)


N_PULSE = 4000
H_PULSE = DUR / 128  # 2.3e-12 s: 128 steps in the pulse, 1024 after it (tree: powers of 2)
T_END_P = DUR + 1024 * H_PULSE
SIGMA_P = 1e3


@pytest.mark.parametrize(("method", "y"), [
    ("euler", Y_P), ("heun", Y_P), ("implicit", Y_P),
    ("platen15", Y_P),
    ("platen15", 0.0),
])
def test_noisy_pulse_mean_final_radius_across_dt(method: str, y: float):
    """A pulse with noise (sigma0 = 1e3 Pa s^0.5: a few % spread of a), eta = 0.1.
    The mean final radius at h and h/2 agrees within the Monte Carlo error; on the
    same paths, the differences D1 = m(h) - m(h/2), D2 = m(h/2) - m(h/4) obey the
    plan's weak order p (D1 = 2^p D2) within 5 paired standard errors. With Y > 0
    the dry friction makes every scheme first order (heun, implicit: D1 = 4 D2
    rejected at 7-12 SE); with Y = 0 platen15's order-2 relation holds (and
    D1 = 2 D2 is rejected at 27 SE)."""
    noise = {"kind": "constant", "sigma0": SIGMA_P}
    t_mid = DUR + 512 * H_PULSE  # 1.5 ns; segments of 128, 512, 512 steps at h
    res = [run(pulse_scene(method, H_PULSE / 2**i, y, T_END_P, [0.0, DUR, t_mid, T_END_P],
                           ["a"], noise=noise, eta=0.1, paths=N_PULSE),
               threads=THREADS, progress=False)
           for i in range(3)]
    p = res[0].plan["weak_order"]
    # with yield: the final radius after the (noisy) arrest; without, the pore still
    # coasts and some paths collapse by t_end, so compare at t_mid, before any does
    k = 3 if y > 0 else 2
    a = [per_path(r, "a", N_PULSE)[:, k] / A0 for r in res]
    assert all((r.events.sort("t")["count"].to_numpy()[: k + 1] == 0).all() for r in res)
    spread = a[0].std()
    assert 0.005 < spread < 0.2, spread
    se_mean = spread / math.sqrt(N_PULSE)
    assert abs(a[0].mean() - a[1].mean()) < 5 * math.sqrt(2) * se_mean
    d1, d2 = a[0] - a[1], a[1] - a[2]
    e, se_e = paired(d1 - 2**p * d2)
    assert abs(e) <= 5 * se_e, (method, y, p, paired(d1), paired(d2), e, se_e)


# ---------------------------------------------------------------------------------------
# 4. Bad inputs in these regimes
# ---------------------------------------------------------------------------------------


def test_explicit_dt_above_the_limit_in_a_thin_shell_is_refused():
    """Thin shell (alpha0 = 50) with a viscous solid: an explicit dt above
    2 / lambda(a0) is refused naming solver.dt and the limit; the implicit
    method runs the same scene to finite, invariant-respecting numbers."""
    d = {"material": {"rho": RHO, "Y": 1e7, "eta": 10.0}, "geometry": {"a0": A0, "alpha0": 50.0},
         "loading": {"kind": "step", "P": -2e6},
         "noise": {"kind": "constant", "sigma0": 100.0, "spatial": "white"},
         "ensemble": {"paths": 256, "seed": 1},
         "output": {"t_end": 2e-9, "times": 5, "variables": ["a", "b"]}}
    x = (1 - 1 / 50.0) ** (1 / 3)
    limit = 2 / (4 * 10.0 * (1 + x + x * x) / (RHO * A0**2))  # MODEL.md viscous rate
    for method in ("euler", "heun", "platen15"):
        sc = scene({**d, "solver": {"method": method, "dt": 3 * limit}})
        assert sc.plan()["stability"]["dt_limit_at_a0"] == pytest.approx(limit, rel=1e-9)
        with pytest.raises(SceneError, match=r"solver\.dt.*explicit stability limit") as e:
            run(sc, threads=1, progress=False)
        assert f"{limit:.3e}" in str(e.value)
    res = run(scene({**d, "solver": {"method": "implicit", "dt": 3 * limit}}), threads=1,
              progress=False)
    assert np.isfinite(res.moments["mean"].to_numpy()).all()
    assert (series(res, "b", "min") > series(res, "a", "min")).all()


def test_platen15_with_energy_variables_is_refused():
    """The long-horizon energy scene with platen15: refused when the scene is
    built, naming solver.method and the variant that cannot take it."""
    with pytest.raises(SceneError, match=r"solver\.method = platen15.*isothermal-energy"):
        cyclic_scene("platen15", H_LONG, 0.0, 0.0, 1e6)


@pytest.mark.parametrize("duration", [-1e-10, float("nan"), float("inf")])
def test_bad_pulse_duration_names_the_key(duration: float):
    with pytest.raises(SceneError, match=r"loading\.duration"):
        pulse_scene("heun", 1e-13, Y_P, 1e-9, [0.0, 1e-9], ["a"]).replace(
            loading={"kind": "pulse", "P": P_PULSE, "duration": duration}).plan()


@pytest.mark.parametrize("method", ["euler", "heun", "implicit", "platen15"])
def test_runaway_tension_is_an_error_not_garbage(method: str):
    """A thin shell (alpha0 = 50) under 100 MPa tension with noise expands
    without bound in finite time (a'' ~ 3 |P| alpha / (rho a)). The run must
    raise SimulationError naming solver.dt, or return tables in which every
    sampled path keeps 0 < a < b and b^3 - a^3 = V."""
    n = 256
    sc = scene({
        "material": {"rho": RHO, "Y": 1e7, "eta": 0.01}, "geometry": {"a0": A0, "alpha0": 50.0},
        "loading": {"kind": "step", "P": -1e8},
        "noise": {"kind": "constant", "sigma0": 100.0, "spatial": "white"},
        "solver": {"method": method, "dt": 1e-12}, "ensemble": {"paths": n, "seed": 1},
        "output": {"t_end": 1e-9, "times": 5, "variables": ["a", "v", "b"], "sample_paths": n,
                   "quantiles": []}})
    try:
        res = run(sc, threads=1, progress=False)
    except SimulationError as e:
        assert "solver.dt" in str(e) and "non-finite" in str(e)
        return
    a, b = per_path(res, "a", n), per_path(res, "b", n)
    assert np.isfinite(a).all() and (a > 0).all()
    assert (b > a).all(), f"{int((b <= a).any(axis=1).sum())} paths with b <= a, max a {a.max():e}"
    np.testing.assert_array_less(np.abs(b**3 - a**3 - vol(50.0)), 1e-14 * b**3)
