"""Issue 15, "A newcomer's first hour", on the Python side: every bad argument is a
SceneError naming the argument, the value and what is allowed; scene dicts of the
wrong type say the same; to_toml writes readable floats; a run of fewer paths than
the scene samples caps the samples with a note; empty cells are null; plots are in
readable units, with the band inside the variable's domain and the scene as title."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import polars as pl
import pytest
import stochpore
from stochpore import Scene, SceneError
from stochpore._result import unit_scale
from stochpore._scene import format_float, readable_floats

ISO = Scene.builtin("iso-bench")
# iso-bench cut short: 6 output times over 0.3 ns, a few ms per 100 paths.
SHORT = ISO.replace(output={"t_end": 3e-10, "times": 6})


def run(scene: Scene, **kw: Any) -> stochpore.Result:
    kw.setdefault("threads", 1)
    kw.setdefault("progress", False)
    return stochpore.run(scene, **kw)


# ---------------------------------------------------------------- arguments

COUNT = "must be a whole number >= 1"
SEED = "must be a whole number from 0 to 2^64 - 1"


@pytest.mark.parametrize(("kw", "want"), [
    ({"paths": -1}, ["paths = -1", COUNT]),
    ({"paths": 0}, ["paths = 0", COUNT]),
    ({"paths": 1000.5}, ["paths = 1000.5", COUNT, "not a fraction"]),
    ({"paths": float("inf")}, ["paths = inf", COUNT]),
    ({"paths": "1000"}, ["paths = '1000'", COUNT, "not str"]),
    ({"paths": True}, ["paths = True", COUNT, "not a bool"]),
    ({"paths": 2**64}, [f"paths = {2**64}", COUNT]),
    ({"seed": -1}, ["seed = -1", SEED]),
    ({"seed": 2**64}, [f"seed = {2**64}", SEED]),
    ({"seed": 1.5}, ["seed = 1.5", SEED]),
    ({"threads": -1}, ["threads = -1", COUNT, "None for all cores"]),
    ({"threads": 0}, ["threads = 0", COUNT]),
    ({"threads": 2.5}, ["threads = 2.5", COUNT]),
    ({"chunk": -64}, ["chunk = -64", COUNT]),
    ({"checkpoint_every": -1.0}, ["checkpoint_every = -1.0", "seconds >= 0"]),
    ({"checkpoint_every": "60"}, ["checkpoint_every = '60'", "not str"]),
    ({"resume": True}, ["resume = True", "needs checkpoint"]),
    ({"resume": "yes"}, ["resume = 'yes'", "True or False"]),
    ({"checkpoint": 3}, ["checkpoint = 3", "file path"]),
])
def test_run_argument_errors_name_the_argument_and_value(kw: dict[str, Any],
                                                          want: list[str]) -> None:
    with pytest.raises(SceneError) as e:
        run(SHORT, **kw)
    for text in want:
        assert text in str(e.value), (text, str(e.value))
    assert "OverflowError" not in str(e.value) and "TypeError" not in str(e.value)


def test_scene_error_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="paths = -1"):
        run(SHORT, paths=-1)


def test_integral_floats_count_as_counts() -> None:
    a = run(SHORT, paths=1e3, seed=2.0, threads=1.0)
    b = run(SHORT, paths=1000, seed=2, threads=1)
    assert a.plan["paths"] == 1000
    assert a.moments.equals(b.moments)
    assert run(SHORT, paths=np.int64(128)).plan["paths"] == 128


def test_the_scene_argument() -> None:
    with pytest.raises(SceneError, match=r"scene = 3: must be a Scene, a scene file path or "
                                         r"a built-in scene name \(iso-bench"):
        run(3)  # type: ignore[arg-type]


def test_plan_argument_errors() -> None:
    with pytest.raises(SceneError, match="paths = -5: must be a whole number >= 1"):
        SHORT.plan(paths=-5)
    with pytest.raises(SceneError, match="seed = -1"):
        SHORT.plan(seed=-1)
    with pytest.raises(SceneError, match="threads = 0"):
        SHORT.plan(threads=0)
    assert SHORT.plan(paths=2e3)["paths"] == 2000


def test_sweep_and_work_precision_argument_errors() -> None:
    with pytest.raises(SceneError, match="paths = -1"):
        stochpore.sweep(SHORT, {"loading.P": [1e9]}, paths=-1)
    with pytest.raises(SceneError, match="seed = -2"):
        stochpore.sweep(SHORT, {"loading.P": [1e9]}, seed=-2)
    with pytest.raises(SceneError, match="threads = 0.5"):
        stochpore.sweep(SHORT, {"loading.P": [1e9]}, threads=0.5)
    with pytest.raises(SceneError, match="paths = 1: must be a whole number >= 2"):
        stochpore.work_precision(SHORT, paths=1)
    with pytest.raises(SceneError, match="seed = -1"):
        stochpore.work_precision(SHORT, seed=-1)


def test_checkpoint_and_distributed_argument_errors() -> None:
    with pytest.raises(SceneError, match="seed = -1"):
        stochpore.checkpoint.fingerprint(SHORT, seed=-1)
    with pytest.raises(SceneError, match="path = 3: must be a checkpoint file path"):
        stochpore.checkpoint.info(3)  # type: ignore[arg-type]
    # Checked before any cluster is needed.
    for kw, text in [({"paths": -1}, "paths = -1"), ({"seed": -1}, "seed = -1"),
                     ({"threads": 0}, "threads = 0"), ({"chunk": 0}, "chunk = 0"),
                     ({"retries": -1}, "retries = -1: must be a whole number >= 0")]:
        with pytest.raises(SceneError, match=text):
            stochpore.distributed.submit(SHORT, "tcp://127.0.0.1:1", **kw)


def test_bench_argument_errors(capsys: pytest.CaptureFixture[str]) -> None:
    from stochpore import bench

    assert bench.main(["--paths", "-1"]) == 2
    assert "--paths = -1: must be a whole number >= 1" in capsys.readouterr().err
    assert bench.main(["--seed", "-1"]) == 2
    assert "--seed = -1: must be a whole number from 0" in capsys.readouterr().err


# ---------------------------------------------------------------- scene dicts


@pytest.mark.parametrize(("section", "keys", "want"), [
    ("loading", {"P": "1 GPa"}, "loading.P = '1 GPa': got a string; must be a number (Pa"),
    ("ensemble", {"paths": -3}, "ensemble.paths = -3: must be a whole number of paths (>= 1)"),
    ("ensemble", {"paths": 1.5}, "ensemble.paths = 1.5: must be a whole number of paths"),
    ("output", {"times": [0.0, "x"]}, "output.times[1] = 'x': got a string; must be a number"),
    ("noise", {"kind": 3}, 'noise.kind = 3: got a value that is not a string; must be one of '
                           '"none", "constant"'),
    ("solver", {"method": "rk4"}, 'solver.method = "rk4": must be one of "euler", "heun"'),
    ("physics", {"thermal": "yes"}, "physics.thermal = 'yes' (str): must be true or false"),
    ("physics", {"thermal": 0}, "physics.thermal = 0 (int): must be true or false"),
])
def test_scene_dict_type_errors_name_key_and_value(section: str, keys: dict[str, Any],
                                                   want: str) -> None:
    with pytest.raises(SceneError) as e:
        ISO.replace(**{section: keys})
    assert want in str(e.value)
    for internal in ("TypeError", "OverflowError", "PyString", "pythonize", "unknown variant",
                     "invalid type"):
        assert internal not in str(e.value)


def test_scene_dict_must_be_a_dict() -> None:
    with pytest.raises(SceneError, match=r"Scene.from_dict: d = \[1\]: must be a dict"):
        Scene.from_dict([1])  # type: ignore[arg-type]
    with pytest.raises(SceneError, match=r"scene = \[1\]: must be a dict of sections"):
        stochpore._native.NativeScene.from_dict([1])  # type: ignore[arg-type]


# ---------------------------------------------------------------- to_toml


@pytest.mark.parametrize(("x", "text"), [
    (1e-12, "1.0e-12"), (1.5e-9, "1.5e-9"), (1e9, "1.0e9"), (2.6e8, "2.6e8"),
    (300.0, "300.0"), (0.005, "0.005"), (0.0, "0.0"), (-1e-6, "-1.0e-6"),
    (1900.0, "1900.0"), (1.0 / 3.0, "0.3333333333333333"), (1e-300, "1.0e-300"),
    (123456789.0, "1.23456789e8"), (5.7e4, "57000.0"),
])
def test_format_float(x: float, text: str) -> None:
    assert format_float(x) == text
    assert float(text) == x


def test_to_toml_writes_readable_floats() -> None:
    text = ISO.to_toml()
    assert "dt = 1.0e-12\n" in text and "t_end = 1.5e-9\n" in text
    assert "P = 1.0e9\n" in text and "a0 = 1.0e-6\n" in text
    assert "0.000000000001" not in text and "1000000000.0" not in text
    assert readable_floats('x = "0.000001"\ny = 0.000001\n') == 'x = "0.000001"\ny = 1.0e-6\n'


@pytest.mark.parametrize("name", [n for n, _ in stochpore.builtin_scenes()])
def test_to_toml_round_trips_every_builtin(name: str) -> None:
    scene = Scene.builtin(name)
    assert Scene.from_toml(scene.to_toml()) == scene


# ---------------------------------------------------------------- sample_paths


def test_fewer_paths_than_the_scene_samples_caps_the_samples() -> None:
    scene = SHORT.replace(output={"sample_paths": 4})
    res = run(scene, paths=1)
    assert res.plan["notes"] == ["output.sample_paths = 4 exceeds paths = 1: capped at 1"]
    assert res.paths["path"].unique().to_list() == [0]
    assert res.paths.height == 6 * 3
    res3 = run(scene, paths=3)
    assert sorted(res3.paths["path"].unique().to_list()) == [0, 1, 2]
    # The paths it does sample are the full run's first paths.
    full = run(scene, paths=64)
    assert "notes" not in full.plan
    assert SHORT.replace(output={"sample_paths": 4}).plan(paths=2)["notes"] == [
        "output.sample_paths = 4 exceeds paths = 2: capped at 2"]


# ---------------------------------------------------------------- null cells


@pytest.fixture(scope="module")
def histo() -> stochpore.Result:
    return run(SHORT.replace(output={"histogram_bins": 8}), paths=256, seed=4)


def test_empty_cells_are_null_not_nan(histo: stochpore.Result) -> None:
    for name in ("moments", "events", "histograms"):
        frame: pl.DataFrame = getattr(histo, name)
        floats = [c for c, t in frame.schema.items() if t == pl.Float64]
        nans = frame.select(pl.col(floats).is_nan().sum()).row(0)
        assert sum(nans) == 0, (name, dict(zip(floats, nans, strict=True)))
    m = histo.moments
    # At t = 0 every path is at a0: no spread, so skew and kurt are undefined.
    t0 = m.filter(pl.col("t") == 0.0)
    assert t0["skew"].is_null().all() and t0["kurt"].is_null().all()
    assert m.filter(pl.col("t") > 0.0, pl.col("variable") == "a")["skew"].is_not_null().all()
    # No pore collapses by 0.3 ns: no hitting time.
    e = histo.events
    assert (e["count"] == 0).all() and e["t_hit_mean"].is_null().all()
    # The rows below and above the histogram range have no density.
    h = histo.histograms
    outside = h.filter(pl.col("bin_lo").is_infinite() | pl.col("bin_hi").is_infinite())
    assert outside.height > 0 and outside["density"].is_null().all()
    assert h.filter(pl.col("bin_lo").is_finite(), pl.col("bin_hi").is_finite())[
        "density"].is_not_null().all()


# ---------------------------------------------------------------- plots


@pytest.mark.parametrize(("unit", "values", "want"), [
    ("m", [1e-6, 2e-7], (1e6, "µm")), ("m", [3e-9], (1e9, "nm")), ("s", [1.5e-9], (1e9, "ns")),
    ("Pa", [2e9], (1e-9, "GPa")), ("J", [4e-12], (1e12, "pJ")), ("K", [900.0], (1.0, "K")),
    ("m/s", [300.0], (1.0, "m/s")), ("m", [0.0], (1.0, "m")), ("s", [1000.0], (1.0, "s")),
])
def test_unit_scale(unit: str, values: list[float], want: tuple[float, str]) -> None:
    factor, label = unit_scale(unit, values, largest=0 if unit == "s" else 12)
    assert (factor, label) == want


def test_plot_band_units_and_title() -> None:
    import matplotlib.pyplot as plt

    # Past the collapse time, the spread of a is larger than its mean.
    res = run(ISO.replace(output={"sample_paths": 2}), paths=256, seed=1)
    a = res.moments.filter(pl.col("variable") == "a")
    assert (a["mean"] - a["std"]).min() < 0.0, "the case must have mean - std below 0"
    try:
        ax = res.plot("a")
        band = ax.collections[0]
        ys = np.concatenate([p.vertices[:, 1] for p in band.get_paths()])
        assert ys.min() >= 0.0, ys.min()
        assert "clipped" in band.get_label()
        assert ax.get_ylabel() == "a (µm)" and ax.get_xlabel() == "t (ns)"
        assert ax.get_title() == "iso-bench: a, 256 paths"
        assert not ax.yaxis.get_major_formatter().get_useOffset()
        top = max(float(np.nanmax(line.get_ydata())) for line in ax.get_lines())
        assert 0.5 < top < 2.0  # a0 = 1 µm: the values are in µm
        ax2 = res.plot("v")
        assert ax2.get_ylabel() == "v (m/s)" and not math.isnan(ax2.get_ylim()[0])
    finally:
        plt.close("all")


def test_results_know_their_scene(tmp_path) -> None:
    assert run(SHORT, paths=64).scene == "iso-bench"
    f = tmp_path / "my-run.toml"
    f.write_text(SHORT.to_toml(), encoding="utf-8")
    assert Scene.load(f).name == "my-run"
    assert run(Scene.load(f), paths=64).scene == "my-run"
    assert Scene.from_toml(SHORT.to_toml()).name is None


# ---------------------------------------------------------------- quickstart


def test_quickstart_names_the_time_it_reports(tmp_path) -> None:
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "quickstart.py"
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("collapsed by"))
    # iso-bench's output times are 0.03 ns apart: 0.99 ns is the nearest to 1 ns.
    assert line.startswith("collapsed by t = 0.99 ns: "), line
    assert (tmp_path / "iso-bench.png").is_file()


@pytest.mark.parametrize("module", ["flow_bench", "dist_bench"])
def test_other_bench_argument_errors(module: str, capsys: pytest.CaptureFixture[str]) -> None:
    import importlib

    main = importlib.import_module(f"stochpore.{module}").main
    with pytest.raises(SystemExit) as e:
        main(["--paths", "-1"])
    assert e.value.code == 2
    assert "argument --paths: -1: must be a whole number >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--repeat", "2.5"])
    assert "argument --repeat: 2.5: must be a whole number >= 1" in capsys.readouterr().err
