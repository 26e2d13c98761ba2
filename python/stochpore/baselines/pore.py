"""The numpy baseline: the isothermal stochastic pore model of stochpore, written as
a numpy user would write it.

:func:`simulate_numpy` integrates the engine's model with the engine's scheme on the
engine's step grid, vectorised over paths with numpy:

* state arrays ``a`` (pore radius, m) and ``v`` (da/dt, m/s) over the live paths;
* per step ``b = cbrt(a^3 + V)``, ``ln(b/a)``, the drift of MODEL.md section 1, and
  the implicit Coulomb (yield) projection
  ``v_new = coulomb(v + accel h + g dW, friction h)``, with ``a_new = a + v h``
  (Euler-Maruyama, as ``rust/core/src/solvers/euler.rs``);
* noise gain ``2 ln(b/a) sigma0`` (uniform) or ``2 sigma0 sqrt(1/a - 1/b)`` (white);
* an absorbing collapse radius ``a_min = collapse * a0``: a path that reaches it is
  frozen there with ``v = 0`` (``collapsed = "freeze"``) or leaves the statistics
  (``"drop"``);
* step, ramp, pulse and table loading, piecewise linear, one piece per step;
* the same step grid: output times and loading breakpoints are knots, and each interval
  between knots is split into ``ceil(span / dt)`` equal steps.

It draws its normals from numpy's ``Generator(PCG64(seed))``, so its streams differ
from the engine's and the two agree statistically, not path by path. Without noise
both are deterministic and agree to rounding.

This is the reference point of ``stochpore.bench``. It is a good vectorised loop, not
a strawman: work buffers are allocated once, the updates run in place, and collapsed
paths are compacted out of the state arrays at every output time (they sit at
``(a_min, 0)``, so their contribution to the statistics is known without storing them).
Only Python, numpy and the scene dict are needed; a named built-in material is looked
up with :func:`stochpore.materials`.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["BaselineResult", "simulate_numpy", "step_grid"]


@dataclass
class BaselineResult:
    """Statistics of a baseline run, one entry per recorded output time.

    ``n`` counts the paths in the statistics (all paths with ``collapsed = "freeze"``,
    the open ones with ``"drop"``); variances use ``n - 1``. ``collapsed`` is the
    fraction of all paths that have collapsed by ``t``.
    """

    t: np.ndarray  # s
    n: np.ndarray
    mean_a: np.ndarray  # m
    var_a: np.ndarray  # m^2
    mean_v: np.ndarray  # m/s
    var_v: np.ndarray  # m^2/s^2
    collapsed: np.ndarray
    paths: int
    steps: int


# --- scene -> constants ---------------------------------------------------------------


def builtin_entry(m: dict[str, Any]) -> dict[str, Any]:
    """The built-in material that ``[material] name`` names ({} without a name)."""
    if m.get("name") is None:
        return {}
    import stochpore  # only for the table of built-in materials

    found = [e for e in stochpore.materials() if e["name"].lower() == m["name"].lower()]
    if not found:
        raise ValueError(f"unknown material {m['name']!r}")
    return found[0]


def _material(m: dict[str, Any], t0: float) -> tuple[float, float, float]:
    """rho (kg/m^3), Y (Pa), eta (Pa s) at T0 (K): the scene's own keys over the
    built-in entry, Y = Y1 (1 - T0/Tm) and eta = eta_m exp[B (1/T0 - 1/Tm)] if absent."""
    base = builtin_entry(m)

    def get(key: str) -> float | None:
        val = m.get(key)
        if val is None:
            val = base.get(key)
        return None if val is None else float(val)

    rho, y, eta = get("rho"), get("Y"), get("eta")
    if rho is None:
        raise ValueError("material.rho missing")
    y1, tm, eta_m, b = get("Y1"), get("Tm"), get("eta_m"), get("B")
    if y is None:
        if y1 is None or tm is None:
            raise ValueError("material.Y missing")
        y = y1 * max(1.0 - t0 / tm, 0.0)
    if eta is None:
        if eta_m is None or b is None or tm is None:
            raise ValueError("material.eta missing")
        eta = eta_m * math.exp(b * (1.0 / t0 - 1.0 / tm))
    return rho, y, eta


def _pieces(loading: dict[str, Any]) -> tuple[list[float], list[tuple[float, float]]]:
    """Breakpoints (s) and the pieces P(t) = c0 + c1 t (Pa) between them; piece k holds
    between breakpoints k-1 and k."""
    kind = loading["kind"]
    if kind == "step":
        return [], [(float(loading["P"]), 0.0)]
    if kind == "ramp":
        p, rise = float(loading["P"]), float(loading["rise"])
        return [rise], [(0.0, p / rise), (p, 0.0)]
    if kind == "pulse":
        p, dur = float(loading["P"]), float(loading["duration"])
        return [dur], [(p, 0.0), (0.0, 0.0)]
    if kind == "table":
        ts = [float(x) for x in loading["times"]]
        ps = [float(x) for x in loading["values"]]
        pieces = [(ps[0], 0.0)]
        for k in range(1, len(ts)):
            c1 = (ps[k] - ps[k - 1]) / (ts[k] - ts[k - 1])
            pieces.append((ps[k - 1] - c1 * ts[k - 1], c1))
        pieces.append((ps[-1], 0.0))
        return ts, pieces
    raise ValueError(f"unknown loading kind {kind!r}")


def _output_times(out: dict[str, Any]) -> list[float]:
    t_end = float(out["t_end"])
    times = out["times"]
    if isinstance(times, int):
        return [t_end if i == times - 1 else t_end * i / (times - 1) for i in range(times)]
    return [float(t) for t in times]


def step_grid(scene: dict[str, Any]) -> tuple[list[float], list[tuple]]:
    """The output times and the segments ``(t0, steps, h, (c0, c1), record_index)``
    of a scene: the knots are the output times and the loading breakpoints before the
    last output, and each span between knots is cut into ``ceil(span / dt)`` equal
    steps, so that every knot is hit exactly."""
    times = _output_times(scene["output"])
    t_end = float(scene["output"]["t_end"])
    breaks, pieces = _pieces(scene["loading"])
    knots: list[tuple[float, int | None]] = [(t, i) for i, t in enumerate(times)]
    knots += [(b, None) for b in breaks if 0.0 < b < min(times[-1], t_end) and b not in times]
    knots.sort(key=lambda k: k[0])
    dt = float(scene["solver"]["dt"])
    segments = []
    t = 0.0
    for tk, rec in knots:
        if tk <= t:
            continue
        span = tk - t
        steps = max(math.ceil((span / dt) * (1.0 - 1e-12)), 1)
        piece = pieces[bisect.bisect_right(breaks, 0.5 * (t + tk))]
        segments.append((t, steps, span / steps, piece, rec))
        t = tk
    return times, segments


# --- the simulation -------------------------------------------------------------------


def simulate_numpy(
    scene_dict: dict[str, Any] | Any,
    paths: int | None = None,
    seed: int | None = None,
    record: bool = True,
) -> BaselineResult:
    """Simulate a scene's ensemble with vectorised numpy Euler-Maruyama.

    Parameters
    ----------
    scene_dict : the scene as a nested dict (``Scene.to_dict()``), or a Scene.
    paths, seed : override ``[ensemble] paths`` and ``seed``. A noise-free scene runs
        one path, as the engine does.
    record : compute the statistics at every output time (True), or only at the last
        one (False).

    Returns a :class:`BaselineResult`: per output time, mean and variance of a (m) and
    v (m/s), and the collapsed fraction.
    """
    scene = scene_dict.to_dict() if hasattr(scene_dict, "to_dict") else scene_dict
    if scene.get("model", "pore") != "pore":
        raise ValueError(f"unsupported model {scene.get('model')!r}")
    method = scene["solver"].get("method", "euler")
    if method != "euler":
        # The baseline is, by design, the Euler-Maruyama loop a user writes by hand.
        raise ValueError(f"solver.method = {method!r}: the numpy baseline is Euler-Maruyama only")
    phys = scene.get("physics", {})
    rho, y, eta = _material(scene["material"], float(phys.get("T0", 300.0)))
    geo = scene["geometry"]
    a0 = float(geo["a0"])
    if geo.get("b0") is not None:
        vol = float(geo["b0"]) ** 3 - a0**3
    else:
        vol = a0**3 / (float(geo["alpha0"]) - 1.0)
    out = scene["output"]
    a_min = float(out.get("collapse", 0.01)) * a0
    drop = out.get("collapsed", "freeze") == "drop"
    noise = scene.get("noise", {"kind": "none"})
    sigma = float(noise.get("sigma0", 0.0)) if noise.get("kind") == "constant" else 0.0
    white = noise.get("spatial", "uniform") == "white"
    stochastic = sigma != 0.0
    ens = scene.get("ensemble", {})
    n_paths = int(paths if paths is not None else ens.get("paths", 1)) if stochastic else 1
    rng = np.random.Generator(np.random.PCG64(seed if seed is not None else ens.get("seed", 0)))

    times, segments = step_grid(scene)
    n_out = len(times)
    recorded = [k for k in range(n_out) if record or k == n_out - 1]
    res_t = np.array([times[k] for k in recorded])
    slot = {k: i for i, k in enumerate(recorded)}
    stats = np.zeros((6, len(recorded)))  # n, mean_a, var_a, mean_v, var_v, collapsed

    a = np.full(n_paths, a0)
    v = np.zeros(n_paths)
    n_dead = 0

    def observe(k: int) -> None:
        i = slot.get(k)
        if i is None:
            return
        if not (np.isfinite(a).all() and np.isfinite(v).all()):
            raise FloatingPointError(f"non-finite state by t = {times[k]:g} s; reduce dt")
        frozen = 0 if drop else n_dead
        n = a.size + frozen
        stats[0, i] = n
        stats[5, i] = n_dead / n_paths
        for j, (x, x_dead) in enumerate(((a, a_min), (v, 0.0))):
            if n == 0:
                stats[1 + 2 * j : 3 + 2 * j, i] = np.nan
                continue
            # Two passes about a shift, so that equal values give variance 0 exactly.
            ref = float(x[0]) if x.size else x_dead
            d = x - ref
            mean = (d.sum() + frozen * (x_dead - ref)) / n
            ss = np.square(d - mean).sum() + frozen * (x_dead - ref - mean) ** 2
            stats[1 + 2 * j, i] = ref + mean
            stats[2 + 2 * j, i] = ss / (n - 1) if n > 1 else 0.0

    if times[0] == 0.0:
        observe(0)

    inv_rho_vol = 1.0 / (rho * vol)
    visc_rate = 4.0 * eta / rho
    for t0, steps, h, (c0, c1), rec in segments:
        m = a.size
        # Work buffers for this segment's live paths, reused by every step.
        r, b3, x, lnba, q, inv_m, acc, tmp, dw = (np.empty(m) for _ in range(9))
        hit = np.empty(m, dtype=bool)
        dead = np.zeros(m, dtype=bool)
        sqrt_h = math.sqrt(h)
        fric_h = 2.0 * y * h
        for j in range(steps):
            p = c0 + c1 * (t0 + j * h)
            # Shell: b = cbrt(a^3 + V), ln(b/a), x = a/b.
            np.reciprocal(a, out=r)
            np.multiply(a, a, out=b3)
            b3 *= a
            b3 += vol
            np.cbrt(b3, out=x)  # b
            np.multiply(x, r, out=lnba)
            np.log(lnba, out=lnba)
            np.divide(a, x, out=x)
            # q = 1 + x + x^2 = (1 - x^3) / (1 - x);
            # 1 / (rho a (1 - x)) = q b^3 / (rho a V), free of cancellation.
            np.multiply(x, x, out=q)
            q += x
            q += 1.0
            np.multiply(q, b3, out=inv_m)
            inv_m *= r
            inv_m *= inv_rho_vol
            # Viscous: -4 eta v (1 - x^3) / (rho a^2 (1 - x)) = -(4 eta / rho) v q / a^2.
            np.multiply(q, r, out=acc)
            acc *= r
            acc *= v
            acc *= -visc_rate
            # Kinetic: v^2 [2 - (1 + x)(1 + x^2) / 2] / a, with (1 + x)(1 + x^2) = q + x^3.
            np.multiply(x, x, out=tmp)
            tmp *= x
            tmp += q
            tmp *= -0.5
            tmp += 2.0
            tmp *= r
            tmp *= v
            tmp *= v
            acc -= tmp
            # Pressure: -P / (rho a (1 - x)).
            np.multiply(inv_m, p, out=tmp)
            acc -= tmp
            # Friction-free update w = v + accel h + g dW, with g = -gain / (rho a (1 - x)).
            acc *= h
            acc += v
            if stochastic:
                rng.standard_normal(m, out=dw)
                dw *= sqrt_h
                if white:
                    # gain = 2 sigma sqrt(1/a - 1/b) = 2 sigma sqrt((1 - x) / a)
                    np.subtract(1.0, x, out=tmp)
                    tmp *= r
                    np.sqrt(tmp, out=tmp)
                else:
                    np.copyto(tmp, lnba)  # gain = 2 sigma ln(b/a)
                tmp *= 2.0 * sigma
                tmp *= inv_m
                tmp *= dw
                acc -= tmp
            # Implicit Coulomb friction with capacity c = 2 Y ln(b/a) h / (rho a (1 - x)):
            # coulomb(w, c) = w - clip(w, -c, c).
            np.multiply(lnba, inv_m, out=tmp)
            tmp *= fric_h
            np.negative(tmp, out=q)
            np.clip(acc, q, tmp, out=q)
            # a_new = a + v h with the old v, then v_new.
            np.multiply(v, h, out=r)
            a += r
            np.subtract(acc, q, out=v)
            # Absorbing collapse: freeze at (a_min, 0).
            np.less_equal(a, a_min, out=hit)
            dead |= hit
            np.copyto(a, a_min, where=dead)
            np.copyto(v, 0.0, where=dead)
        if dead.any():
            keep = ~dead
            n_dead += int(dead.sum())
            a = a[keep]
            v = v[keep]
        if rec is not None:
            observe(rec)

    total_steps = sum(s[1] for s in segments)
    return BaselineResult(
        t=res_t,
        n=stats[0].astype(np.int64),
        mean_a=stats[1],
        var_a=stats[2],
        mean_v=stats[3],
        var_v=stats[4],
        collapsed=stats[5],
        paths=n_paths,
        steps=total_steps,
    )
