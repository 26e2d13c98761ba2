"""Fokker-Planck density of the quasi-static isothermal pore with Y = 0: an
independent check of the engine's ``[physics] inertia = false`` ensembles.

The model (Ito), with x = a/b, b^3 = a^3 + V, V = b0^3 - a0^3 (m^3), P(t) the
loading (Pa), eta the viscosity (Pa s), sigma0 the noise strength::

    G(a)  = 2 sigma0 ln(b/a)                  uniform noise   (Pa s^0.5)
          = 2 sigma0 sqrt(1/a - 1/b)          white noise
    s(a)  = a G(a) / (4 eta (1 - x^3))        diffusion coefficient (m s^-0.5)
    mu(a) = -a P / (4 eta (1 - x^3))
            + s^2 [3/(4a) - (1 + x + x^2)/(4b) - (1 - 3x^3)/(2a)]      (m/s)
    da = mu dt + s dW

The density p(a, t) (1/m) obeys dp/dt = -dJ/da with the probability flux
J = mu p - d(D p)/da / 2, D = s^2 (m^2/s). Written J = A p - (D/2) dp/da with
A = mu - D'/2, it is discretised by finite volumes on a uniform grid of
[a_min, a_max] with the Scharfetter-Gummel flux between cells i and i+1 (spacing
h, Peclet number Pe = 2 A h / D at the face, B(z) = z / (e^z - 1))::

    J = D / (2h) [B(-Pe) p_i - B(Pe) p_{i+1}]

which is exact for locally constant A and D, upwind when diffusion vanishes,
central when drift does; both weights are positive. Time steps are backward
Euler, so each step solves an M-matrix system: densities stay >= 0 for any step
and grid, and total probability is conserved to rounding.

Boundary conditions:
  * a_min = collapse * a0 is absorbing: p(a_min) = 0 (Dirichlet, the boundary
    half a cell from the first centre). The outflow flux -J(a_min) is the rate at
    which mass collapses; it is integrated into ``collapsed``, so that
    sum(p h) + collapsed = 1 at all times. (In the engine a collapsed path stays
    at a_min (``collapsed = "freeze"``) or leaves the ensemble (``"drop"``); in
    neither case does it come back, which is the absorbing condition.)
  * a_max is reflecting, J(a_max) = 0; it is meant to lie far enough above the
    paths (default: a0 + 12 spread estimates, see :func:`default_a_max`) that no
    mass reaches it: ``density[:, -1]`` tells.

The initial condition is a point mass at a0, shared between the two cell
centres around it so that its mean is exact.

:func:`simulate` is a plain numpy Euler-Maruyama of the same SDE (an independent
Monte Carlo), used by the tests alongside the engine.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._scene import Scene, as_scene
from ..errors import SceneError


def _loading(d: dict) -> Callable[[float], float]:
    kind = d["kind"]
    if kind == "step":
        p = float(d["P"])
        return lambda t: p
    if kind == "ramp":
        p, rise = float(d["P"]), float(d["rise"])
        return lambda t: p * min(t / rise, 1.0)
    if kind == "pulse":
        p, dur = float(d["P"]), float(d["duration"])
        return lambda t: p if t < dur else 0.0
    ts, vs = np.asarray(d["times"], float), np.asarray(d["values"], float)
    return lambda t: float(np.interp(t, ts, vs))


@dataclass(frozen=True)
class QuasiStaticPore:
    """The quasi-static isothermal pore with Y = 0 (SI units)."""

    a0: float
    """initial pore radius (m)"""
    volume: float
    """V = b0^3 - a0^3 (m^3)"""
    eta: float
    """viscosity (Pa s)"""
    sigma0: float
    """noise strength: Pa s^0.5 (uniform) or Pa m^0.5 s^0.5 (white)"""
    spatial: str
    """"uniform" or "white" """
    collapse: float
    """absorbing radius as a fraction of a0"""
    pressure: Callable[[float], float]
    """loading P(t) (Pa)"""

    @classmethod
    def from_scene(cls, scene: Scene | str | os.PathLike[str]) -> QuasiStaticPore:
        """The model of a scene (Y must be 0 and the noise constant)."""
        sc = as_scene(scene)
        d = sc.to_dict()
        mat = sc.plan()["material"]
        if mat["Y"] != 0.0:
            raise SceneError(f"material.Y = {mat['Y']}: the Fokker-Planck model needs Y = 0")
        inertia = d.get("physics", {}).get("inertia", True)
        if inertia is not False:
            raise SceneError(f"physics.inertia = {inertia!r}: the Fokker-Planck model is the "
                             "quasi-static one (inertia = false)")
        noise = d.get("noise", {})
        if noise.get("kind") != "constant":
            raise SceneError(f"noise.kind = {noise.get('kind')!r}: needs constant noise")
        g = d["geometry"]
        a0 = float(g["a0"])
        if g.get("b0") is not None:
            vol = float(g["b0"]) ** 3 - a0**3
        else:
            vol = a0**3 / (float(g["alpha0"]) - 1.0)
        return cls(a0=a0, volume=vol, eta=float(mat["eta"]), sigma0=float(noise["sigma0"]),
                   spatial=noise.get("spatial", "uniform"),
                   collapse=float(d["output"].get("collapse", 0.01)),
                   pressure=_loading(d["loading"]))

    @property
    def a_min(self) -> float:
        return self.collapse * self.a0

    def b(self, a: np.ndarray) -> np.ndarray:
        return np.cbrt(a**3 + self.volume)

    def diffusion(self, a: np.ndarray) -> np.ndarray:
        """s(a) (m s^-0.5)."""
        b = self.b(a)
        x3 = (a / b) ** 3
        if self.spatial == "uniform":
            gain = 2.0 * self.sigma0 * np.log(b / a)
        else:
            gain = 2.0 * self.sigma0 * np.sqrt(1.0 / a - 1.0 / b)
        return a * gain / (4.0 * self.eta * (1.0 - x3))

    def drift(self, a: np.ndarray, p: float) -> np.ndarray:
        """mu(a) (m/s) under pressure p (Pa)."""
        b = self.b(a)
        x = a / b
        x3 = x**3
        s = self.diffusion(a)
        c = 0.75 / a - (1.0 + x + x * x) / (4.0 * b) - (1.0 - 3.0 * x3) / (2.0 * a)
        return -a * p / (4.0 * self.eta * (1.0 - x3)) + s * s * c


def default_a_max(model: QuasiStaticPore, t_end: float) -> float:
    """a0 plus 12 times the largest diffusive spread s(a) sqrt(t) over [a0, 2 a0]."""
    a = np.linspace(model.a0, 2.0 * model.a0, 64)
    return model.a0 + 12.0 * float(model.diffusion(a).max()) * np.sqrt(t_end)


def _bernoulli(z: np.ndarray) -> np.ndarray:
    """B(z) = z / (e^z - 1), B(0) = 1, evaluated without overflow or cancellation."""
    z = np.asarray(z, float)
    out = np.empty_like(z)
    small = np.abs(z) < 1e-6
    out[small] = 1.0 - z[small] / 2.0
    neg = (z < 0) & ~small
    out[neg] = z[neg] / np.expm1(z[neg])
    # z e^-z / (1 - e^-z): no overflow for large z (B -> 0 there).
    pos = (z > 0) & ~small
    out[pos] = z[pos] * np.exp(-z[pos]) / -np.expm1(-z[pos])
    return out


@dataclass(frozen=True)
class Density:
    """A Fokker-Planck solution on cells of width h (m)."""

    times: np.ndarray
    """output times (s)"""
    edges: np.ndarray
    """cell edges (m), edges[0] = a_min"""
    density: np.ndarray
    """p(a, t) (1/m) per (output time, cell), cell averages"""
    collapsed: np.ndarray
    """probability absorbed at a_min by each output time"""

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    def bin_averages(self, lo: float, hi: float, bins: int) -> np.ndarray:
        """Averages of p over `bins` equal bins of [lo, hi] per output time (1/m),
        from the exact integral of the piecewise-constant density."""
        cdf = np.concatenate([np.zeros((len(self.times), 1)),
                              np.cumsum(self.density * np.diff(self.edges), axis=1)], axis=1)
        e = np.linspace(lo, hi, bins + 1)
        at = np.stack([np.interp(e, self.edges, row) for row in cdf])
        return np.diff(at, axis=1) / np.diff(e)


def solve(
    model: QuasiStaticPore,
    times: np.ndarray | list[float],
    cells: int = 400,
    steps: int = 2000,
    a_max: float | None = None,
) -> Density:
    """The density at `times` (s, ascending, from 0): `cells` finite volumes on
    [a_min, a_max] and about `steps` backward-Euler steps up to the last time
    (each output interval split evenly, so the output times are hit)."""
    try:
        from scipy import sparse  # type: ignore[import-untyped]
        from scipy.sparse import linalg as sparse_linalg  # type: ignore[import-untyped]
    except ImportError as e:
        raise ImportError("stochpore.fokker_planck.solve needs scipy: "
                          "pip install .[fokker-planck] (or pip install scipy)") from e
    times = np.asarray(times, float)
    if times.ndim != 1 or times.size == 0 or times[0] < 0 or np.any(np.diff(times) < 0):
        raise ValueError("times: need ascending output times >= 0 (s)")
    if cells < 3 or steps < 1:
        raise ValueError(f"cells = {cells}, steps = {steps}: need cells >= 3, steps >= 1")
    t_end = float(times[-1])
    lo = model.a_min
    hi = default_a_max(model, max(t_end, 1e-300)) if a_max is None else float(a_max)
    if not hi > model.a0 > lo:
        raise ValueError(f"a_max = {hi}: must exceed a0 = {model.a0} > a_min = {lo}")
    edges = np.linspace(lo, hi, cells + 1)
    h = edges[1] - edges[0]
    centres = 0.5 * (edges[1:] + edges[:-1])
    # Point mass at a0 split between the neighbouring centres (exact mean).
    p = np.zeros(cells)
    j = int(np.clip(np.searchsorted(centres, model.a0) - 1, 0, cells - 2))
    w = (model.a0 - centres[j]) / h
    p[j], p[j + 1] = (1.0 - w) / h, w / h
    d_c = model.diffusion(centres) ** 2
    faces = edges[1:-1]
    d_f = model.diffusion(faces) ** 2
    # D' at the inner faces from the centres around them (second order).
    dd_f = np.diff(d_c) / h
    d_lo = model.diffusion(np.array([lo * (1.0 + 1e-12)]))[0] ** 2
    Step = tuple[Callable[[np.ndarray], np.ndarray], float]
    solvers: dict[tuple[float, float], Step] = {}

    def operator(pressure: float, dt: float) -> Step:
        """Factorised (I - dt L) and the boundary outflow coefficient."""
        a_f = model.drift(faces, pressure) - 0.5 * dd_f
        pe = 2.0 * a_f * h / d_f
        k = d_f / (2.0 * h)
        wl, wr = k * _bernoulli(-pe), k * _bernoulli(pe)  # J = wl p_i - wr p_{i+1}
        # Boundary face at a_min: p = 0 there, half a cell from the first centre.
        a_lo = model.drift(np.array([lo * (1.0 + 1e-12)]), pressure)[0]
        a_b = a_lo - 0.5 * (d_c[0] - d_lo) / (0.5 * h)
        pe_b = 2.0 * a_b * (0.5 * h) / d_lo
        out_b = d_lo / h * _bernoulli(np.array([pe_b]))[0]  # J_b = -out_b p_0
        # dp_i/dt = (J_{i-1/2} - J_{i+1/2}) / h
        main = np.zeros(cells)
        main[:-1] -= wl / h
        main[1:] -= wr / h
        main[0] -= out_b / h
        upper = wr / h  # coefficient of p_{i+1} in row i
        lower = wl / h  # coefficient of p_{i-1} in row i
        lmat = sparse.diags([lower, main, upper], [-1, 0, 1], format="csc")
        lu = sparse_linalg.splu((sparse.identity(cells, format="csc") - dt * lmat).tocsc())
        return lu.solve, out_b

    out = np.zeros((len(times), cells))
    coll = np.zeros(len(times))
    collapsed = 0.0
    t = 0.0
    for k, tk in enumerate(times):
        span = tk - t
        if span > 0:
            n = max(1, int(np.ceil(steps * span / t_end - 1e-9)))
            dt = span / n
            for i in range(n):
                # Loading at the step's end (backward Euler).
                pk = float(model.pressure(t + (i + 1) * dt))
                key = (pk, dt)
                if key not in solvers:
                    solvers[key] = operator(pk, dt)
                solve_step, out_b = solvers[key]
                p = solve_step(p)
                collapsed += dt * out_b * p[0]
            t = tk
        out[k] = p
        coll[k] = collapsed
    return Density(times=times, edges=edges, density=out, collapsed=coll)


def simulate(
    model: QuasiStaticPore,
    times: np.ndarray | list[float],
    paths: int,
    dt: float,
    seed: int = 0,
) -> np.ndarray:
    """Euler-Maruyama of the SDE in numpy: a (m) per (output time, path). A path
    reaching a_min stays there (absorbed), as with ``collapsed = "freeze"``."""
    times = np.asarray(times, float)
    rng = np.random.default_rng(seed)
    a = np.full(paths, model.a0)
    alive = np.ones(paths, bool)
    out = np.empty((len(times), paths))
    t = 0.0
    for k, tk in enumerate(times):
        span = tk - t
        n = int(np.ceil(span / dt - 1e-9)) if span > 0 else 0
        h = span / n if n else 0.0
        for i in range(n):
            pk = float(model.pressure(t + i * h))
            x = a[alive]
            x = x + model.drift(x, pk) * h + model.diffusion(x) * np.sqrt(h) * \
                rng.standard_normal(x.size)
            hit = x <= model.a_min
            x[hit] = model.a_min
            a[alive] = x
            alive[np.flatnonzero(alive)[hit]] = False
        t = tk
        out[k] = a
    return out


__all__ = ["Density", "QuasiStaticPore", "default_a_max", "simulate", "solve"]
