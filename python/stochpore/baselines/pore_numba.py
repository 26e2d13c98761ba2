"""The numba baseline: the numpy baseline's model, scheme and step grid
(:mod:`stochpore.baselines.pore`) as a compiled loop, paths in parallel with
``numba.prange`` and each path's steps in order, as a numba user would write it.

Per step and path: ``b = cbrt(a^3 + V)``, ``ln(b/a)``, the drift of MODEL.md section 1,
the noise ``gain dW`` with a normal from numba's ``np.random.standard_normal`` (one
generator per thread, so the draws depend on the thread schedule: this baseline is
statistically, not bitwise, reproducible), the implicit Coulomb projection, then
``a_new = a + v h`` (Euler-Maruyama, as ``rust/core/src/solvers/euler.rs``). A collapsed
path stops at ``(a_min, 0)`` and costs nothing afterwards. Statistics come from each
path's state at the output times, as in :func:`stochpore.baselines.pore.simulate_numpy`.

Needs numba (``pip install stochpore[bench]``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .pore import BaselineResult, _material, step_grid

__all__ = ["simulate_numba", "set_threads"]

_kernel: Any = None


def _compile() -> Any:
    """The compiled kernel (numba is imported on first use only)."""
    global _kernel
    if _kernel is not None:
        return _kernel
    import numba

    @numba.njit(parallel=True, fastmath=False, cache=False)
    def kernel(a0, vol, rho, y, eta, sigma, white, a_min, seg_t0, seg_steps, seg_h, seg_c0,
               seg_c1, seg_rec, n_rec, paths, seed):  # pragma: no cover - compiled
        out_a = np.empty((n_rec, paths))
        out_v = np.empty((n_rec, paths))
        dead = np.zeros(paths, dtype=np.bool_)
        inv_rho_vol = 1.0 / (rho * vol)
        visc_rate = 4.0 * eta / rho
        # numba's per-thread generators are the legacy API's (a Generator object
        # would be shared by the prange threads).
        np.random.seed(seed)  # noqa: NPY002
        for i in numba.prange(paths):
            a = a0
            v = 0.0
            alive = True
            for s in range(seg_steps.size):
                h = seg_h[s]
                sqrt_h = math.sqrt(h)
                fric_h = 2.0 * y * h
                if alive:
                    for j in range(seg_steps[s]):
                        p = seg_c0[s] + seg_c1[s] * (seg_t0[s] + j * h)
                        r = 1.0 / a
                        b3 = a * a * a + vol
                        b = np.cbrt(b3)
                        lnba = math.log(b * r)
                        x = a / b
                        q = 1.0 + x + x * x
                        inv_m = q * b3 * r * inv_rho_vol
                        acc = -visc_rate * q * r * r * v
                        acc -= (2.0 - 0.5 * (q + x * x * x)) * r * v * v
                        acc -= inv_m * p
                        w = v + acc * h
                        if sigma != 0.0:
                            dw = sqrt_h * np.random.standard_normal()  # noqa: NPY002
                            gain = 2.0 * sigma * (math.sqrt((1.0 - x) * r) if white else lnba)
                            w -= gain * inv_m * dw
                        c = lnba * inv_m * fric_h
                        a += v * h
                        v = w - min(max(w, -c), c)
                        if a <= a_min:
                            a = a_min
                            v = 0.0
                            alive = False
                            break
                k = seg_rec[s]
                if k >= 0:
                    out_a[k, i] = a
                    out_v[k, i] = v
            dead[i] = not alive
        return out_a, out_v, dead

    _kernel = kernel
    return kernel


def set_threads(n: int) -> None:
    """Threads of the numba kernel (at most numba's configured maximum)."""
    import numba

    numba.set_num_threads(n)


def simulate_numba(
    scene_dict: dict[str, Any] | Any, paths: int | None = None, seed: int | None = None
) -> BaselineResult:
    """Simulate a scene's ensemble with the compiled numba loop (threads: numba's
    current count, :func:`set_threads`). Same arguments and result as
    :func:`stochpore.baselines.pore.simulate_numpy`; ``collapsed = "drop"`` is not
    supported (the bench scenes freeze)."""
    scene = scene_dict.to_dict() if hasattr(scene_dict, "to_dict") else scene_dict
    if scene.get("model", "pore") != "pore":
        raise ValueError(f"unsupported model {scene.get('model')!r}")
    if scene["solver"].get("method", "euler") != "euler":
        raise ValueError("the numba baseline is Euler-Maruyama only")
    if scene["output"].get("collapsed", "freeze") != "freeze":
        raise ValueError("the numba baseline freezes collapsed paths only")
    phys = scene.get("physics", {})
    rho, y, eta = _material(scene["material"], float(phys.get("T0", 300.0)))
    geo = scene["geometry"]
    a0 = float(geo["a0"])
    vol = float(geo["b0"]) ** 3 - a0**3 if geo.get("b0") is not None else (
        a0**3 / (float(geo["alpha0"]) - 1.0))
    a_min = float(scene["output"].get("collapse", 0.01)) * a0
    noise = scene.get("noise", {"kind": "none"})
    sigma = float(noise.get("sigma0", 0.0)) if noise.get("kind") == "constant" else 0.0
    white = noise.get("spatial", "uniform") == "white"
    ens = scene.get("ensemble", {})
    n_paths = int(paths if paths is not None else ens.get("paths", 1)) if sigma != 0.0 else 1
    times, segments = step_grid(scene)
    seg = np.array([(s[0], s[2], s[3][0], s[3][1]) for s in segments], dtype=np.float64)
    steps = np.array([s[1] for s in segments], dtype=np.int64)
    rec = np.array([-1 if s[4] is None else s[4] for s in segments], dtype=np.int64)
    kernel = _compile()
    out_a, out_v, _ = kernel(a0, vol, rho, y, eta, sigma, white, a_min, seg[:, 0], steps,
                             seg[:, 1], seg[:, 2], seg[:, 3], rec, len(times), n_paths,
                             int(seed if seed is not None else ens.get("seed", 0)) % 2**32)
    recorded = sorted(set(int(k) for k in rec if k >= 0))
    if times[0] == 0.0 and 0 not in recorded:
        out_a[0], out_v[0] = a0, 0.0
        recorded = [0, *recorded]
    ks = np.array(recorded)
    a, v = out_a[ks], out_v[ks]
    return BaselineResult(
        t=np.array([times[k] for k in recorded]),
        n=np.full(ks.size, n_paths, dtype=np.int64),
        mean_a=a.mean(axis=1),
        var_a=a.var(axis=1, ddof=1) if n_paths > 1 else np.zeros(ks.size),
        mean_v=v.mean(axis=1),
        var_v=v.var(axis=1, ddof=1) if n_paths > 1 else np.zeros(ks.size),
        collapsed=(a <= a_min).mean(axis=1),
        paths=n_paths,
        steps=int(steps.sum()),
    )
