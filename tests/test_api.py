"""The Python API surface: Scene round trips, Result tables (schema and internal
consistency), reproducibility, writing, plotting, GIL release, Ctrl-C and the
type stubs. Each test checks a property that the engine or the bindings could
break; none compares against earlier output of the code itself."""

from __future__ import annotations

import importlib.resources
import importlib.util
import math
import os
import subprocess
import sys
import textwrap
import threading
import time
from typing import Any

import matplotlib
import numpy as np
import polars as pl
import pytest
import stochpore
from _helpers import interrupt
from polars.testing import assert_frame_equal
from stochpore import Scene, SceneError

matplotlib.use("Agg")

MOMENT_COLUMNS = [
    "t", "variable", "n", "mean", "std", "sem", "skew", "kurt", "min", "max",
    "q05", "q50", "q95",
]
MOMENT_DTYPES = [pl.Float64, pl.String, pl.UInt64] + [pl.Float64] * 10
EVENT_SCHEMA = {
    "t": pl.Float64, "event": pl.String, "count": pl.UInt64, "n": pl.UInt64,
    "fraction": pl.Float64, "sem": pl.Float64, "t_hit_mean": pl.Float64,
    "t_hit_std": pl.Float64, "t_hit_sem": pl.Float64, "t_hit_q05": pl.Float64,
    "t_hit_q50": pl.Float64, "t_hit_q95": pl.Float64,
}
PATH_SCHEMA = {"path": pl.UInt64, "t": pl.Float64, "variable": pl.String, "value": pl.Float64}
SECTIONS = {
    "model", "material", "geometry", "loading", "physics", "noise", "solver", "ensemble",
    "output",
}



def toml_loads(text: str) -> dict[str, Any]:
    """tomllib is in the standard library from Python 3.11 on."""
    tomllib = pytest.importorskip("tomllib" if sys.version_info >= (3, 11) else "tomli")
    return tomllib.loads(text)


@pytest.fixture(scope="module")
def iso() -> Scene:
    return Scene.builtin("iso-bench")


def small(scene: Scene, **output: Any) -> Scene:
    """iso-bench with fewer output times (and other [output] keys changed)."""
    return scene.replace(output={"times": 11, **output})


def run(scene: Scene | str, **kw: Any) -> stochpore.Result:
    kw.setdefault("threads", 1)
    kw.setdefault("progress", False)
    return stochpore.run(scene, **kw)


# ---------------------------------------------------------------- scenes


def test_dict_round_trip(iso: Scene) -> None:
    d = iso.to_dict()
    assert set(d) == SECTIONS
    back = Scene.from_dict(d)
    assert back == iso
    assert back.to_dict() == d
    # to_dict hands out a copy: changing it does not change the scene.
    d["solver"]["dt"] = 5e-13
    assert iso.to_dict()["solver"]["dt"] == 1e-12
    assert Scene.from_dict(d) != iso


def test_toml_round_trip(iso: Scene) -> None:
    text = iso.to_toml()
    assert Scene.from_toml(text) == iso
    # The TOML is the same document as the dict.
    assert toml_loads(text) == iso.to_dict()


def test_load_from_file(iso: Scene, tmp_path) -> None:
    p = tmp_path / "scene.toml"
    p.write_text(iso.to_toml(), encoding="utf-8")
    assert Scene.load(p) == iso
    assert Scene.load(str(p)) == iso
    with pytest.raises(FileNotFoundError):
        Scene.load(tmp_path / "missing.toml")


def test_replace(iso: Scene) -> None:
    quiet = iso.replace(noise={"sigma0": 0.0})
    d0, d1 = iso.to_dict(), quiet.to_dict()
    assert d1["noise"] == {**d0["noise"], "sigma0": 0.0}
    assert {k: v for k, v in d1.items() if k != "noise"} == {
        k: v for k, v in d0.items() if k != "noise"
    }
    assert quiet != iso
    assert iso.to_dict()["noise"]["sigma0"] == 1e4  # the original is untouched
    with pytest.raises(SceneError):
        iso.replace(solver={"dt": -1.0})
    with pytest.raises(ValueError):  # SceneError is a ValueError
        iso.replace(solver={"no_such_key": 1.0})


def test_builtin_scenes() -> None:
    listed = dict(stochpore.builtin_scenes())
    assert {"iso-bench", "hmx-step"} <= set(listed)
    for name, summary in listed.items():
        assert summary.strip()
        assert Scene.builtin(name).to_dict()["model"] in ("pore", "flow")
    with pytest.raises(SceneError, match="iso-bench"):
        Scene.builtin("no-such-scene")


def test_materials_and_their_use() -> None:
    mats = {m["name"]: m for m in stochpore.materials()}
    assert {"HMX", "copper", "Al-6061"} <= set(mats)
    for m in mats.values():
        assert m["source"].strip()
        assert m["rho"] > 0
    hmx = mats["HMX"]
    # hmx-step names the material and T0 = 300 K; the plan's Y and eta must be the
    # isothermal values derived from these constants (context: Y = Y1 (1 - T0/Tm),
    # eta = eta_m exp[B (1/T0 - 1/Tm)]).
    scene = Scene.builtin("hmx-step")
    t0 = scene.to_dict()["physics"]["T0"]
    mat = scene.plan()["material"]
    assert mat["rho"] == hmx["rho"]
    assert mat["Y"] == pytest.approx(hmx["Y1"] * (1 - t0 / hmx["Tm"]), rel=1e-12)
    eta = hmx["eta_m"] * math.exp(hmx["B"] * (1 / t0 - 1 / hmx["Tm"]))
    assert mat["eta"] == pytest.approx(eta, rel=1e-12)


# ---------------------------------------------------------------- tables


def test_moments_schema_and_rows(iso: Scene) -> None:
    res = run(iso, paths=300)
    m = res.moments
    assert m.columns == MOMENT_COLUMNS
    assert m.dtypes == MOMENT_DTYPES
    out = iso.to_dict()["output"]
    variables, times, t_end = out["variables"], out["times"], out["t_end"]
    assert m.height == times * len(variables)
    assert m.select("t", "variable").is_duplicated().sum() == 0
    assert m["variable"].to_list() == variables * times
    assert res.variables == variables
    assert (m["n"] == 300).all()
    t = m["t"].unique(maintain_order=True).to_numpy()
    assert t[0] == 0.0
    assert t[-1] == t_end
    np.testing.assert_allclose(t, np.linspace(0.0, t_end, times), rtol=1e-14, atol=0)
    assert res.plan["output_times"] == times


def test_custom_quantile_columns(iso: Scene) -> None:
    res = run(small(iso, quantiles=[0.025, 0.5, 0.999]), paths=200)
    assert res.moments.columns == MOMENT_COLUMNS[:10] + ["q02.5", "q50", "q99.9"]
    assert res.quantile_columns == ["q02.5", "q50", "q99.9"]
    m = res.moments
    assert (m["q02.5"] <= m["q50"]).all() and (m["q50"] <= m["q99.9"]).all()


def test_explicit_output_times(iso: Scene) -> None:
    times = [0.0, 1e-10, 7e-10, 1.5e-9]
    res = run(iso.replace(output={"times": times}), paths=100)
    assert res.moments["t"].unique(maintain_order=True).to_list() == times


def test_events_schema_and_consistency(iso: Scene) -> None:
    res = run(small(iso), paths=400)
    e = res.events
    assert e.schema == EVENT_SCHEMA
    assert e.height == 11
    assert (e["event"] == "collapse").all()
    assert (e["n"] == 400).all()
    count = e["count"].to_numpy()
    assert count[0] == 0
    assert (np.diff(count.astype(np.int64)) >= 0).all()  # collapse is absorbing
    assert count[-1] > 0  # iso-bench collapses most paths by t_end
    f = e["fraction"].to_numpy()
    np.testing.assert_allclose(f, count / 400, rtol=1e-15, atol=0)
    np.testing.assert_allclose(e["sem"].to_numpy(), np.sqrt(f * (1 - f) / 400), rtol=1e-12)
    # Hitting times among the paths that collapsed by t: within [0, t], and the
    # last row's statistics are those of the sampled paths' collapse times.
    hit = e.filter(pl.col("count") > 0)
    assert (hit["t_hit_q05"] <= hit["t_hit_q50"]).all()
    assert (hit["t_hit_q95"] <= hit["t"]).all() and (hit["t_hit_mean"] <= hit["t"]).all()
    assert (hit["t_hit_q05"] > 0).all()


def test_paths_table(iso: Scene) -> None:
    res = run(small(iso, sample_paths=3), paths=100)
    p = res.paths
    assert p.schema == PATH_SCHEMA
    nvars = len(iso.to_dict()["output"]["variables"])
    assert p.height == 3 * 11 * nvars
    assert sorted(p["path"].unique().to_list()) == [0, 1, 2]
    counts = p.group_by("path", "variable").len()["len"]
    assert (counts == 11).all()
    # Every sampled path starts at the initial state.
    a0 = p.filter((pl.col("t") == 0.0) & (pl.col("variable") == "a"))["value"]
    assert (a0 == iso.to_dict()["geometry"]["a0"]).all()

    empty = run(small(iso, sample_paths=0), paths=100).paths
    assert empty.height == 0
    assert empty.schema == PATH_SCHEMA


def test_moments_internal_consistency(iso: Scene) -> None:
    res = run(iso, paths=500)
    m = res.moments
    n = m["n"].cast(pl.Float64)
    np.testing.assert_allclose(m["sem"].to_numpy(), (m["std"] / n.sqrt()).to_numpy(),
                               rtol=1e-14, atol=0)
    for lo, hi in [("min", "q05"), ("q05", "q50"), ("q50", "q95"), ("q95", "max"),
                   ("min", "mean"), ("mean", "max")]:
        bad = m.filter(pl.col(lo) > pl.col(hi))
        assert bad.height == 0, f"{lo} > {hi} in\n{bad}"
    assert (m["std"] >= 0).all()

    geo = iso.to_dict()["geometry"]
    a0, b0 = geo["a0"], geo["b0"]
    start = {r["variable"]: r for r in m.filter(pl.col("t") == 0.0).iter_rows(named=True)}
    exact = {"a": a0, "v": 0.0, "alpha": b0**3 / (b0**3 - a0**3)}
    for var, x in exact.items():
        row = start[var]
        assert row["std"] == 0.0
        assert row["sem"] == 0.0
        for c in ("min", "max", "q05", "q50", "q95"):
            assert row[c] == pytest.approx(x, rel=1e-15, abs=0), (var, c)
    for c in ("min", "max", "mean", "q05", "q50", "q95"):
        assert start["a"][c] == a0  # exactly: every path starts at a0


def _exact_stats(values: np.ndarray, qs: list[float]) -> dict[str, Any]:
    n = values.size
    mean = values.mean()
    d = values - mean
    m2, m3, m4 = (d**2).sum(), (d**3).sum(), (d**4).sum()
    s = np.sort(values)
    return {
        "mean": mean,
        "std": math.sqrt(m2 / (n - 1)),
        "skew": math.sqrt(n) * m3 / m2**1.5 if m2 > 0 else math.nan,
        "kurt": n * m4 / m2**2 - 3 if m2 > 0 else math.nan,
        "min": s[0],
        "max": s[-1],
        "order": {q: s[math.floor(q * (n - 1))] for q in qs},
    }


def test_moments_agree_with_sampled_paths(iso: Scene) -> None:
    """With every path sampled, the streaming statistics must match those computed
    from the raw values; quantiles must meet the documented DDSketch bound
    |q - x_(k)| <= accuracy |x_(k) - c| with c inside [min, max]."""
    npaths = 320
    scene = small(iso, sample_paths=npaths)
    res = run(scene, paths=npaths, threads=2, chunk=64)
    out = scene.to_dict()["output"]
    qs, acc = out["quantiles"], out["quantile_accuracy"]
    paths = res.paths
    assert paths["path"].n_unique() == npaths
    for row in res.moments.filter(pl.col("t") > 0).iter_rows(named=True):
        vals = paths.filter(
            (pl.col("t") == row["t"]) & (pl.col("variable") == row["variable"])
        )["value"].to_numpy()
        assert vals.size == npaths == row["n"]
        ex = _exact_stats(vals, qs)
        where = (row["t"], row["variable"])
        assert row["min"] == ex["min"] and row["max"] == ex["max"], where
        scale = max(abs(ex["mean"]), ex["max"] - ex["min"])
        assert row["mean"] == pytest.approx(ex["mean"], abs=1e-12 * scale), where
        assert row["std"] == pytest.approx(ex["std"], rel=1e-9), where
        if ex["std"] > 1e-9 * abs(ex["mean"]):
            assert row["skew"] == pytest.approx(ex["skew"], rel=1e-6, abs=1e-9), where
            assert row["kurt"] == pytest.approx(ex["kurt"], rel=1e-6, abs=1e-9), where
        spread = ex["max"] - ex["min"]
        for q, col in zip(qs, res.quantile_columns, strict=True):
            err = abs(row[col] - ex["order"][q])
            assert err <= acc * spread * (1 + 1e-9) + 1e-300, (where, col, err, acc * spread)

    # The collapse events count exactly the sampled paths at the collapse radius.
    rc = out["collapse"] * iso.to_dict()["geometry"]["a0"]
    for row in res.events.iter_rows(named=True):
        a = paths.filter((pl.col("t") == row["t"]) & (pl.col("variable") == "a"))["value"]
        assert row["count"] == int((a <= rc * (1 + 1e-12)).sum()), row


def test_dropped_paths_leave_the_statistics(iso: Scene) -> None:
    npaths = 400
    res = run(small(iso, collapsed="drop"), paths=npaths)
    ev = res.events.select("t", "count")
    m = res.moments.join(ev, on="t")
    assert m.height == res.moments.height
    assert (m["n"] == npaths - m["count"]).all()
    # Frozen mode keeps every path in the statistics.
    frozen = run(small(iso), paths=npaths)
    assert (frozen.moments["n"] == npaths).all()
    assert_frame_equal(frozen.events, res.events)


# ---------------------------------------------------------------- reproducibility


def test_same_seed_same_frames(iso: Scene) -> None:
    scene = small(iso, sample_paths=3)
    base = run(scene, paths=600, seed=11, threads=1, chunk=64)
    for kw in ({"threads": 2, "chunk": 64}, {"threads": 1, "chunk": 512},
               {"threads": 2, "chunk": 512}):
        other = run(scene, paths=600, seed=11, **kw)
        for name in ("moments", "events", "paths"):
            assert getattr(base, name).equals(getattr(other, name)), (kw, name)
    assert base.plan["seed"] == 11
    diff = run(scene, paths=600, seed=12, threads=1, chunk=64)
    assert diff.plan["seed"] == 12
    assert not base.moments.equals(diff.moments)
    assert not base.paths.equals(diff.paths)


def test_deterministic_variant(iso: Scene) -> None:
    none = Scene.from_dict({**iso.to_dict(), "noise": {"kind": "none"}})
    plan = none.plan()
    assert plan["variant"] == "isothermal-deterministic"
    assert plan["paths"] == 1
    res = run(none, paths=5000)
    assert res.plan["variant"] == "isothermal-deterministic"
    assert res.plan["paths"] == 1
    assert (res.moments["n"] == 1).all()
    assert (res.moments["std"] == 0.0).all()
    m = res.moments
    assert (m["min"] == m["max"]).all() and (m["mean"] == m["q50"]).all()
    # sigma0 = 0 is the same deterministic model.
    zero = iso.replace(noise={"sigma0": 0.0})
    assert zero.plan()["variant"] == "isothermal-deterministic"
    assert run(zero).moments.equals(res.moments)
    assert run(zero).events.equals(res.events)


# ---------------------------------------------------------------- write, plot


@pytest.fixture(scope="module")
def sampled(iso: Scene) -> stochpore.Result:
    return run(small(iso, sample_paths=2), paths=200)


def test_write_parquet(sampled: stochpore.Result, tmp_path) -> None:
    files = sampled.write(tmp_path / "out.parquet")
    assert files == [tmp_path / "out.parquet", tmp_path / "out.events.parquet",
                     tmp_path / "out.paths.parquet"]
    assert all(f.is_file() for f in files)
    assert pl.read_parquet(files[0]).equals(sampled.moments)
    assert pl.read_parquet(files[1]).equals(sampled.events)
    assert pl.read_parquet(files[2]).equals(sampled.paths)
    assert pl.read_parquet(files[0]).schema == sampled.moments.schema


def test_write_csv(sampled: stochpore.Result, tmp_path) -> None:
    files = sampled.write(tmp_path / "out.csv")
    assert [f.name for f in files] == ["out.csv", "out.events.csv", "out.paths.csv"]
    for f, frame in zip(files, (sampled.moments, sampled.events, sampled.paths), strict=True):
        back = pl.read_csv(f).cast(frame.schema)
        assert_frame_equal(back, frame, rel_tol=1e-12, abs_tol=0.0)


def test_write_without_paths_and_bad_suffix(iso: Scene, tmp_path) -> None:
    res = run(small(iso), paths=100)
    files = res.write(tmp_path / "m.parquet")
    assert [f.name for f in files] == ["m.parquet", "m.events.parquet"]
    assert not (tmp_path / "m.paths.parquet").exists()
    with pytest.raises(ValueError, match="suffix"):
        res.write(tmp_path / "m.xlsx")
    assert not (tmp_path / "m.xlsx").exists()


def test_plot(sampled: stochpore.Result) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.axes import Axes

    try:
        ax = sampled.plot("a")
        assert isinstance(ax, Axes)
        lines = ax.get_lines()
        # mean + two quantile lines + two sampled paths
        assert len(lines) >= 5
        mean = sampled.moments.filter(pl.col("variable") == "a").sort("t")["mean"].to_numpy()
        # in µm (tests/test_newcomer.py checks the units, band and title)
        assert any(np.allclose(line.get_ydata(), mean * 1e6, rtol=1e-15, atol=0)
                   for line in lines)
        ax2 = sampled.plot("v", ax=ax)
        assert ax2 is ax
        with pytest.raises(ValueError, match="not recorded"):
            sampled.plot("P")
    finally:
        plt.close("all")


# ---------------------------------------------------------------- run()


def test_run_accepts_scene_path_and_name(iso: Scene, tmp_path) -> None:
    p = tmp_path / "iso.toml"
    p.write_text(iso.to_toml(), encoding="utf-8")
    by_scene = run(iso, paths=128)
    by_path = run(p, paths=128)
    by_str_path = run(str(p), paths=128)
    by_name = run("iso-bench", paths=128)
    for other in (by_path, by_str_path, by_name):
        assert other.moments.equals(by_scene.moments)
        assert other.events.equals(by_scene.events)
    with pytest.raises(SceneError):
        run("no-such-scene-or-file")
    with pytest.raises(SceneError):
        run(iso, paths=128, threads=0)


def test_run_releases_the_gil(iso: Scene) -> None:
    """While a run works in a thread, the main thread keeps executing Python: its
    longest stall, counted from the moment the run starts, is far shorter than the
    run. (A call that held the GIL throughout would stall it for the whole run;
    checked by hand with a ctypes.PyDLL sleep in place of the run.)"""
    scene = iso.replace(ensemble={"paths": 20000})
    state: dict[str, Any] = {}
    started = threading.Event()

    def work() -> None:
        state["t0"] = time.monotonic()
        started.set()
        state["res"] = run(scene, threads=1)
        state["t1"] = time.monotonic()

    th = threading.Thread(target=work)
    th.start()
    started.wait()
    during, worst = 0, 0.0
    last = state["t0"]
    while th.is_alive():
        now = time.monotonic()
        if "t1" not in state:
            during += 1
        worst = max(worst, now - last)
        last = now
    th.join()
    duration = state["t1"] - state["t0"]
    assert state["res"].plan["paths"] == 20000
    assert duration > 0.05, "scene too small for the check to mean anything"
    assert during > 1000
    assert worst < 0.5 * duration, (worst, duration)


def test_keyboard_interrupt_stops_a_run(tmp_path) -> None:
    script = tmp_path / "long_run.py"
    script.write_text(textwrap.dedent("""
        import stochpore
        print("start", flush=True)
        stochpore.run("iso-bench", paths=10**7, threads=1, progress=False)
        print("finished", flush=True)
    """))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "start"
    out, err, latency = interrupt(proc)
    assert "finished" not in out
    assert "KeyboardInterrupt" in err
    assert proc.returncode != 0
    assert latency < 3.0, f"interrupt took {latency:.2f} s to land"


# ---------------------------------------------------------------- typing


def test_type_stubs_installed() -> None:
    pkg = importlib.resources.files("stochpore")
    assert pkg.joinpath("_native.pyi").is_file()
    assert pkg.joinpath("py.typed").is_file()


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy not installed")
def test_stubtest(tmp_path) -> None:
    proc = subprocess.run([sys.executable, "-m", "mypy.stubtest", "stochpore._native"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_simd_level_follows_the_cpu_and_the_override() -> None:
    # The copy the isothermal kernel runs: the CPU's best unless STOCHPORE_SIMD
    # (read once per process, hence the subprocesses) narrows it. The tables do
    # not depend on it (rust/core/tests/simd_dispatch.rs).
    def level(setting: str | None) -> tuple[str, int]:
        env = {k: v for k, v in os.environ.items() if k != "STOCHPORE_SIMD"}
        if setting is not None:
            env["STOCHPORE_SIMD"] = setting
        out = subprocess.run(
            [sys.executable, "-c", "import stochpore; print(*stochpore.simd_level())"],
            capture_output=True, text=True, env=env, timeout=60, check=True,
        ).stdout.split()
        return out[0], int(out[1])

    best = level(None)
    assert best in {("avx512", 8), ("avx2", 8), ("baseline", 4)}, best
    assert level("baseline") == ("baseline", 4)
    narrowed = level("avx2")
    assert narrowed == (best if best[0] != "avx512" else ("avx2", 8)), narrowed
