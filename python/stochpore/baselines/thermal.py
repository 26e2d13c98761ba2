"""The numpy baseline of the thermal pore: MODEL.md's hot-spot model as a numpy user
would write it, vectorised over paths and over the points of the temperature field.

:func:`simulate_thermal_numpy` integrates, with stochastic Heun (Stratonovich) at a
fixed step:

* the Carroll-Holt shell ``a'' = [2 int s dr/r - P - rho v^2 K(x)] / (rho a (1 - x))``
  with ``s = Y(T) sgn(-r') - 6 eta(T) r'/r`` and a uniform random stress
  ``-2 sigma0 ln(b/a) dW / (rho a (1 - x))``;
* temperatures at 4-point Gauss-Legendre nodes on panels uniform in
  ``ln(m + a_min^3)``, ``m = r^3 - a^3`` (m^3, per 4 pi / 3), plus the pore surface,
  each heated by ``dT/dt = [2 Y |r'/r| + 12 eta (r'/r)^2] / (rho cv)``, with the stress
  integral by the same quadrature;
* ``Y(T) = Y1 (1 - T/Tm)`` clipped at 0 and ``eta(T) = eta_m exp[B (1/T - 1/Tm)]``;
* the yield term as Coulomb friction, projected at each stage
  (``v = w - clip(w, -c, c)``), so a pore below its threshold stays at rest;
* an absorbing collapse radius ``a_min``: a step that crosses it is taken again in 64
  sub-steps (its dW shared evenly: the noise is negligible against the final
  inertial approach), and the path stops at the crossing, its state interpolated
  linearly in a within the sub-step, and keeps that state.

Normals come from numpy's ``Generator(PCG64(seed))``: the baseline and the engine agree
statistically, not path by path. Buffers are arrays of shape (paths, points); collapsed
paths leave the arrays at each output time. Only Python, numpy and the scene dict are
needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .pore import builtin_entry

__all__ = ["ThermalBaselineResult", "simulate_thermal_numpy"]

_GL4 = np.polynomial.legendre.leggauss(4)


@dataclass
class ThermalBaselineResult:
    """Per output time: mean and 0.95 quantile of T_surface (K), mean a (m), and the
    collapsed fraction; the run's size (paths, steps, field points)."""

    t: np.ndarray  # s
    mean_t_surface: np.ndarray  # K
    q95_t_surface: np.ndarray  # K
    mean_a: np.ndarray  # m
    collapsed: np.ndarray
    paths: int
    steps: int
    points: int


def _thermal_material(m: dict[str, Any]) -> dict[str, float]:
    """rho, cv, Y1, Tm, eta_m, B: the scene's own keys over the built-in entry."""
    base = builtin_entry(m)
    out = {}
    for key in ("rho", "cv", "Y1", "Tm", "eta_m", "B"):
        val = m.get(key, base.get(key))
        if val is None:
            raise ValueError(f"material.{key} missing")
        out[key] = float(val)
    return out


def _field(points: int, vol: float, a_min: float) -> tuple[np.ndarray, np.ndarray]:
    """Mass coordinates m (m^3) and quadrature weights (m^3) of the surface node and
    of ceil(points / 4) Gauss-Legendre panels uniform in ln(m + a_min^3)."""
    panels = max(-(-points // 4), 1)
    m_s = a_min**3
    dxi = math.log1p(vol / m_s) / panels
    x, w = _GL4
    xi = dxi * (np.arange(panels)[:, None] + 0.5 * (1.0 + x))
    m = (m_s * np.expm1(xi)).ravel()
    om = (0.5 * dxi * np.tile(w, panels)) * (m + m_s)
    return np.concatenate([[0.0], m]), np.concatenate([[0.0], om])


def simulate_thermal_numpy(
    scene_dict: dict[str, Any] | Any,
    paths: int | None = None,
    seed: int | None = None,
    points: int | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
) -> ThermalBaselineResult:
    """Simulate a thermal pore scene (step loading, constant uniform noise) with
    vectorised numpy Heun.

    Parameters
    ----------
    scene_dict : the scene as a nested dict (``Scene.to_dict()``), or a Scene.
    paths, seed : override ``[ensemble] paths`` and ``seed``.
    points : field points (default ``physics.shells``; "auto" needs a count here).
    dt : the fixed step (s; default ``solver.dt``).
    max_steps : stop after this many steps (a timing run); the statistics then
        cover the output times reached.
    """
    scene = scene_dict.to_dict() if hasattr(scene_dict, "to_dict") else scene_dict
    phys = scene.get("physics", {})
    if not phys.get("thermal", False):
        raise ValueError("physics.thermal = false: use stochpore.baselines.pore")
    if scene["loading"]["kind"] != "step":
        raise ValueError("the thermal baseline takes step loading only")
    noise = scene.get("noise", {"kind": "none"})
    if noise.get("kind", "none") not in ("none", "constant") or noise.get(
        "spatial", "uniform"
    ) != "uniform":
        raise ValueError("the thermal baseline takes no noise or constant uniform noise")
    sigma = float(noise.get("sigma0", 0.0)) if noise.get("kind") == "constant" else 0.0
    mat = _thermal_material(scene["material"])
    rho, cv, y1, tm, eta_m, b_arr = (mat[k] for k in ("rho", "cv", "Y1", "Tm", "eta_m", "B"))
    geo = scene["geometry"]
    a0 = float(geo["a0"])
    vol = (float(geo["b0"]) ** 3 - a0**3) if geo.get("b0") is not None else (
        a0**3 / (float(geo["alpha0"]) - 1.0))
    out = scene["output"]
    a_min = float(out.get("collapse", 0.01)) * a0
    t0_k = float(phys.get("T0", 300.0))
    n_pts = int(points if points is not None else phys["shells"])
    m, om = _field(n_pts, vol, a_min)
    p_load = float(scene["loading"]["P"])
    h = float(dt if dt is not None else scene["solver"]["dt"])
    ens = scene.get("ensemble", {})
    n_paths = int(paths if paths is not None else ens.get("paths", 1)) if sigma else 1
    rng = np.random.Generator(np.random.PCG64(seed if seed is not None else ens.get("seed", 0)))
    t_end = float(out["t_end"])
    times = out["times"]
    if isinstance(times, int):
        times = [t_end * i / (times - 1) for i in range(times)]
    times = np.asarray(times, dtype=float)

    def forces(a, v, temp):
        """Smooth acceleration (m/s^2), friction capacity (m/s^2), noise gain
        (m/s^1.5 per unit dW), heating rates (K/s)."""
        a3 = a * a * a
        q = 1.0 / (a3[:, None] + m)
        rr = (a * a * v)[:, None] * q  # r'/r (1/s)
        yld = np.maximum(y1 * (1.0 - temp / tm), 0.0)
        eta = eta_m * np.exp(b_arr * (1.0 / temp - 1.0 / tm)) if eta_m else 0.0 * temp
        wq = om * q
        visc = -4.0 * np.sum(wq * eta * rr, axis=1)  # (2/3) int -6 eta r'/r dm q
        fric = (2.0 / 3.0) * np.sum(wq * yld, axis=1)
        b = np.cbrt(a3 + vol)
        x = a / b
        mass = rho * a * (1.0 - x)
        kin = rho * v * v * (2.0 * (1.0 - x) - 0.5 * (1.0 - x**4))
        acc = (visc - p_load - kin) / mass
        gain = -2.0 * sigma * np.log(b / a) / mass
        heat = (2.0 * yld * np.abs(rr) + 12.0 * eta * rr * rr) / (rho * cv)
        return acc, fric / mass, gain, heat

    def project(w, cap):
        return w - np.clip(w, -cap, cap)

    def heun(a, v, temp, hk, dw):
        acc0, cap0, g0, heat0 = forces(a, v, temp)
        vp = project(v + hk * acc0 + g0 * dw, hk * cap0)
        ap = np.maximum(a + hk * v, 0.5 * a_min)  # the predictor may overshoot the wall
        tp = temp + hk * heat0
        acc1, cap1, g1, heat1 = forces(ap, vp, tp)
        v1 = project(v + 0.5 * hk * (acc0 + acc1) + 0.5 * (g0 + g1) * dw,
                     0.5 * hk * (cap0 + cap1))
        return a + 0.5 * hk * (v + vp), v1, temp + 0.5 * hk * (heat0 + heat1)

    def locate(a, v, temp, hk, dw, sub=64):
        """T_surface (K) where each path first reaches a_min within the step."""
        found = np.full(a.size, np.nan)
        for _ in range(sub):
            a1, v1, t1 = heun(a, v, temp, hk / sub, dw / sub)
            hit = (a1 <= a_min) & np.isnan(found)
            s = (a[hit] - a_min) / (a[hit] - a1[hit])
            found[hit] = temp[hit, 0] + s * (t1[hit, 0] - temp[hit, 0])
            if not np.isnan(found).any():
                break
            a, v, temp = np.maximum(a1, a_min), v1, t1
        # A path whose sub-steps stop just short of a_min: its last state.
        return np.where(np.isnan(found), temp[:, 0], found)

    a = np.full(n_paths, a0)
    v = np.zeros(n_paths)
    temp = np.full((n_paths, m.size), t0_k)
    dead_ts: list[np.ndarray] = []  # T_surface of collapsed paths (K)
    dead_a = 0
    stats = np.full((4, times.size), np.nan)
    t = 0.0
    steps = 0
    sqrt_h = math.sqrt(h)

    def observe(k: int) -> None:
        ts = np.concatenate([temp[:, 0], *dead_ts]) if dead_ts else temp[:, 0]
        stats[0, k] = ts.mean()
        stats[1, k] = np.quantile(ts, 0.95)
        stats[2, k] = (a.sum() + dead_a * a_min) / n_paths
        stats[3, k] = 1.0 - a.size / n_paths

    k = 0
    if times[0] == 0.0:
        observe(0)
        k = 1
    while k < times.size and (max_steps is None or steps < max_steps):
        n_sub = max(math.ceil((times[k] - t) / h * (1.0 - 1e-12)), 1)
        hk = (times[k] - t) / n_sub
        sk = math.sqrt(hk) if hk != h else sqrt_h
        for _ in range(n_sub):
            if max_steps is not None and steps >= max_steps:
                break
            dw = rng.standard_normal(a.size) * sk if sigma else np.zeros(a.size)
            a1, v1, t1 = heun(a, v, temp, hk, dw)
            hit = a1 <= a_min
            if hit.any():
                dead_ts.append(locate(a[hit], v[hit], temp[hit], hk, dw[hit]))
                dead_a += int(hit.sum())
                keep = ~hit
                a1, v1, t1 = a1[keep], v1[keep], t1[keep]
            a, v, temp = a1, v1, t1
            steps += 1
        t = times[k]
        if max_steps is None or steps < max_steps:
            observe(k)
        k += 1
    return ThermalBaselineResult(t=times, mean_t_surface=stats[0], q95_t_surface=stats[1],
                                 mean_a=stats[2], collapsed=stats[3], paths=n_paths,
                                 steps=steps, points=m.size)
