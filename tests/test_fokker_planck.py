"""The Fokker-Planck solver of the quasi-static pore (stochpore.baselines.fokker_planck):
an analytic Ornstein-Uhlenbeck density, conservation and positivity, and the
L1 distance to the engine's histograms (and to a numpy Euler-Maruyama), which
stays under a stated bound and halves when the paths quadruple.

The bound, per output time: L1 = sum_b |h_b - f_b| w over bins b of width w,
with h_b the histogram density and f_b the Fokker-Planck bin average. A bin
holding probability q_b has a density estimate of standard error
sqrt(q_b (1 - q_b) / n) / w, so E[L1] ~ sqrt(2/pi) sum_b sqrt(q_b (1 - q_b) / n)
when the discretisation error is small. We assert
    L1 <= 1.5 sum_b sqrt(q_b (1 - q_b) / n) + 2 eps,
eps the L1 distance between the solution and one on half the cells and steps
(a bound on the finite-volume/time-step error of the finer one). L1 is a sum of
40 bin errors, so its relative spread is about 12 %: 1.5 is ~5 standard
deviations above its mean of 0.8.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import polars as pl
import pytest
import stochpore
from _scale import BASE
from stochpore.baselines import fokker_planck as fp

TIMES = [0.0, 2.5e-10, 5e-10, 1e-9]
LO, HI, BINS = 0.32e-6, 1.32e-6, 40  # a (m); just above a_min = 0.3 a0
WIDTH = (HI - LO) / BINS


def scene() -> stochpore.Scene:
    """Quasi-static (inertia = false), Y = 0: a 1 um pore in a 2 um shell under
    0.2 GPa with uniform noise 2e3 Pa s^0.5. By 1 ns the radius spreads over about
    0.25 a0 and some 7 % of the paths reach the absorbing radius 0.3 a0."""
    d = copy.deepcopy(BASE)
    d["material"] = {"Y": 0.0, "eta": 0.1, "rho": 1900.0}
    d["loading"] = {"kind": "step", "P": 2e8}
    d["physics"]["inertia"] = False
    d["noise"] = {"kind": "constant", "sigma0": 2e3, "spatial": "uniform"}
    d["solver"] = {"method": "euler", "dt": 1e-12}
    d["output"] = {"t_end": 1e-9, "times": TIMES, "variables": ["a"], "collapse": 0.3,
                   "histogram_bins": BINS, "histogram_range": {"a": [LO, HI]},
                   "quantiles": [0.5]}
    return stochpore.Scene.from_dict(d)


@pytest.fixture(scope="module")
def reference() -> tuple[fp.QuasiStaticPore, np.ndarray, np.ndarray]:
    """(model, FP bin averages per output time, their discretisation error eps)."""
    model = fp.QuasiStaticPore.from_scene(scene())
    fine = fp.solve(model, TIMES, cells=800, steps=4000)
    coarse = fp.solve(model, TIMES, cells=400, steps=2000)
    f = fine.bin_averages(LO, HI, BINS)
    eps = np.abs(f - coarse.bin_averages(LO, HI, BINS)).sum(axis=1) * WIDTH
    FINE[:] = [fine, coarse]
    return model, f, eps


FINE: list[fp.Density] = []


def mean_radius(d: fp.Density, a_min: float) -> np.ndarray:
    """E[a] (m) per output time, collapsed paths frozen at a_min (as the engine)."""
    return (d.density * np.diff(d.edges) * d.centres).sum(axis=1) + a_min * d.collapsed


def l1_and_bound(hist: np.ndarray, f: np.ndarray, eps: float, n: int) -> tuple[float, float]:
    q = f * WIDTH
    return (float(np.abs(hist - f).sum() * WIDTH),
            float(1.5 * np.sqrt(q * (1 - q) / n).sum() + 2 * eps))


class OU:
    """dX = -theta (X - c) dt + sigma dW: the test model with a Gaussian density."""

    a0, a_min, theta, c, sigma = 1.0, -30.0, 2.0, 3.0, 1.5

    def pressure(self, t: float) -> float:
        return 0.0

    def drift(self, a: np.ndarray, p: float) -> np.ndarray:
        return -self.theta * (a - self.c)

    def diffusion(self, a: np.ndarray) -> np.ndarray:
        return np.full_like(a, self.sigma)


def test_ornstein_uhlenbeck_density_and_its_convergence() -> None:
    m = OU()
    t = [0.0, 0.2, 1.0]
    errs = []
    for cells, steps in [(200, 100), (400, 200), (800, 400)]:
        d = fp.solve(m, t, cells=cells, steps=steps, a_max=30.0)  # type: ignore[arg-type]
        err = []
        for k in (1, 2):
            mean = m.c + (m.a0 - m.c) * math.exp(-m.theta * t[k])
            var = m.sigma**2 / (2 * m.theta) * (1 - math.exp(-2 * m.theta * t[k]))
            e = d.edges
            from scipy.stats import norm
            exact = np.diff(norm.cdf(e, mean, math.sqrt(var))) / np.diff(e)
            err.append(np.abs(d.density[k] - exact).sum() * (e[1] - e[0]))
        errs.append(max(err))
    assert errs[-1] < 0.02
    # Backward Euler is first order in time, the Scharfetter-Gummel fluxes second
    # order in space (the point-mass start adds a decaying part): halving h and dt
    # divides the error by 2 to 3 (observed order between 0.9 and 1.6).
    for coarse, fine in zip(errs, errs[1:], strict=False):
        assert 1.87 < coarse / fine < 3.03, errs


def test_positive_and_conservative_even_when_coarse() -> None:
    # 12 cells and 5 steps for a strongly drifting, collapsing pore (high load).
    model = fp.QuasiStaticPore.from_scene(scene().replace(loading={"P": 2e9}))
    d = fp.solve(model, TIMES, cells=12, steps=5)
    assert (d.density >= 0).all()
    mass = (d.density * np.diff(d.edges)).sum(axis=1) + d.collapsed
    np.testing.assert_allclose(mass, 1.0, rtol=0, atol=1e-12)
    assert (np.diff(d.collapsed) >= 0).all() and d.collapsed[-1] > 0.5
    # The reflecting far boundary holds (almost) nothing in the real solve.
    fine = fp.solve(fp.QuasiStaticPore.from_scene(scene()), TIMES)
    assert fine.density[:, -1].max() * np.diff(fine.edges)[0] < 1e-12


def engine_histograms(n: int, seed: int) -> tuple[pl.DataFrame, pl.DataFrame, pl.DataFrame]:
    res = stochpore.run(scene(), paths=n, seed=seed, threads=2, progress=False)
    h = res.histograms.filter(pl.col("bin_lo").is_finite() & pl.col("bin_hi").is_finite())
    return h, res.events, res.moments


def check_mean(model: fp.QuasiStaticPore, mean: np.ndarray, sem: np.ndarray) -> None:
    """The mean radius within 5 sem plus the FP discretisation error (fine vs
    coarse; and 1e-12 a0 for rounding at t = 0): sharper than L1 for a wrong drift,
    e.g. one without the noise-induced term s^2 c(a) moves the 1 ns mean by 8 sem
    at 16384 paths."""
    want = mean_radius(FINE[0], model.a_min)
    disc = np.abs(want - mean_radius(FINE[1], model.a_min)) + 1e-12 * model.a0
    assert (np.abs(mean - want) <= 5 * sem + disc).all(), (mean, want, sem, disc)


@pytest.mark.parametrize("seed", [3])
def test_engine_histograms_within_bound_and_shrinking(reference, seed) -> None:
    model, f, eps = reference
    dists = {}
    for n in (4096, 16384):
        h, events, moments = engine_histograms(n, seed)
        m = moments.sort("t")
        check_mean(model, m["mean"].to_numpy(), m["sem"].to_numpy())
        for k in (1, 2, 3):
            g = h.filter(pl.col("t") == TIMES[k]).sort("bin_lo")
            assert g.height == BINS
            np.testing.assert_allclose(g["bin_lo"][0], LO, rtol=1e-12)
            d, bound = l1_and_bound(g["density"].to_numpy(), f[k], eps[k], n)
            assert d <= bound, (n, TIMES[k], d, bound)
            dists[n, k] = d
        # Collapsed fraction by 1 ns against the absorbed probability; the engine
        # checks collapse only at steps, which misses some crossings (an O(sqrt(dt))
        # bias of a few percent of it), hence the 10 % allowance.
        frac = events.filter(pl.col("t") == TIMES[-1])["fraction"][0]
        fine = FINE[0].collapsed[-1]
        sem = math.sqrt(fine * (1 - fine) / n)
        assert abs(frac - fine) <= 5 * sem + 0.1 * fine, (frac, fine, sem)
    for k in (1, 2, 3):
        # 4x the paths: the statistical distance roughly halves.
        ratio = dists[16384, k] / dists[4096, k]
        assert 0.3 < ratio < 0.75, (k, ratio)


def test_numpy_monte_carlo_agrees_too(reference) -> None:
    model, f, eps = reference
    for n, seed in [(4000, 1), (16000, 2)]:
        a = fp.simulate(model, TIMES, n, dt=2e-12, seed=seed)
        check_mean(model, a.mean(axis=1), a.std(axis=1, ddof=1) / math.sqrt(n))
        for k in (1, 3):
            counts, _ = np.histogram(a[k], bins=BINS, range=(LO, HI))
            d, bound = l1_and_bound(counts / (n * WIDTH), f[k], eps[k], n)
            assert d <= bound, (n, k, d, bound)


def test_needs_the_quasi_static_noisy_scene() -> None:
    with pytest.raises(stochpore.SceneError, match="physics.inertia = True"):
        fp.QuasiStaticPore.from_scene(scene().replace(physics={"inertia": True}))
    with pytest.raises(stochpore.SceneError, match="noise.kind = 'none'"):
        fp.QuasiStaticPore.from_scene(scene().replace(noise={"kind": "none"}))
    with pytest.raises(ValueError, match="times"):
        fp.solve(fp.QuasiStaticPore.from_scene(scene()), [1e-9, 0.0])
