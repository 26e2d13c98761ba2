"""Physics oracles for the isothermal pore model (MODEL.md sections 1 and 3).

Every reference here is computed independently of the engine: the ODE is written out
from MODEL.md's formulas (b from cbrt, ln(b/a) taken directly) and integrated with
scipy; thresholds, energy integrals and the Rayleigh time come from their formulas.
Nothing is compared with the engine's own earlier output.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import polars as pl
import pytest
import stochpore
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

THREADS = 2
BASE = stochpore.Scene.builtin("iso-bench").to_dict()
RHO = BASE["material"]["rho"]
Y = BASE["material"]["Y"]
ETA = BASE["material"]["eta"]
A0 = BASE["geometry"]["a0"]
B0 = BASE["geometry"]["b0"]
P_STEP = BASE["loading"]["P"]


def make_scene(**sections) -> stochpore.Scene:
    """iso-bench with some keys changed; a `loading` section, or one with a new `kind`,
    replaces the whole table (each kind has its own keys)."""
    d = copy.deepcopy(BASE)
    for name, keys in sections.items():
        new_kind = keys.get("kind", d[name].get("kind")) != d[name].get("kind")
        d[name] = dict(keys) if name == "loading" or new_kind else {**d[name], **keys}
    return stochpore.Scene.from_dict(d)


def run(scene: stochpore.Scene) -> stochpore.Result:
    return stochpore.run(scene, threads=THREADS, progress=False)


def column(res: stochpore.Result, var: str, col: str = "mean") -> tuple[np.ndarray, np.ndarray]:
    m = res.moments.filter(pl.col("variable") == var).sort("t")
    return m["t"].to_numpy(), m[col].to_numpy()


def deterministic(scene: stochpore.Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    res = run(scene)
    assert res.moments["n"].max() == 1, "a noise-free scene runs one path"
    t, a = column(res, "a")
    _, v = column(res, "v")
    return t, a, v


# ---------------------------------------------------------------------------------------
# The model, written out from MODEL.md (independent of the engine's rearranged forms)
# ---------------------------------------------------------------------------------------


class Pore:
    def __init__(self, rho=RHO, y=Y, eta=ETA, a0=A0, b0=B0):
        self.rho, self.y, self.eta, self.a0, self.b0 = rho, y, eta, a0, b0
        self.vol = b0**3 - a0**3

    def b(self, a: float) -> float:
        return float(np.cbrt(a**3 + self.vol))

    def threshold(self, a: float) -> float:
        """Static Carroll-Holt resistance 2 Y ln(b/a) (Pa)."""
        return 2.0 * self.y * math.log(self.b(a) / a)

    def mass(self, a: float) -> float:
        return self.rho * a * (1.0 - a / self.b(a))

    def accel(self, a: float, v: float, p: float, s: float) -> float:
        """a'' with sgn(-v) replaced by the branch s (+1 collapsing, -1 expanding)."""
        b = self.b(a)
        num = (
            2.0 * self.y * math.log(b / a) * s
            - 4.0 * self.eta * (v / a) * (1.0 - a**3 / b**3)
            - p
            - self.rho * v * v * (2.0 * (1.0 - a / b) - 0.5 * (1.0 - a**4 / b**4))
        )
        return num / (self.rho * a * (1.0 - a / b))

    def gain(self, a: float, sigma: float, spatial: str) -> float:
        """Noise diffusion coefficient g of v (m s^-1.5)."""
        b = self.b(a)
        if spatial == "uniform":
            stress = 2.0 * math.log(b / a) * sigma
        else:
            stress = 2.0 * sigma * math.sqrt(1.0 / a - 1.0 / b)
        return -stress / self.mass(a)


def table_pressure(times, values):
    tt = np.asarray(times, float)
    vv = np.asarray(values, float)
    return lambda t: float(np.interp(t, tt, vv))


def reference(pore: Pore, pressure, breaks, t_end, rtol=1e-13):
    """Noise-free solution with dry friction, integrated piecewise: between loading
    breakpoints P is smooth; a resting pore starts when |P| exceeds 2 Y ln(b/a) (found
    with brentq) and a moving one stops when v returns to 0 (a terminal event).
    Returns t -> (a, v) and the list of pieces (t0, t1, kind)."""
    knots = sorted({0.0, t_end, *[b for b in breaks if 0.0 < b < t_end]})
    pieces: list[tuple[float, float, str, object]] = []
    t, a, v = 0.0, pore.a0, 0.0
    atol = [1e-14 * pore.a0, 1e-11]
    for tk in knots[1:]:
        while t < tk:
            if v == 0.0:
                thr = pore.threshold(a)

                def over(tt, thr=thr):
                    return abs(pressure(tt)) - thr

                mid = 0.5 * (t + tk)
                if over(t) > 0.0 or (over(t) == 0.0 and over(mid) > 0.0):
                    ts = t
                elif over(tk) > 0.0:
                    ts = brentq(over, t, tk, xtol=1e-14 * tk, rtol=1e-15)
                else:
                    ts = tk
                if ts > t:
                    pieces.append((t, ts, "rest", (a, 0.0)))
                    t = ts
                    if ts == tk:
                        continue
                s = 1.0 if pressure(0.5 * (t + tk)) > 0.0 else -1.0
            else:
                s = 1.0 if v < 0.0 else -1.0

            def rhs(tt, y, s=s):
                return [y[1], pore.accel(float(y[0]), float(y[1]), pressure(tt), s)]

            def stop(tt, y):
                return y[1]

            stop.terminal = True
            stop.direction = s  # v rises to 0 when collapsing, falls to 0 when expanding
            sol = solve_ivp(rhs, (t, tk), [a, v], method="DOP853", rtol=rtol, atol=atol,
                            dense_output=True, events=stop, first_step=1e-6 * (tk - t))
            assert sol.success, sol.message
            t1 = float(sol.t[-1])
            pieces.append((t, t1, "move", sol.sol))
            a, v = float(sol.y[0, -1]), float(sol.y[1, -1])
            if sol.status == 1:  # arrested
                v = 0.0
            t = t1 if sol.status == 1 else tk

    def at(tt: float) -> tuple[float, float]:
        for t0, t1, kind, f in pieces:
            if t0 <= tt <= t1:
                return f if kind == "rest" else tuple(f(tt))
        raise ValueError(f"t = {tt} outside the reference")

    return at, [(p[0], p[1], p[2]) for p in pieces]


def errors(at, t, a, v, t_max=math.inf) -> tuple[float, float]:
    """Max relative error of a, and max error of v relative to max |v|, over t <= t_max."""
    keep = t <= t_max
    t, a, v = t[keep], a[keep], v[keep]
    ref = np.array([at(float(x)) for x in t])
    ea = float(np.max(np.abs(a - ref[:, 0]) / ref[:, 0]))
    ev = float(np.max(np.abs(v - ref[:, 1])) / np.max(np.abs(ref[:, 1])))
    return ea, ev


def order(e_coarse: float, e_fine: float) -> float:
    return math.log2(e_coarse / e_fine)


PC = 2.0 * Y * math.log(B0 / A0)  # static threshold of iso-bench
TAU = A0 * math.sqrt(RHO / P_STEP)  # inertial time, 1.38 ns


# Tolerances from the scheme orders: the global error is C (dt/tau)^p with an O(10)
# constant C (C grows as the pore accelerates towards collapse; measured C ~ 11 for Heun
# and ~7 for Euler on the step path that ends at a = 0.36 a0). We allow C = 30 and 20.
def heun_tol(dt: float) -> float:
    return 30.0 * (dt / TAU) ** 2


def euler_tol(dt: float) -> float:
    return 20.0 * (dt / TAU)


# ---------------------------------------------------------------------------------------
# 1-2. Deterministic convergence against a tight scipy integration
# ---------------------------------------------------------------------------------------


def _loading_cases():
    ramp_t = 0.5e-9
    tab_t, tab_p = [0.0, 0.2e-9, 0.5e-9, 0.8e-9], [0.0, 1.5e9, 0.8e9, 1.2e9]
    return {
        "step": ({"kind": "step", "P": P_STEP}, lambda t: P_STEP, [], 1.1e-9),
        "ramp": (
            {"kind": "ramp", "P": P_STEP, "rise": ramp_t},
            lambda t: P_STEP * min(t / ramp_t, 1.0),
            [ramp_t],
            1.3e-9,
        ),
        # the pulse ends at 0.6 ns; the pore then coasts and is arrested by yield at
        # ~1.92 ns, so the run also crosses a stop of motion.
        "pulse": (
            {"kind": "pulse", "P": P_STEP, "duration": 0.6e-9},
            lambda t: P_STEP if t < 0.6e-9 else 0.0,
            [0.6e-9],
            2.5e-9,
        ),
        "table": (
            {"kind": "table", "times": tab_t, "values": tab_p},
            table_pressure(tab_t, tab_p),
            tab_t,
            1.0e-9,
        ),
    }


CASES = _loading_cases()


@pytest.mark.parametrize("name", ["step", "pulse"])
def test_reference_is_converged(name):
    """The reference (rtol 1e-13) must be far more accurate than the smallest engine
    error measured below (~4e-11 relative, Heun at dt = 1e-14): it agrees with a 10x
    looser solve to 1e-11, so its own error is smaller still."""
    _, pressure, breaks, t_end = CASES[name]
    pore = Pore()
    fine, _ = reference(pore, pressure, breaks, t_end)
    loose, _ = reference(pore, pressure, breaks, t_end, rtol=1e-12)
    t = np.linspace(0.0, t_end, 23)
    ea, ev = errors(fine, t, *np.array([loose(x) for x in t]).T)
    assert ea < 1e-11 and ev < 1e-11, (ea, ev)


@pytest.mark.parametrize("name", list(CASES))
def test_deterministic_convergence(name):
    loading, pressure, breaks, t_end = CASES[name]
    pore = Pore()
    at, pieces = reference(pore, pressure, breaks, t_end)
    kinds = [k for _, _, k in pieces]
    if name in ("ramp", "table"):
        assert kinds[0] == "rest", "P starts below the threshold: the pore must wait"
    if name == "pulse":
        assert kinds[-2:] == ["move", "rest"], "the pulse path must arrest before t_end"
    # a(t_end) stays well away from collapse, so the comparison is in the smooth regime
    assert at(t_end)[0] > 0.3 * A0

    # The start of motion from rest (ramp, table) is a non-smooth event: Heun resolves it
    # to O(dt^2) but with a constant that depends on where the onset falls in its step,
    # so a clean order needs the onset on the grid. The reference's onset time becomes
    # an output time (the grid then has a step boundary there); the bound below is also
    # checked on the plain grid.
    times = list(np.linspace(0.0, t_end, 23))
    times[-1] = t_end
    onsets = [p[1] for p in pieces if p[2] == "rest" and p[1] < t_end and p[0] == 0.0]
    grid_times = sorted(set(times) | set(onsets))

    def engine(method, dt, tlist):
        sc = make_scene(noise={"kind": "none"}, solver={"method": method, "dt": dt},
                        loading=loading, output={"t_end": t_end, "times": tlist})
        return deterministic(sc)

    # The arrest of the pulse path is non-smooth too (v reaches 0 inside a step): the
    # error stays O(dt^2) (bound below, on the whole run) but the clean order is
    # measured on the output times before it.
    pairs = zip(pieces[:-1], pieces[1:], strict=True)
    arrest = [p[1] for p, q in pairs if (p[2], q[2]) == ("move", "rest")]
    t_smooth = min(arrest, default=t_end)
    err, err_all = {}, {}
    for method, dts in (("heun", (4e-14, 2e-14, 1e-14)), ("euler", (1e-13, 5e-14))):
        for dt in dts:
            t, a, v = engine(method, dt, grid_times)
            np.testing.assert_array_equal(t, grid_times)
            err[method, dt] = errors(at, t, a, v, t_smooth)
            err_all[method, dt] = errors(at, t, a, v)

    for dt in (4e-14, 2e-14, 1e-14):
        ea, ev = err_all["heun", dt]
        assert ea < heun_tol(dt) and ev < heun_tol(dt), (name, dt, ea, ev)
    for dt in (1e-13, 5e-14):
        ea, ev = err_all["euler", dt]
        assert ea < euler_tol(dt) and ev < euler_tol(dt), (name, dt, ea, ev)
    for k in (0, 1):  # a and v
        for coarse, fine in ((4e-14, 2e-14), (2e-14, 1e-14)):
            p = order(err["heun", coarse][k], err["heun", fine][k])
            assert 1.8 <= p <= 2.2, f"{name}: Heun order {p:.3f} ({coarse} -> {fine})"
        p = order(err["euler", 1e-13][k], err["euler", 5e-14][k])
        assert 0.85 <= p <= 1.15, f"{name}: Euler order {p:.3f}"

    # On the plain output grid (onset anywhere inside a step) the O(dt^2) bound holds.
    if onsets:
        for dt in (2e-14, 1e-14):
            ea, ev = errors(at, *engine("heun", dt, 23))
            assert ea < heun_tol(dt) and ev < heun_tol(dt), (name, "plain grid", dt, ea, ev)


def test_step_heun_error_at_dt_2e14():
    """The brief's headline case: iso-bench, no noise, Heun dt = 2e-14, t_end 1.1 ns."""
    pore = Pore()
    at, _ = reference(pore, lambda t: P_STEP, [], 1.1e-9)
    sc = make_scene(noise={"kind": "none"}, solver={"method": "heun", "dt": 2e-14},
                    output={"t_end": 1.1e-9, "times": 23})
    t, a, v = deterministic(sc)
    assert len(t) == 23
    ea, ev = errors(at, t, a, v)
    assert ea < heun_tol(2e-14) and ev < heun_tol(2e-14)


# ---------------------------------------------------------------------------------------
# 3. Static threshold
# ---------------------------------------------------------------------------------------


def test_threshold_formula_and_plan():
    alpha0 = B0**3 / (B0**3 - A0**3)
    pc_alpha = 2.0 * Y / 3.0 * math.log(alpha0 / (alpha0 - 1.0))
    assert PC == pytest.approx(pc_alpha, rel=1e-13)
    plan = make_scene(noise={"kind": "none"}).plan()
    assert plan["p_threshold"] == pytest.approx(PC, rel=1e-12)
    # with alpha0 instead of b0 too
    d = copy.deepcopy(BASE)
    d["geometry"] = {"a0": A0, "alpha0": 1.5}
    pc15 = 2.0 * Y / 3.0 * math.log(1.5 / 0.5)
    assert stochpore.Scene.from_dict(d).plan()["p_threshold"] == pytest.approx(pc15, rel=1e-12)


@pytest.mark.parametrize("method", ["euler", "heun"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_below_threshold_pore_does_not_move(method, sign):
    sc = make_scene(noise={"kind": "none"}, solver={"method": method, "dt": 1e-12},
                    loading={"kind": "step", "P": sign * 0.99 * PC},
                    output={"t_end": 1.5e-9, "times": 16})
    res = run(sc)
    for col in ("mean", "min", "max"):
        _, a = column(res, "a", col)
        _, v = column(res, "v", col)
        assert np.all(a == A0), (col, a)  # bitwise
        assert np.all(v == 0.0), (col, v)


@pytest.mark.parametrize("method", ["euler", "heun"])
def test_above_threshold_pore_moves(method):
    p = 1.01 * PC
    t_end = 1.5e-9
    sc = make_scene(noise={"kind": "none"}, solver={"method": method, "dt": 1e-13},
                    loading={"kind": "step", "P": p}, output={"t_end": t_end, "times": 16})
    t, a, v = deterministic(sc)
    assert a[-1] < A0 and v[-1] < 0.0
    at, _ = reference(Pore(), lambda tt: p, [], t_end)
    # the displacement itself (a few nm) matches the reference to 1e-3 (Euler: O(dt/tau))
    assert (A0 - a[-1]) == pytest.approx(A0 - at(t_end)[0], rel=1e-3)


# ---------------------------------------------------------------------------------------
# 4. Energy integral (eta = 0) and arrest
# ---------------------------------------------------------------------------------------


def work(pore: Pore, a: float, p: float) -> float:
    """int_a^a0 4 pi s^2 [P - 2 Y ln(b(s)/s)] ds (J), by quadrature."""
    def f(s):
        return 4.0 * math.pi * s * s * (p - 2.0 * pore.y * math.log(pore.b(s) / s))

    scale = 4.0 * math.pi / 3.0 * abs(p) * pore.a0**3
    val, _ = quad(f, a, pore.a0, epsabs=1e-14 * scale, epsrel=1e-12, limit=200)
    return val


def work_closed_form(pore: Pore, a: float, p: float) -> float:
    """Same integral with u = s^3: int ln(1 + V/u) du = (u+V) ln(u+V) - u ln u."""
    def prim(u):
        return (u + pore.vol) * math.log(u + pore.vol) - u * math.log(u)

    u0, u1 = a**3, pore.a0**3
    return 4.0 * math.pi / 3.0 * (p * (u1 - u0) - 2.0 * pore.y / 3.0 * (prim(u1) - prim(u0)))


def kinetic(pore: Pore, a: float, v: float) -> float:
    return 2.0 * math.pi * pore.rho * a**4 * v * v * (1.0 / a - 1.0 / pore.b(a))


def test_energy_integral_step():
    pore = Pore(eta=0.0)
    p = P_STEP
    sc = make_scene(material={"eta": 0.0}, noise={"kind": "none"},
                    solver={"method": "heun", "dt": 2e-14},
                    output={"t_end": 1.0e-9, "times": 41})
    t, a, v = deterministic(sc)
    assert a[-1] < 0.5 * A0  # deep into the collapse
    w = np.array([work(pore, x, p) for x in a])
    k = np.array([kinetic(pore, x, y) for x, y in zip(a, v, strict=True)])
    for x in a[::8]:
        assert work(pore, x, p) == pytest.approx(work_closed_form(pore, x, p), rel=1e-9)
    # Heun at dt = 2e-14 has relative errors ~1e-9 (test above): energy to 1e-8.
    rel = np.abs(k[1:] - w[1:]) / w[1:]
    assert rel.max() < 1e-8, rel.max()


def test_energy_integral_arrest():
    """Slightly above P_c the pore overshoots the static radius and stops where the work
    integral returns to zero; yield then holds it: v = 0 exactly, no chattering."""
    pore = Pore(eta=0.0)
    p = 1.1 * PC
    a_static = brentq(lambda x: p - pore.threshold(x * A0), 1e-3, 1.0, xtol=1e-15) * A0
    a_star = brentq(lambda x: work(pore, x * A0, p), 1e-2, a_static / A0 * (1 - 1e-9),
                    xtol=1e-15, rtol=1e-15) * A0
    assert a_star < a_static < A0
    assert pore.threshold(a_star) > p  # stuck once there
    sc = make_scene(material={"eta": 0.0}, noise={"kind": "none"},
                    solver={"method": "heun", "dt": 2e-14},
                    loading={"kind": "step", "P": p},
                    output={"t_end": 12e-9, "times": 81})
    t, a, v = deterministic(sc)
    stopped = np.nonzero((v == 0.0) & (t > 0.0))[0]
    assert stopped.size > 0, "the pore never stopped"
    i = stopped[0]
    assert i < len(t) - 20, "arrest too late to check that it holds"
    assert np.all(v[i:] == 0.0), "chattering: v left 0 after the arrest"
    assert np.all(a[i:] == a[i]), "a moved after the arrest"
    assert np.all(v[1:i] < 0.0)
    # measured 1.5e-12 at dt = 2e-14 (the stop is resolved to O(dt^2))
    assert a[-1] == pytest.approx(a_star, rel=1e-9), (a[-1], a_star)
    scale = work(pore, a_static, p)  # the largest kinetic energy
    for x, y in zip(a, v, strict=True):
        assert abs(kinetic(pore, x, y) - work(pore, x, p)) < 1e-9 * scale


# ---------------------------------------------------------------------------------------
# 5. Rayleigh-like collapse time
# ---------------------------------------------------------------------------------------


def test_rayleigh_constant():
    """0.914681 = sqrt(3/2) int_0^1 x^(3/2) / sqrt(1 - x^3) dx (Rayleigh's integral)."""
    val, _ = quad(lambda x: x**1.5 / math.sqrt(1.0 - x**3), 0.0, 1.0, epsabs=0, epsrel=1e-12)
    assert math.sqrt(1.5) * val == pytest.approx(0.914681, abs=1e-6)


def collapse_time_exact(b0: float, a_min: float, p: float) -> float:
    """t = int da / |v| with the energy integral for Y = eta = 0:
    2 pi rho a^4 v^2 (1/a - 1/b) = (4 pi/3) P (a0^3 - a^3); a = a0 (1 - u^2)."""
    vol = b0**3 - A0**3

    def f(u):
        a = A0 * (1.0 - u * u)
        b = float(np.cbrt(a**3 + vol))
        return 2.0 * A0 * u * math.sqrt(RHO * a**4 * (1 / a - 1 / b) / (2 / 3 * p * (A0**3 - a**3)))

    val, _ = quad(f, 0.0, math.sqrt(1.0 - a_min / A0), epsabs=0, epsrel=1e-12, limit=200)
    return val


def test_rayleigh_collapse_time():
    p = P_STEP
    t_r = 0.914681 * A0 * math.sqrt(RHO / p)
    dt = 2e-14
    dev = {}
    for k in (20.0, 100.0):
        b0 = k * A0
        sc = make_scene(material={"Y": 0.0, "eta": 0.0}, geometry={"b0": b0},
                        noise={"kind": "none"}, solver={"method": "heun", "dt": dt},
                        output={"t_end": 1.01 * t_r, "times": 3, "collapse": 1e-3})
        ev = run(sc).events.sort("t")
        assert ev["fraction"].to_list() == [0.0, 0.0, 1.0], "no collapse within 1.01 t_R"
        # The hitting time is the crossing of a_min interpolated linearly within
        # the step: good to one step dt.
        tc = float(ev["t_hit_mean"][-1])
        assert ev["t_hit_q50"][-1] == pytest.approx(tc, rel=0.01)
        # Finite outer radius: 1/a - 1/b = (1 - a/b)/a with a/b <= a0/b_min, b_min^3 = V,
        # so t/t_R lies in [sqrt(1 - a0/b_min), 1]. Collapse at 1e-3 a0 instead of 0 saves
        # only ~(1e-3)^(5/2) t_R.
        b_min = (b0**3 - A0**3) ** (1 / 3)
        lo = math.sqrt(1.0 - A0 / b_min)
        assert lo * t_r - dt <= tc <= t_r + dt, (k, tc / t_r, lo)
        # and the exact finite-b0 time, to one step plus Heun's O(dt^2) time error
        t_ex = collapse_time_exact(b0, 1e-3 * A0, p)
        assert abs(tc - t_ex) <= 1.5 * dt, (k, tc, t_ex, (tc - t_ex) / dt)
        dev[k] = abs(tc / t_r - 1.0)
    assert dev[100.0] < dev[20.0] / 3, dev  # approaches t_R as alpha0 -> 1
    assert dev[100.0] < 0.006


# ---------------------------------------------------------------------------------------
# 6. Small-noise statistics vs the linearised covariance
# ---------------------------------------------------------------------------------------


def linear_moments(pore: Pore, p: float, sigma: float, spatial: str, times):
    """Deterministic path (a, v) and its linear-noise covariance
    Sigma' = J Sigma + Sigma J^T + G G^T, with J the finite-difference Jacobian of the
    drift (branch sgn(-v) = +1: the pore collapses from t = 0+)."""

    def drift_jac(a, v):
        ha, hv = 1e-6 * a, 1e-6 * max(abs(v), 1.0)
        daa = (pore.accel(a + ha, v, p, 1.0) - pore.accel(a - ha, v, p, 1.0)) / (2 * ha)
        dav = (pore.accel(a, v + hv, p, 1.0) - pore.accel(a, v - hv, p, 1.0)) / (2 * hv)
        return daa, dav

    def rhs(t, y):
        a, v, saa, sav, svv = (float(x) for x in y)
        j10, j11 = drift_jac(a, v)
        g = pore.gain(a, sigma, spatial)
        return [
            v,
            pore.accel(a, v, p, 1.0),
            2.0 * sav,
            svv + j10 * saa + j11 * sav,
            2.0 * (j10 * sav + j11 * svv) + g * g,
        ]

    sol = solve_ivp(rhs, (0.0, times[-1]), [pore.a0, 0.0, 0.0, 0.0, 0.0], method="DOP853",
                    rtol=1e-10, atol=[1e-14 * pore.a0, 1e-10, 1e-40, 1e-30, 1e-20],
                    t_eval=times, first_step=1e-15)
    assert sol.success, sol.message
    return sol.y


@pytest.mark.parametrize(("spatial", "sigma0", "seed"),
                         [("uniform", 100.0, 12345), ("white", 0.1, 54321)])
def test_small_noise_matches_linearisation(spatial, sigma0, seed):
    """sigma0 = 100 Pa s^0.5 (uniform) and 0.1 Pa m^0.5 s^0.5 (white) both give a stress
    gain of ~140 Pa s^0.5 at a0: std(v) ~ 1-3 m/s against |v| ~ 45-260 m/s, linear.
    Heun's weak error at dt = 1e-13 is ~dt/tau ~ 1e-4 relative, far below the 1% SE."""
    paths, t_end = 20000, 3e-10
    times = list(np.linspace(0.0, t_end, 7))
    sc = make_scene(noise={"kind": "constant", "sigma0": sigma0, "spatial": spatial},
                    solver={"method": "heun", "dt": 1e-13},
                    ensemble={"paths": paths, "seed": seed},
                    output={"t_end": t_end, "times": times, "quantiles": [],
                            "variables": ["a", "v"]})
    res = run(sc)
    a, v, saa, sav, svv = linear_moments(Pore(), P_STEP, sigma0, spatial, np.array(times))
    for var, mean_ref, var_ref in (("a", a, saa), ("v", v, svv)):
        m = res.moments.filter(pl.col("variable") == var).sort("t")
        n = m["n"].to_numpy().astype(float)
        assert np.all(n == paths)
        mean, std, kurt = (m[c].to_numpy() for c in ("mean", "std", "kurt"))
        for k in range(1, len(times)):
            se_mean = math.sqrt(var_ref[k] / n[k])
            assert abs(mean[k] - mean_ref[k]) < 5 * se_mean, (var, times[k], mean[k],
                                                               mean_ref[k], se_mean)
            # Var(s^2) = sigma^4 (2/(n-1) + kappa/n), kappa the excess kurtosis
            se_var = var_ref[k] * math.sqrt(2.0 / (n[k] - 1) + max(kurt[k], 0.0) / n[k])
            assert abs(std[k] ** 2 - var_ref[k]) < 5 * se_var, (var, times[k], std[k] ** 2,
                                                               var_ref[k], se_var)
        assert abs(kurt[-1]) < 0.2  # near-Gaussian, as the SE formula assumes


# ---------------------------------------------------------------------------------------
# 7. Strong noise: boundaries, no NaN
# ---------------------------------------------------------------------------------------

STRONG = {
    "towards-0": ({"kind": "constant", "sigma0": 5e5, "spatial": "uniform"},
                  {"kind": "step", "P": P_STEP}),
    "tension": ({"kind": "constant", "sigma0": 5e5, "spatial": "uniform"},
                {"kind": "step", "P": -1e9}),
    "tension-white": ({"kind": "constant", "sigma0": 500.0, "spatial": "white"},
                      {"kind": "step", "P": -3e8}),
}


@pytest.mark.parametrize("method", ["euler", "heun"])
@pytest.mark.parametrize("case", list(STRONG))
def test_strong_noise_stays_in_domain(case, method):
    noise, loading = STRONG[case]
    collapse = 0.01
    paths = 2000
    sc = make_scene(noise=noise, loading=loading, solver={"method": method, "dt": 1e-12},
                    ensemble={"paths": paths, "seed": 7},
                    output={"times": 31, "collapse": collapse,
                            "variables": ["a", "v", "alpha", "b", "porosity", "P"]})
    res = run(sc)
    m = res.moments
    value_cols = [c for c in m.columns if c not in ("t", "variable", "n")]
    for c in value_cols:
        x = m[c].to_numpy()
        bad = np.isnan(x)
        if c in ("skew", "kurt"):
            bad &= m["std"].to_numpy() > 0.0  # undefined only for a degenerate sample
        assert not bad.any(), (case, c, m.filter(pl.Series(bad)))
        assert np.all(np.isfinite(x) | np.isnan(x)), (case, c)
    a_min = collapse * A0
    _, amin = column(res, "a", "min")
    assert np.all(amin >= a_min)
    _, bmin = column(res, "b", "min")
    assert np.all(bmin > a_min)
    _, alpha_min = column(res, "alpha", "min")
    assert np.all(alpha_min >= 1.0)
    _, phi_max = column(res, "porosity", "max")
    assert np.all(phi_max < 1.0)
    ev = res.events.sort("t")
    frac = ev["fraction"].to_numpy()
    count = ev["count"].to_numpy()
    assert np.all((frac >= 0.0) & (frac <= 1.0))
    assert np.all(np.diff(count.astype(np.int64)) >= 0), "collapse count decreased"
    assert np.all(ev["n"].to_numpy() == paths)
    np.testing.assert_array_equal(frac, count / paths)
    # freeze: collapsed paths sit exactly at a_min, so min a = a_min once any collapsed
    assert np.all((amin == a_min) == (count > 0))
    if case == "towards-0":
        assert frac[-1] > 0.2  # the noise does push paths to collapse
    else:
        _, amax = column(res, "a", "max")
        assert amax[-1] > 5 * A0  # and tension with noise drives others far outwards


# ---------------------------------------------------------------------------------------
# 8. Collapsed paths: drop vs freeze
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["euler", "heun"])
def test_collapsed_drop_and_freeze(method):
    paths, collapse = 3000, 0.01
    out = {"times": 31, "collapse": collapse, "variables": ["a", "v", "alpha"]}
    tables = {}
    for mode in ("drop", "freeze"):
        sc = make_scene(noise={"sigma0": 1e5}, solver={"method": method, "dt": 1e-12},
                        ensemble={"paths": paths, "seed": 3},
                        output={**out, "collapsed": mode})
        tables[mode] = run(sc)
    ev = {k: r.events.sort("t") for k, r in tables.items()}
    # the mode changes the report, not the simulation
    np.testing.assert_array_equal(ev["drop"]["count"].to_numpy(), ev["freeze"]["count"].to_numpy())
    count = ev["drop"]["count"].to_numpy().astype(np.int64)
    assert count[0] == 0 and 0 < count[-1] < paths, count  # a mixed ensemble at the end
    a_min = collapse * A0
    for var in ("a", "v", "alpha"):
        drop = tables["drop"].moments.filter(pl.col("variable") == var).sort("t")
        freeze = tables["freeze"].moments.filter(pl.col("variable") == var).sort("t")
        np.testing.assert_array_equal(drop["n"].to_numpy().astype(np.int64) + count, paths)
        assert np.all(freeze["n"].to_numpy() == paths)
    _, amin_drop = column(tables["drop"], "a", "min")
    _, amin_freeze = column(tables["freeze"], "a", "min")
    assert np.all(amin_drop > a_min), "drop must report only open pores"
    assert np.all((amin_freeze == a_min) == (count > 0))
    # freeze mean = (alive sum + count * a_min) / paths, given the drop mean of the alive
    _, mean_drop = column(tables["drop"], "a")
    _, mean_freeze = column(tables["freeze"], "a")
    alive = paths - count
    expect = (mean_drop * alive + a_min * count) / paths
    np.testing.assert_allclose(mean_freeze, expect, rtol=1e-12)
