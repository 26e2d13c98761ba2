"""The thermal pore against an independent reference written from MODEL.md alone.

The reference is a method-of-lines solution: temperatures at 1024 Gauss-Legendre nodes
(plus the pore surface) in MODEL.md's graded mass coordinate m(u) = m_s (exp(L u) - 1),
m_s = 0.1 a_min^3 (the engine grades with a_min^3), integrated by scipy's Radau at
rtol 1e-10 with its sparse Jacobian. It shares no code with the engine. Against it, the
engine's nodal field reaches 1e-3 in a(t) and T_surface(t) until a = 0.05 a0 with at most
64 points, and its error falls at order >= 3.8 over a halving sequence.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import polars as pl
import pytest
import scipy.integrate
import scipy.sparse
from stochpore import Scene, SceneError, run


@dataclass(frozen=True)
class Pore:
    rho: float  # kg/m^3
    cv: float  # J/(kg K)
    y1: float  # Pa
    tm: float  # K
    eta_m: float  # Pa s
    b_arr: float  # K, Arrhenius constant B
    t0: float  # K
    a0: float  # m
    b0: float  # m
    p: float  # Pa, step pressure
    a_min: float  # m, the collapse radius


def reference(c: Pore, t_eval: np.ndarray, a_stop: float, panels: int = 256):
    """(t, a, T_surface) at the times of t_eval before a reaches a_stop, and
    T_surface at a = a_stop (NaN if not reached)."""
    vol = c.b0**3 - c.a0**3
    m_s = 0.1 * c.a_min**3
    span = np.log1p(vol / m_s)
    x, w = np.polynomial.legendre.leggauss(4)
    u = ((np.arange(panels)[:, None] + 0.5 * (1.0 + x)) / panels).ravel()
    m = m_s * np.expm1(span * u)
    om = np.tile(0.5 * w / panels, panels) * span * (m + m_s)  # dm = (m + m_s) L du
    m = np.concatenate([[0.0], m])  # the surface, weight 0
    om = np.concatenate([[0.0], om])
    n = m.size

    def yld(t):
        return np.where(t < c.tm, c.y1 * (1.0 - t / c.tm), 0.0)

    def dyld(t):
        return np.where(t < c.tm, -c.y1 / c.tm, 0.0)

    def eta(t):
        return c.eta_m * np.exp(c.b_arr * (1.0 / t - 1.0 / c.tm))

    def parts(y):
        a, v, temp = y[0], y[1], y[2:]
        q = 1.0 / (a**3 + m)
        rr = a * a * v * q  # r'/r
        sgn = 1.0 if v <= 0.0 else -1.0  # sgn(-r'); a step load collapses the pore
        x_ = a / np.cbrt(a**3 + vol)
        mass = c.rho * a * (1.0 - x_)
        return a, v, temp, q, rr, sgn, x_, mass

    def rhs(_t, y):
        a, v, temp, q, rr, sgn, x_, mass = parts(y)
        s = yld(temp) * sgn - 6.0 * eta(temp) * rr
        integral = (2.0 / 3.0) * np.sum(om * q * s)  # 2 int s dr / r, dr/r = dm q / 3
        kin = c.rho * v * v * (2.0 * (1.0 - x_) - 0.5 * (1.0 - x_**4))
        acc = (integral - c.p - kin) / mass
        heat = (2.0 * yld(temp) * np.abs(rr) + 12.0 * eta(temp) * rr * rr) / (c.rho * c.cv)
        return np.concatenate([[v, acc], heat])

    def jac(t, y):
        a, v, temp, q, rr, sgn, x_, mass = parts(y)
        f0 = rhs(t, y)
        cols = []
        for k, h in ((0, 1e-7 * a), (1, 1e-7 * max(abs(v), 1.0))):
            yy = y.copy()
            yy[k] += h
            cols.append((rhs(t, yy) - f0) / h)
        de = -eta(temp) * c.b_arr / temp**2
        diag = (2.0 * dyld(temp) * np.abs(rr) + 12.0 * de * rr * rr) / (c.rho * c.cv)
        row_v = (2.0 / 3.0) * om * q * (dyld(temp) * sgn - 6.0 * de * rr) / mass
        idx = np.arange(n) + 2
        rows = np.concatenate([np.arange(n + 2), np.arange(n + 2), idx, np.ones(n, int)])
        cs = np.concatenate([np.zeros(n + 2, int), np.ones(n + 2, int), idx, idx])
        vals = np.concatenate([cols[0], cols[1], diag, row_v])
        return scipy.sparse.csc_matrix((vals, (rows, cs)), shape=(n + 2, n + 2))

    def stop(_t, y):
        return y[0] - a_stop

    stop.terminal = True
    y0 = np.concatenate([[c.a0, 0.0], np.full(n, c.t0)])
    sol = scipy.integrate.solve_ivp(rhs, (0.0, t_eval[-1]), y0, method="Radau", t_eval=t_eval,
                                    rtol=1e-10, atol=np.concatenate([[1e-10 * c.a0, 1e-9],
                                                                     np.full(n, 1e-8)]),
                                    jac=jac, events=stop)
    assert sol.status in (0, 1), sol.message
    hit = sol.y_events[0]
    return sol.t, sol.y[0], sol.y[2], (hit[0][2] if len(hit) else np.nan)


def scene(c: Pore, times: np.ndarray, points: int, rtol: float) -> Scene:
    return Scene.from_dict({
        "model": "pore",
        "material": {"rho": c.rho, "cv": c.cv, "Y1": c.y1, "Tm": c.tm, "eta_m": c.eta_m,
                     "B": c.b_arr},
        "geometry": {"a0": c.a0, "b0": c.b0},
        "loading": {"kind": "step", "P": c.p},
        "physics": {"thermal": True, "shells": points, "T0": c.t0},
        "noise": {"kind": "none"},
        "solver": {"method": "heun", "dt": 1e-11, "adaptive": True, "rtol": rtol},
        "output": {"t_end": float(times[-1]), "times": [float(t) for t in times],
                   "variables": ["a", "T_surface"], "collapse": c.a_min / c.a0},
    })


def errors(c: Pore, ref: tuple[np.ndarray, ...], points: int, rtol: float = 1e-10):
    t, a_ref, ts_ref, _ = ref
    res = run(scene(c, t, points, rtol), progress=False)

    def col(var: str) -> np.ndarray:
        return res.moments.filter(pl.col("variable") == var).sort("t")["mean"].to_numpy()

    return (float(np.max(np.abs(col("a") - a_ref) / a_ref)),
            float(np.max(np.abs(col("T_surface") - ts_ref) / ts_ref)))


# The HMX-like scene of the issue (collapse at about 7.76 ns) and the built-in
# hmx-hotspot physics (HMX-draft constants, collapse at about 12.9 ns).
HMX_LIKE = Pore(rho=1900.0, cv=1500.0, y1=2.6e8, tm=550.0, eta_m=1.0, b_arr=5765.0, t0=450.0,
                a0=1e-6, b0=2e-6, p=1e9, a_min=1e-8)
HOTSPOT = Pore(rho=1903.0, cv=1444.0, y1=4.0e8, tm=550.0, eta_m=2e-3, b_arr=5765.0, t0=300.0,
               a0=1e-5, b0=1e-5 * (1.3 / 0.3) ** (1 / 3), p=1e9, a_min=1e-7)


def times(t_end: float, tail: float) -> np.ndarray:
    """Output times (s): every 0.1 ns, and every 5 ps over the final approach."""
    t = np.concatenate([np.arange(1, int(t_end / 1e-10) + 1) * 1e-10,
                        np.linspace(t_end - tail, t_end, 41)])
    return np.unique(np.round(t, 15))


CASES: dict[str, tuple[Pore, np.ndarray]] = {
    "hmx-like": (HMX_LIKE, times(7.8e-9, 2e-10)),
    "hmx-hotspot": (HOTSPOT, times(1.29e-8, 2e-10)),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request: Any) -> tuple[Pore, tuple[np.ndarray, ...]]:
    c, ts = CASES[request.param]
    ref = reference(c, ts, 0.05 * c.a0)
    assert ref[1][-1] < 0.1 * c.a0  # the comparison reaches deep into the collapse
    return c, ref


def test_nodal_field_reaches_1e_3_with_64_points(case):
    c, ref = case
    ea, et = errors(c, ref, 64)
    assert ea <= 1e-3 and et <= 1e-3, (ea, et)


def test_nodal_field_converges_at_high_order(case):
    c, ref = case
    errs = [errors(c, ref, n) for n in (16, 32, 64)]
    for k in (0, 1):
        e = [x[k] for x in errs]
        order = np.log2(e[0] / e[1]), np.log2(e[1] / e[2])
        assert min(order) >= 3.8, (e, order)


def test_cells_stay_second_order(case):
    # The old field, kept as physics.discretization = "cells", for comparison:
    # at 64 cells it is far from 1e-3, and doubling cuts its error ~4x.
    c, ref = case
    t = ref[0]

    def err(n: int) -> float:
        sc = scene(c, t, n, 1e-9).replace(physics={"discretization": "cells"})
        res = run(sc, progress=False)
        a = res.moments.filter(pl.col("variable") == "a").sort("t")["mean"].to_numpy()
        return float(np.max(np.abs(a - ref[1]) / ref[1]))

    e64, e128 = err(64), err(128)
    assert e64 > 1e-2
    assert 2.5 < e64 / e128 < 6.0, (e64, e128)


def test_collapse_temperature_matches_the_reference():
    # T_surface where the pore reaches the collapse radius, noise-free
    # hmx-hotspot at the scene's own settings (48 points, adaptive heun).
    c = HOTSPOT
    t = np.linspace(0.0, 1.3e-8, 27)[1:]
    t_c = reference(c, t, c.a_min)[3]
    sc = Scene.builtin("hmx-hotspot").replace(noise={"kind": "none"},
                                               output={"profiles": False})
    res = run(sc, progress=False)
    got = res.moments.filter(pl.col("variable") == "T_surface")["mean"][-1]
    assert abs(got - t_c) <= 1e-3 * t_c, (got, t_c)


@pytest.mark.parametrize("spatial_rtol", [1e-3, 1e-4])
def test_auto_shells_meet_the_spatial_tolerance(case, spatial_rtol):
    # physics.shells = "auto" (the default): the plan's pilots pick the count;
    # against the converged reference the error in a and T_surface must stay
    # below spatial_rtol, with no more points than the fixed rule's 64 at 1e-3.
    c, ref = case
    t, a_ref, ts_ref, _ = ref
    sc = scene(c, t, 64, 1e-10).replace(physics={"shells": "auto",
                                                  "spatial_rtol": spatial_rtol})
    res = run(sc, progress=False)
    chosen = res.plan["shells_rule"]
    assert chosen["error"] <= spatial_rtol
    if spatial_rtol == 1e-3:
        assert chosen["shells"] <= 64, chosen

    def col(var: str) -> np.ndarray:
        return res.moments.filter(pl.col("variable") == var).sort("t")["mean"].to_numpy()

    ea = float(np.max(np.abs(col("a") - a_ref) / a_ref))
    et = float(np.max(np.abs(col("T_surface") - ts_ref) / ts_ref))
    assert ea <= spatial_rtol and et <= spatial_rtol, (chosen, ea, et)


def test_auto_shells_are_the_default_and_named_in_check():
    sc = Scene.builtin("hmx-hotspot").replace(physics={"shells": "auto"})
    info = sc.plan()
    assert info["shells"] == info["shells_rule"]["shells"] + 1  # plus the surface point
    assert "auto" not in str(info["shells"])
    with pytest.raises(SceneError, match=r"^physics\.spatial_rtol"):
        Scene.builtin("hmx-hotspot").replace(physics={"shells": "auto",
                                                      "spatial_rtol": -1.0}).plan()
    with pytest.raises(SceneError, match=r"^physics\.shells"):
        Scene.builtin("hmx-hotspot").replace(physics={"shells": "many"}).plan()


def test_noisy_collapse_statistics_match_a_long_reference():
    # Noisy hmx-hotspot at its default settings against a long reference (twice the
    # points, rtol 1e-6) on the same Brownian paths (brownian = "tree": refinement
    # keeps each path): mean T_surface at every output time, collapse included,
    # agrees to 1e-3 relative. Paired, this is far tighter than 4 combined SE of
    # independent runs (the spread of T_surface across paths is ~10%).
    paths = 48
    base = Scene.builtin("hmx-hotspot").replace(
        solver={"brownian": "tree"}, ensemble={"paths": paths, "seed": 5},
        output={"variables": ["T_surface"], "profiles": False, "sample_paths": paths})
    ref = base.replace(physics={"shells": 96}, solver={"rtol": 1e-6})

    def per_path(sc: Scene) -> np.ndarray:
        p = run(sc, progress=False).paths.filter(pl.col("variable") == "T_surface")
        return (p.sort(["path", "t"])["value"].to_numpy().reshape(paths, -1))

    got, want = per_path(base), per_path(ref)
    d = got - want
    mean_d = d.mean(axis=0)
    se_d = d.std(axis=0, ddof=1) / np.sqrt(paths)  # shown on failure
    rel = np.abs(mean_d) / want.mean(axis=0)
    assert rel.max() <= 1e-3, (rel, se_d)
    assert (want[:, -1] > 900.0).mean() > 0.5  # most paths collapsed hot by 20 ns
