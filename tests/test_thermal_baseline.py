"""The numpy thermal baseline (stochpore.baselines.thermal) against the engine: two
independent implementations of MODEL.md's hot-spot model. Without noise they agree to
the time discretisation; with noise, mean T_surface agrees within 4 combined standard
errors (independent random streams)."""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest
from stochpore import Scene, run
from stochpore.baselines.thermal import simulate_thermal_numpy


def _scene(noise: dict, paths: int, t_end: float) -> Scene:
    return Scene.builtin("hmx-hotspot").replace(
        noise=noise, physics={"shells": 24},
        solver={"adaptive": False, "dt": 1e-12},
        ensemble={"paths": paths, "seed": 3},
        output={"t_end": t_end, "times": 11, "variables": ["T_surface"], "profiles": False,
                "sample_paths": 0, "quantiles": [0.95]})


def _engine(sc: Scene) -> pl.DataFrame:
    return run(sc, progress=False).moments.filter(pl.col("variable") == "T_surface").sort("t")


def test_noise_free_agrees_with_the_engine_through_collapse():
    sc = _scene({"kind": "none"}, 1, 1.4e-8)
    eng = _engine(sc)["mean"].to_numpy()
    nb = simulate_thermal_numpy(sc.to_dict())
    assert nb.collapsed[-1] == 1.0  # the pore collapsed by 14 ns
    # Before collapse both are Heun on the same field at 1 ps: differences are the
    # two codes' O(dt^2) friction and rounding; at collapse, the location method.
    pre = nb.collapsed == 0.0
    gap = np.abs(nb.mean_t_surface - eng) / eng
    assert gap[pre].max() < 2e-3, gap
    assert gap[-1] < 1e-2, (nb.mean_t_surface[-1], eng[-1])


def test_noisy_mean_surface_temperature_agrees_within_4_se():
    paths = 256
    sc = _scene({"kind": "constant", "sigma0": 3.0e5, "spatial": "uniform"}, paths, 1.0e-8)
    eng = _engine(sc)
    nb = simulate_thermal_numpy(sc.to_dict(), seed=17)
    # The baseline's SE from the engine's std (the same law): both ensembles at `paths`.
    se = np.sqrt(2.0) * eng["std"].to_numpy() / np.sqrt(paths)
    z = np.abs(nb.mean_t_surface - eng["mean"].to_numpy())[1:] / se[1:]
    assert z.max() <= 4.0, z
    assert eng["std"].to_numpy()[-1] > 1.0  # the noise matters at this strength


WHITE = {"kind": "constant", "sigma0": 1e4, "spatial": "white"}


@pytest.mark.parametrize("bad", [{"loading": {"kind": "ramp", "P": 1e9, "rise": 1e-9}},
                                 {"noise": WHITE}])
def test_refuses_what_it_does_not_model(bad):
    sc = Scene.builtin("hmx-hotspot").replace(**bad)
    with pytest.raises(ValueError):
        simulate_thermal_numpy(sc.to_dict())
