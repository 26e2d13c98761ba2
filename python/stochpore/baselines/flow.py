"""A plain numpy implementation of the flow model, vectorised over paths: the
baseline of the flow benchmark and an independent check of the engine.

It covers stress-controlled scenes (``[loading] control = "stress"``) with a von
Mises or Drucker-Prager yield surface, associated or Drucker-Prager potential,
Perzyna viscosity, isotropic or deviatoric noise of constant strength, always on,
and Euler-Maruyama, on the same step grid as the engine (every output time is a
step boundary; each interval is split into equal steps no longer than dt). Other
scenes raise ValueError naming the key. Its random numbers are numpy's, not the
engine's: results agree in distribution, not path by path.

Tensors are (paths, 3, 3) arrays; stress in Pa, strain dimensionless, time in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

VOIGT = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
COMPONENTS = ["xx", "yy", "zz", "yz", "xz", "xy"]


@dataclass
class FlowBaselineResult:
    """Output times (s), and per variable the mean and sample std at each time."""

    times: np.ndarray
    mean: dict[str, np.ndarray]
    std: dict[str, np.ndarray]
    paths: int
    steps: int


def _tensor(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape == (6,):
        t = np.zeros((3, 3))
        for x, (i, j) in zip(a, VOIGT, strict=True):
            t[i, j] = t[j, i] = x
        return t
    if a.shape == (3, 3):
        return 0.5 * (a + a.T)
    raise ValueError(f"loading tensor {v!r}: needs 6 components or 3 rows of 3")


def _path(loading: dict[str, Any], t_end: float) -> tuple[list[float], list[np.ndarray]]:
    kind = loading.get("kind")
    if kind == "constant":
        return [0.0], [_tensor(loading["value"])]
    if kind == "ramp":
        return [0.0, loading["rise"]], [_tensor(loading["from"]), _tensor(loading["to"])]
    if kind == "cyclic":
        half = 0.5 * loading["period"]
        n = max(1, math.ceil(t_end / half))
        a, b = _tensor(loading["from"]), _tensor(loading["to"])
        return [i * half for i in range(n + 1)], [a if i % 2 == 0 else b for i in range(n + 1)]
    if kind == "path":
        return list(loading["times"]), [_tensor(v) for v in loading["values"]]
    raise ValueError(f"loading.kind = {kind!r}: not supported by the numpy baseline")


def _at(times: list[float], values: list[np.ndarray], t: float) -> np.ndarray:
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    i = int(np.searchsorted(times, t, side="right")) - 1
    w = (t - times[i]) / (times[i + 1] - times[i])
    return values[i] * (1 - w) + values[i + 1] * w


def _output_times(out: dict[str, Any]) -> list[float]:
    t_end = float(out["t_end"])
    times = out.get("times", 51)
    if isinstance(times, int):
        return [t_end * i / (times - 1) if i < times - 1 else t_end for i in range(times)]
    return [float(t) for t in times]


Segment = tuple[float, int, float, "int | None"]


def step_grid(scene: dict[str, Any]) -> tuple[list[float], list[Segment]]:
    """Output times and segments (t0, steps, h, output index or None) as the engine lays
    them: knots at outputs and loading breakpoints."""
    times = _output_times(scene["output"])
    ptimes, _ = _path(scene["loading"], times[-1])
    knots = {t: i for i, t in enumerate(times) if t > 0}
    for b in ptimes:
        if 0 < b < times[-1] and b not in knots:
            knots[b] = None  # type: ignore[assignment]
    dt = float(scene["solver"]["dt"])
    segs, t = [], 0.0
    for tk in sorted(knots):
        steps = max(1, math.ceil((tk - t) / dt * (1 - 1e-12)))
        segs.append((t, steps, (tk - t) / steps, knots[tk]))
        t = tk
    return times, segs


def _check(scene: dict[str, Any]) -> None:
    if scene.get("model") != "flow":
        raise ValueError(f"model = {scene.get('model')!r}: the flow baseline needs 'flow'")
    if scene["loading"]["control"] != "stress":
        raise ValueError(f"loading.control = {scene['loading']['control']!r}: needs 'stress'")
    if scene["solver"]["method"] != "euler":
        raise ValueError(f"solver.method = {scene['solver']['method']!r}: needs 'euler'")
    noise = scene.get("noise", {})
    if noise.get("structure", "none") not in ("none", "isotropic", "deviatoric"):
        raise ValueError(f"noise.structure = {noise['structure']!r}: not supported")
    if noise.get("gating", "always") != "always" or noise.get("strength", "constant") != "constant":
        raise ValueError("noise.gating/strength: only always-on constant noise is supported")
    if scene["viscosity"]["law"] != "perzyna":
        raise ValueError(f"viscosity.law = {scene['viscosity']['law']!r}: needs 'perzyna'")


def simulate_flow_numpy(
    scene: dict[str, Any], paths: int, seed: int = 0, variables: list[str] | None = None
) -> FlowBaselineResult:
    """Euler-Maruyama of the flow rule for `paths` paths of a stress-controlled scene
    (a dict as :meth:`stochpore.Scene.to_dict` gives). Variables: eps_p_<c>, eps_p_v,
    kappa, W_p (default: all of these)."""
    _check(scene)
    y, visc = scene["yield"], scene["viscosity"]
    h_mod = float(y.get("H", 0.0))
    if y["kind"] == "von_mises":
        sy, alpha, k = float(y["sigma_y"]), 0.0, 0.0
        von_mises = True
    else:
        if "alpha" not in y:
            raise ValueError("yield: the baseline takes Drucker-Prager alpha and k directly")
        sy, alpha, k = 0.0, float(y["alpha"]), float(y["k"])
        von_mises = False
    flow = scene.get("flow", {})
    beta = float(flow["beta"]) if flow.get("potential") == "drucker_prager" else None
    if flow.get("potential") == "drucker_prager" and "beta" not in flow:
        raise ValueError("flow: the baseline takes beta directly")
    eta_v, m = float(visc["eta_v"]), float(visc.get("m", 1.0))
    f_ref = float(visc.get("f_ref", sy if von_mises else k))
    noise = scene.get("noise", {})
    structure = noise.get("structure", "none")
    sigma = float(noise.get("sigma", 0.0)) if structure != "none" else 0.0
    if sigma == 0.0:
        paths = 1
    variables = variables or [f"eps_p_{c}" for c in COMPONENTS] + ["eps_p_v", "kappa", "W_p"]
    times, segs = step_grid(scene)
    ptimes, pvalues = _path(scene["loading"], times[-1])
    rng = np.random.default_rng(seed)
    eye = np.eye(3)
    eps = np.zeros((paths, 3, 3))
    kappa = np.zeros(paths)
    wp = np.zeros(paths)
    mean = {v: np.zeros(len(times)) for v in variables}
    std = {v: np.zeros(len(times)) for v in variables}

    def record(k_out: int) -> None:
        cols = {f"eps_p_{c}": eps[:, i, j] for c, (i, j) in zip(COMPONENTS, VOIGT, strict=True)}
        cols["eps_p_v"] = np.trace(eps, axis1=1, axis2=2)
        cols["kappa"], cols["W_p"] = kappa, wp
        for v in variables:
            x = cols[v]
            mean[v][k_out] = x.mean()
            std[v][k_out] = x.std(ddof=1) if paths > 1 else 0.0

    if times[0] == 0.0:
        record(0)
    sq2 = math.sqrt(0.5)
    steps_total = 0
    for t0, steps, h, out in segs:
        sh = math.sqrt(h)
        for n in range(steps):
            tau = _at(ptimes, pvalues, t0 + n * h)
            s = tau - np.trace(tau) / 3 * eye
            sj2 = math.sqrt(0.5 * float(np.sum(s * s)))
            apex = sj2 <= 1e-12 * float(np.linalg.norm(tau))
            dsj2 = np.zeros((3, 3)) if apex or sj2 == 0 else s / (2 * sj2)
            i1 = float(np.trace(tau))
            if von_mises:
                f = math.sqrt(3) * sj2 - (sy + h_mod * kappa)
                df = math.sqrt(3) * dsj2
            else:
                f = sj2 + alpha * i1 - (k + h_mod * kappa)
                df = dsj2 + alpha * eye
            normal = df if beta is None else dsj2 + beta * eye
            over = np.maximum(f, 0.0) / f_ref
            lam = (over if m == 1.0 else over**m) / eta_v
            d = (lam * h)[:, None, None] * normal[None]
            if sigma > 0.0:
                z = rng.standard_normal((paths, 6))
                w = np.zeros((paths, 3, 3))
                for c, (i, j) in enumerate(VOIGT):
                    scale = sh if i == j else sq2 * sh
                    w[:, i, j] = scale * z[:, c]
                    w[:, j, i] = w[:, i, j]
                if structure == "deviatoric":
                    w -= (np.trace(w, axis1=1, axis2=2) / 3)[:, None, None] * eye
                d += sigma * w
            kappa = kappa + lam * h * math.sqrt(2 / 3) * float(np.linalg.norm(normal))
            wp = wp + np.einsum("ij,pij->p", tau, d)
            eps = eps + d
            steps_total += 1
        if out is not None:
            record(out)
    return FlowBaselineResult(np.array(times), mean, std, paths, steps_total)
