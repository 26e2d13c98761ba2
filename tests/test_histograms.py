"""Per-(t, variable) histograms: conservation, exact agreement with the sampled
paths, reproducibility, an analytic density, and bad settings."""

from __future__ import annotations

import copy
import math
import subprocess
from pathlib import Path

import numpy as np
import polars as pl
import pytest
import stochpore
from _helpers import console_script

BASE = stochpore.Scene.builtin("iso-bench").to_dict()


def scene(**sections) -> stochpore.Scene:
    d = copy.deepcopy(BASE)
    for name, keys in sections.items():
        d[name] = {**d[name], **keys}
    return stochpore.Scene.from_dict(d)


def run(sc: stochpore.Scene, **kw) -> stochpore.Result:
    return stochpore.run(sc, progress=False, **{"threads": 2, **kw})


def test_off_by_default_with_a_schema() -> None:
    h = run(scene(output={"t_end": 1e-10, "times": 3}), paths=64).histograms
    assert h.height == 0
    assert h.columns == ["t", "variable", "bin_lo", "bin_hi", "count", "density", "sem"]


@pytest.mark.parametrize("collapsed", ["freeze", "drop"])
def test_counts_add_up_to_n(collapsed: str) -> None:
    res = run(scene(output={"histogram_bins": 25, "collapsed": collapsed}), paths=640)
    tot = res.histograms.group_by("t", "variable").agg(pl.col("count").sum().alias("total"))
    both = res.moments.join(tot, on=["t", "variable"])
    assert both.height == res.moments.height
    assert (both["total"] == both["n"]).all()
    # In range, the densities integrate to the in-range fraction.
    inner = res.histograms.filter(pl.col("bin_lo").is_finite() & pl.col("bin_hi").is_finite())
    frac = inner.group_by("t", "variable").agg(
        (pl.col("density") * (pl.col("bin_hi") - pl.col("bin_lo"))).sum().alias("area"),
        pl.col("count").sum().alias("inside"),
    ).join(res.moments, on=["t", "variable"]).filter(pl.col("n") > 0)
    assert np.allclose(frac["area"], frac["inside"] / frac["n"], rtol=1e-12, atol=0)


@pytest.mark.parametrize("fixed", [False, True])
def test_bins_match_the_sampled_paths_exactly(fixed: bool) -> None:
    out = {"histogram_bins": 17, "sample_paths": 300, "times": 11}
    if fixed:
        out["histogram_range"] = {"a": [2e-7, 1.0e-6], "v": [-2000.0, 500.0]}
    res = run(scene(output=out), paths=300)
    for (t, var), g in res.histograms.group_by("t", "variable"):
        x = res.paths.filter((pl.col("t") == t) & (pl.col("variable") == var))["value"].to_numpy()
        g = g.sort("bin_lo")
        lo, hi = g["bin_hi"][0], g["bin_lo"][-1]
        nb = g.height - 2
        k = np.floor((x - lo) / (hi - lo) * nb).astype(np.int64)
        want = np.zeros(nb + 2, dtype=np.int64)
        for xi, ki in zip(x, k, strict=True):
            slot = 0 if xi < lo else nb + 1 if xi > hi else 1 + min(int(ki), nb - 1)
            want[slot] += 1
        assert g["count"].to_list() == want.tolist(), (t, var)
        if fixed and var in ("a", "v"):
            assert (lo, hi) == tuple(out["histogram_range"][var])


def test_reproducible_across_threads_and_chunks() -> None:
    sc = scene(output={"histogram_bins": 30, "times": 7})
    ref = run(sc, paths=900, threads=1, chunk=64).histograms
    for threads, chunk in [(2, 64), (2, 512), (1, 320)]:
        assert run(sc, paths=900, threads=threads, chunk=chunk).histograms.equals(ref)


def test_density_of_pure_noise_is_gaussian() -> None:
    # Y = eta = P = 0: v starts at rest and diffuses with g(a0); over 10 ps the
    # radius moves by ~5e-10 m, so v(t) ~ N(0, g(a0)^2 t) to ~1e-3.
    rho, sigma, a0, b0 = 1900.0, 1.0e4, 1.0e-6, 2.0e-6
    sc = scene(material={"Y": 0.0, "eta": 0.0}, loading={"P": 0.0},
               noise={"sigma0": sigma},
               solver={"method": "heun", "dt": 1e-13},
               output={"t_end": 1e-11, "times": [1e-11], "variables": ["v"],
                       "histogram_bins": 24, "histogram_range": {"v": [-150.0, 150.0]}})
    n = 20_000
    h = run(sc, paths=n).histograms.filter(pl.col("bin_lo").is_finite()
                                           & pl.col("bin_hi").is_finite())
    g = 2.0 * math.log(b0 / a0) * sigma / (rho * a0 * (1.0 - a0 / b0))
    s = g * math.sqrt(1e-11)
    cdf = np.vectorize(lambda x: 0.5 * (1.0 + math.erf(x / (s * math.sqrt(2.0)))))
    lo, hi = h["bin_lo"].to_numpy(), h["bin_hi"].to_numpy()
    p = cdf(hi) - cdf(lo)
    expect = p / (hi - lo)
    se = np.sqrt(p * (1.0 - p) / n) / (hi - lo)
    keep = p * n >= 30
    assert keep.sum() >= 15
    z = (h["density"].to_numpy() - expect) / se
    assert np.all(np.abs(z[keep]) < 5.0), z[keep]


@pytest.mark.parametrize(("out", "key"), [
    ({"histogram_bins": 10**6}, "output.histogram_bins"),
    ({"histogram_bins": 10, "histogram_range": {"a": [1e-6, 1e-7]}}, "output.histogram_range.a"),
    ({"histogram_bins": 10, "histogram_range": {"porosity": [0.0, 1.0]}},
     "output.histogram_range.porosity"),
    ({"histogram_range": {"a": [0.0, 1e-6]}}, "output.histogram_range.a"),
    ({"histogram_bins": 10, "histogram_range": {"a": [0.0, float("nan")]}},
     "output.histogram_range.a"),
])
def test_bad_settings_name_the_key(out: dict, key: str) -> None:
    with pytest.raises(stochpore.SceneError, match=key.replace(".", r"\.")):
        scene(output=out)


def test_cli_writes_the_histogram_table(tmp_path: Path) -> None:
    p = tmp_path / "h.toml"
    p.write_text(scene(output={"histogram_bins": 8, "times": 5, "t_end": 2e-10}).to_toml(),
                 encoding="utf-8")
    subprocess.run([console_script(), "run", str(p), "--paths", "128", "--quiet",
                    "--out", str(tmp_path / "run.csv")], check=True)
    h = pl.read_csv(tmp_path / "run.histograms.csv")
    py = run(stochpore.Scene.load(p), paths=128).histograms
    assert h.columns == py.columns and h.height == py.height
    assert h["count"].to_list() == py["count"].to_list()
