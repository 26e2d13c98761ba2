"""The numba prange baseline (python/stochpore/baselines/pore_numba.py) against the
engine: to rounding without noise, within 5 standard errors with it. Skipped without
numba (``pip install stochpore[bench]``). Nothing here is timed."""

from __future__ import annotations

import numpy as np
import pytest
import stochpore

pytest.importorskip("numba")
from stochpore.baselines import pore_numba  # noqa: E402


def _iso(**sections) -> stochpore.Scene:
    return stochpore.Scene.builtin("iso-bench").replace(**sections)


@pytest.mark.parametrize("loading", [
    None,  # the 1 GPa step: collapse at about 1.19 ns
    {"kind": "table", "times": [0.0, 2e-10, 2.1e-10], "values": [-1e9, -1e9, 0.0]},  # yield
])
def test_noise_free_numba_matches_engine_to_rounding(loading):
    scene = _iso(noise={"kind": "none"}, **({"loading": loading} if loading else {}))
    res = stochpore.run(scene, threads=1, progress=False)
    b = pore_numba.simulate_numba(scene.to_dict(), paths=50, seed=0)
    assert b.steps == res.plan["steps"] and b.paths == 1
    m = res.moments.sort("t")
    ea = m.filter(m["variable"] == "a")["mean"].to_numpy()
    ev = m.filter(m["variable"] == "v")["mean"].to_numpy()
    np.testing.assert_allclose(b.mean_a, ea, rtol=1e-12, atol=0)
    np.testing.assert_allclose(b.mean_v, ev, rtol=0, atol=1e-12 * np.max(np.abs(ev)))


def test_noisy_numba_agrees_statistically():
    n = 4000
    scene = _iso()
    res = stochpore.run(scene, paths=n, seed=3, threads=2, progress=False)
    pore_numba.set_threads(2)
    b = pore_numba.simulate_numba(scene.to_dict(), paths=n, seed=4)
    frac = res.events.sort("t")["fraction"].to_numpy()
    assert frac[-1] > 0.3 and b.collapsed[-1] > 0.3
    p = 0.5 * (frac + b.collapsed)
    assert np.all(np.abs(frac - b.collapsed) <= 5 * np.sqrt(p * (1 - p) * 2 / n))
    m = res.moments.sort("t")
    a = m.filter(m["variable"] == "a")
    se = np.sqrt(a["std"].to_numpy() ** 2 / n + b.var_a / n)
    assert np.all(np.abs(a["mean"].to_numpy() - b.mean_a) <= 5 * se + 1e-15)
