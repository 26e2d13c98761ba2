"""The drift-implicit solver (``method = "implicit"``) from Python, on the stiff built-in
hmx-step: cold HMX (eta = 5.7e4 Pa s) damps the pore velocity at lambda ~ 9.5e12 1/s, so
the explicit solvers need dt < 2 / lambda(a0) = 2.1e-13 s. The implicit one runs at
dt = 1e-11 s and must agree in distribution with Heun at its stable dt = 1e-13 s.
"""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest
import stochpore
from stochpore.errors import SceneError

THREADS = 2
PATHS = 2000
DT_IMPLICIT = 1.0e-11  # s
DT_HEUN = 1.0e-13  # s
HMX = stochpore.Scene.builtin("hmx-step")


def run(method: str, dt: float, noise: bool = True) -> stochpore.Result:
    sc = HMX.replace(solver={"method": method, "dt": dt})
    if not noise:
        sc = sc.replace(noise={"kind": "none"})
    return stochpore.run(sc, paths=PATHS, threads=THREADS, progress=False)


def deterministic_error(dt: float) -> np.ndarray:
    """The noise-free error of implicit's a at step dt, per output time (m), against
    the oracle of Heun (deterministic order 2) at DT_HEUN, one path each. Implicit is
    first order, so its error at dt is about twice its change from dt to dt / 2: the
    bound takes the larger of the direct difference and that estimate."""
    def a(method: str, h: float) -> np.ndarray:
        return cells(run(method, h, noise=False), "a")["mean"].to_numpy()

    oracle, coarse, fine = a("heun", DT_HEUN), a("implicit", dt), a("implicit", dt / 2)
    return np.maximum(np.abs(coarse - oracle), 2.0 * np.abs(coarse - fine))


def cells(res: stochpore.Result, var: str) -> pl.DataFrame:
    return res.moments.filter(pl.col("variable") == var).sort("t")


@pytest.fixture(scope="module")
def runs() -> tuple[stochpore.Result, stochpore.Result]:
    return run("implicit", DT_IMPLICIT), run("heun", DT_HEUN)


def test_plan_accepts_implicit_far_above_the_explicit_limit():
    sc = HMX.replace(solver={"method": "implicit", "dt": DT_IMPLICIT})
    plan = sc.plan(paths=PATHS)
    limit = plan["stability"]["dt_limit_at_a0"]
    assert plan["solver"] == "implicit"
    # Dry friction under noise: every scheme is declared strong 1/2, weak 1.
    assert (plan["strong_order"], plan["weak_order"]) == (0.5, 1.0)
    assert DT_IMPLICIT > 40.0 * limit, limit
    heun = HMX.replace(solver={"method": "heun", "dt": DT_IMPLICIT})
    assert any("stability limit" in w for w in heun.plan()["warnings"])
    with pytest.raises(SceneError, match="solver.dt"):
        stochpore.run(heun, paths=64, progress=False)


def test_implicit_runs_with_finite_moments(runs):
    imp, _ = runs
    assert imp.plan["solver"] == "implicit"
    m = imp.moments
    assert (m["n"] == PATHS).all()
    for col in ("mean", "std", "sem", "min", "max", "q05", "q50", "q95"):
        assert np.isfinite(m[col].to_numpy()).all(), col
    # skew and kurt are undefined (NaN) only where there is no spread: at t = 0.
    moving = m.filter(pl.col("std") > 0)
    assert moving.height == m.filter(pl.col("t") > 0).height
    for col in ("skew", "kurt"):
        assert np.isfinite(moving[col].to_numpy()).all(), col
    assert (imp.events["count"] == 0).all(), "paths collapsed"


def test_mean_and_spread_of_a_agree_with_heun(runs):
    imp, heun = runs
    ci, ch = cells(imp, "a"), cells(heun, "a")
    assert ci["t"].to_list() == ch["t"].to_list()
    a0 = HMX.to_dict()["geometry"]["a0"]
    y = imp.plan["material"]["Y"]
    sigma0 = HMX.to_dict()["noise"]["sigma0"]
    # Bias allowance of the implicit run: its noise-free O(h) error (measured here),
    # plus the Coulomb projection of a noise-dominated step impulse w (spread
    # g sqrt(h) >> mean): E coulomb(w, c) = E w (1 - sqrt(2/pi) c / sd(w)) to first
    # order, with c / sd(w) = friction h / (g sqrt(h)) = Y sqrt(h) / sigma0 for uniform
    # noise. That is 0.66 % of the creep at h = 1e-11 s (Heun's own is ~0.07 %); it is
    # O(sqrt(h)) while lambda h >> 1, and about 0.03 standard errors here.
    frac = math.sqrt(2.0 / math.pi) * y * math.sqrt(DT_IMPLICIT) / sigma0
    disp = np.abs(a0 - ch["mean"].to_numpy())
    bias = deterministic_error(DT_IMPLICIT) + frac * disp
    diff = np.abs(ci["mean"].to_numpy() - ch["mean"].to_numpy())
    sem = np.hypot(ci["sem"].to_numpy(), ch["sem"].to_numpy())
    assert disp[-1] > 5.0 * sem[-1], "the creep is not resolved by the ensemble"
    assert (diff <= 5.0 * sem + bias).all(), (diff / sem).max()

    # The spread: the implicit step keeps the diffusion of a, (g / lambda)^2 per s, though
    # its v is only the step average at lambda h >> 1. SE of a sample std s:
    # (s / 2) sqrt(2 / (n - 1) + kurt / n); the projection shrinks the spread by the same
    # fraction as the mean (var coulomb(w, c) = var w (1 - 2 sqrt(2/pi) c / sd(w))).
    def std_se(c: pl.DataFrame) -> tuple[np.ndarray, np.ndarray]:
        s, k = c["std"].to_numpy()[1:], c["kurt"].to_numpy()[1:]
        return s, 0.5 * s * np.sqrt(2.0 / (PATHS - 1) + np.maximum(k, 0.0) / PATHS)

    (si, ei), (sh, eh) = std_se(ci), std_se(ch)
    assert (np.abs(si - sh) <= 5.0 * np.hypot(ei, eh) + frac * sh).all(), (
        np.abs(si - sh) / np.hypot(ei, eh)
    ).max()
