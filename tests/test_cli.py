"""The `stochpore` command line end to end, run as a subprocess: the console
script that the wheel installs (`stochpore.cli`, a front over the Python API that
prints the engine's reports) and the Rust binary of rust/cli, built by the tests if
need be (`_helpers.rust_cli`). Both must print the same plan and write the same tables
as the Python API, which runs the same engine."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import polars as pl
import pytest
import stochpore
from _helpers import console_script, interrupt, nan_to_null, rust_cli
from polars.testing import assert_frame_equal
from stochpore import Scene

REPO = Path(__file__).resolve().parents[1]
SECTIONS = {
    "model", "material", "geometry", "loading", "physics", "noise", "solver", "ensemble",
    "output",
}
PATHS = 500


@pytest.fixture(scope="module", params=["console", "rust"])
def cli(request) -> list[str]:
    if request.param == "rust":
        return [str(rust_cli())]
    return [console_script()]


def sh(cli: list[str], *args: Any, code: int = 0, cwd: Path | None = None,
       timeout: float = 120) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([*cli, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout, stdin=subprocess.DEVNULL)
    assert proc.returncode == code, (
        f"exit {proc.returncode} (wanted {code})\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    )
    return proc



def toml_loads(text: str) -> dict[str, Any]:
    """tomllib is in the standard library from Python 3.11 on."""
    tomllib = pytest.importorskip("tomllib" if sys.version_info >= (3, 11) else "tomli")
    return tomllib.loads(text)


@pytest.fixture(scope="module")
def py_result() -> stochpore.Result:
    """The Python API's run of the same built-in scene, paths and seed."""
    return stochpore.run(Scene.builtin("iso-bench"), paths=PATHS, threads=1, progress=False)


def read_json_table(cols: dict[str, list[Any]], like: pl.DataFrame) -> pl.DataFrame:
    """A JSON column dict as a frame with `like`'s column order and dtypes
    (JSON has no NaN: null stands for it, as in the Python API's tables)."""
    assert set(cols) == set(like.columns)
    return pl.DataFrame({c: cols[c] for c in like.columns},
                        schema={c: like.schema[c] for c in like.columns})


# ---------------------------------------------------------------- listing


def test_version(cli: list[str]) -> None:
    out = sh(cli, "--version").stdout
    assert out.split() == ["stochpore", stochpore.__version__]


def test_scenes_lists_builtins(cli: list[str]) -> None:
    out = sh(cli, "scenes").stdout
    lines = {ln.split()[0]: ln.split(None, 1)[1].strip() for ln in out.splitlines() if ln}
    assert dict(stochpore.builtin_scenes()) == lines
    assert {"iso-bench", "hmx-step"} <= set(lines)


@pytest.mark.parametrize("name", ["iso-bench", "hmx-step"])
def test_scenes_show(cli: list[str], name: str) -> None:
    text = sh(cli, "scenes", "show", name).stdout
    doc = toml_loads(text)
    assert doc["model"] == "pore"
    assert set(doc) <= SECTIONS
    assert {"material", "geometry", "loading", "noise", "solver", "ensemble", "output"} <= set(doc)
    assert Scene.from_toml(text) == Scene.builtin(name)


def test_scenes_show_unknown(cli: list[str]) -> None:
    err = sh(cli, "scenes", "show", "no-such", code=2).stderr
    assert "no-such" in err and "iso-bench" in err


def test_materials(cli: list[str]) -> None:
    out = sh(cli, "materials").stdout
    rows = {ln.split()[0]: ln for ln in out.splitlines()[1:] if ln and not ln.startswith("units")}
    assert "HMX" in rows
    for m in stochpore.materials():
        assert m["name"] in rows
        assert m["source"] in rows[m["name"]]


# ---------------------------------------------------------------- check


def check_fields(text: str) -> dict[str, str]:
    fields = {}
    for ln in text.splitlines():
        if ln.startswith("warning:") or not ln.strip():
            continue
        fields[ln[:22].strip()] = ln[22:].strip()
    return fields


def test_check_prints_the_plan(cli: list[str]) -> None:
    plan = Scene.builtin("iso-bench").plan(threads=2)
    f = check_fields(sh(cli, "check", "iso-bench", "--threads", 2).stdout)
    for key in ("variant", "state", "solver", "dt", "steps", "paths", "memory",
                "explicit dt limit", "collapse threshold"):
        assert key in f, key
    assert f["variant"] == plan["variant"] == "isothermal-stochastic"
    assert f["state"].startswith(f"{plan['state_size']} values")
    assert f["solver"].startswith(plan["solver"])
    assert float(f["dt"].split()[0]) == plan["dt_max"] == 1e-12
    assert f["steps"].startswith(f"{plan['steps']} per path over {plan['output_times']}")
    mib = float(f["memory"].split()[1])
    assert mib == pytest.approx(plan["memory_bytes"] / 2**20, abs=0.051)
    st = plan["stability"]
    lim = f["explicit dt limit"].split()
    assert float(lim[0]) == pytest.approx(st["dt_limit_at_a0"], rel=1e-3)
    assert float(lim[4]) == pytest.approx(st["dt_limit_at_collapse"], rel=1e-3)
    pc = float(f["collapse threshold"].split()[2])
    assert pc == pytest.approx(plan["p_threshold"], rel=1e-4)


def test_check_json_is_the_plan(cli: list[str]) -> None:
    out = sh(cli, "check", "iso-bench", "--json", "--threads", 2).stdout
    doc = json.loads(out)
    for key in ("variant", "state_size", "solver", "dt_max", "steps", "memory_bytes",
                "stability", "warnings"):
        assert key in doc, key
    assert "dt_limit_at_a0" in doc["stability"]
    assert doc == Scene.builtin("iso-bench").plan(threads=2)
    doc = json.loads(sh(cli, "check", "iso-bench", "--json", "--paths", 123).stdout)
    assert doc["paths"] == doc["paths_requested"] == 123


def test_check_refuses_a_dt_above_the_stability_limit(cli: list[str], tmp_path: Path) -> None:
    scene = Scene.builtin("hmx-step")
    limit = scene.plan()["stability"]["dt_limit_at_a0"]
    assert limit < 1e-11
    coarse = scene.replace(solver={"dt": 1e-11})  # valid keys, impossible step
    p = tmp_path / "hmx-coarse.toml"
    p.write_text(coarse.to_toml(), encoding="utf-8")
    # `check` shows the plan with the warning; `run` refuses before any step.
    assert any("stability limit" in w for w in coarse.plan()["warnings"])
    out = sh(cli, "check", p).stdout
    assert any(ln.startswith("warning:") and "stability limit" in ln for ln in out.splitlines())
    err = sh(cli, "run", p, code=2).stderr
    assert "solver.dt = 1e-11" in err and "stability limit" in err
    with pytest.raises(stochpore.SceneError, match="solver.dt"):
        stochpore.run(coarse, paths=64, progress=False)
    # At its own dt the built-in scene is stable at a0, and the plan warns about
    # the radii below which dt exceeds the limit.
    out = sh(cli, "check", "hmx-step").stdout
    warnings = [ln for ln in out.splitlines() if ln.startswith("warning:")]
    assert warnings and "radii below" in warnings[0]


# ---------------------------------------------------------------- run


def test_run_csv_matches_python(cli: list[str], tmp_path: Path,
                                py_result: stochpore.Result) -> None:
    out = tmp_path / "iso.csv"
    sh(cli, "run", "iso-bench", "--paths", PATHS, "--threads", 2, "--out", out)
    assert out.is_file() and (tmp_path / "iso.events.csv").is_file()
    assert not (tmp_path / "iso.paths.csv").exists()  # iso-bench samples no paths
    m = pl.read_csv(out)
    assert m.columns == py_result.moments.columns
    assert_frame_equal(nan_to_null(m.cast(py_result.moments.schema)), py_result.moments,
                       rel_tol=1e-12, abs_tol=0.0)
    e = pl.read_csv(tmp_path / "iso.events.csv")
    assert_frame_equal(nan_to_null(e.cast(py_result.events.schema)), py_result.events,
                       rel_tol=1e-12, abs_tol=0.0)


def test_run_parquet_matches_python(cli: list[str], tmp_path: Path,
                                    py_result: stochpore.Result) -> None:
    out = tmp_path / "iso.parquet"
    sh(cli, "run", "iso-bench", "--paths", PATHS, "--threads", 2, "--out", out)
    m = pl.read_parquet(out)
    e = pl.read_parquet(tmp_path / "iso.events.parquet")
    assert m.columns == py_result.moments.columns
    # Exact: the same engine and the same binary doubles.
    assert nan_to_null(m.cast(py_result.moments.schema)).equals(py_result.moments)
    assert nan_to_null(e.cast(py_result.events.schema)).equals(py_result.events)


def test_run_parquet_with_sampled_paths(cli: list[str], tmp_path: Path) -> None:
    scene = Scene.builtin("iso-bench").replace(output={"times": 6, "sample_paths": 2})
    p = tmp_path / "sampled.toml"
    p.write_text(scene.to_toml(), encoding="utf-8")
    sh(cli, "run", p, "--paths", 100, "--threads", 1, "--quiet", "--out", tmp_path / "s.parquet")
    want = stochpore.run(scene, paths=100, threads=1, progress=False)
    got = pl.read_parquet(tmp_path / "s.paths.parquet")
    assert got.height == 2 * 6 * 3
    assert got.cast(want.paths.schema).equals(want.paths)


def test_run_json_matches_python(cli: list[str], tmp_path: Path,
                                 py_result: stochpore.Result) -> None:
    out = tmp_path / "iso.json"
    sh(cli, "run", "iso-bench", "--paths", PATHS, "--threads", 2, "--out", out)
    doc = json.loads(out.read_text())
    assert set(doc) == {"plan", "moments", "events", "paths", "histograms", "profiles"}
    assert doc["plan"] == Scene.builtin("iso-bench").plan(paths=PATHS, threads=2)
    assert_frame_equal(read_json_table(doc["moments"], py_result.moments), py_result.moments,
                       rel_tol=1e-12, abs_tol=0.0)
    assert_frame_equal(read_json_table(doc["events"], py_result.events), py_result.events,
                       rel_tol=1e-12, abs_tol=0.0)
    assert all(len(v) == 0 for v in doc["paths"].values())
    assert set(doc["paths"]) == {"path", "t", "variable", "value"}


def test_run_summary(cli: list[str], py_result: stochpore.Result) -> None:
    out = sh(cli, "run", "iso-bench", "--paths", PATHS, "--threads", 2).stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("collapse by t_end"))
    # "collapse by t_end = 1.5000e-9 s: 0.7320 (sem 1.98e-2), mean hitting time 1.0609e-9 s"
    frac = float(line.split(":")[1].split()[0])
    want = py_result.events["fraction"][-1]
    assert frac == pytest.approx(want, abs=5e-5)
    hit = float(line.split("mean hitting time")[1].split()[0])
    assert hit == pytest.approx(py_result.events["t_hit_mean"][-1], rel=1e-4)
    for var in ("a", "v", "alpha"):
        assert any(ln.split()[:2] == [var, "mean"] for ln in out.splitlines()), var


def test_run_quiet_prints_nothing(cli: list[str]) -> None:
    proc = sh(cli, "run", "iso-bench", "--paths", 200, "--threads", 1, "--quiet")
    assert proc.stdout == ""


def test_run_seed_and_paths_overrides(cli: list[str], tmp_path: Path,
                                      py_result: stochpore.Result) -> None:
    sh(cli, "run", "iso-bench", "--paths", PATHS, "--seed", 2, "--threads", 1, "--quiet",
       "--out", tmp_path / "s2.parquet")
    s2 = nan_to_null(pl.read_parquet(tmp_path / "s2.parquet").cast(py_result.moments.schema))
    assert not s2.equals(py_result.moments)
    want = stochpore.run("iso-bench", paths=PATHS, seed=2, threads=1, progress=False)
    assert s2.equals(want.moments)

    sh(cli, "run", "iso-bench", "--paths", 192, "--threads", 1, "--quiet",
       "--out", tmp_path / "p.json")
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["plan"]["paths"] == 192
    assert set(doc["moments"]["n"]) == {192}
    assert set(doc["events"]["n"]) == {192}


def test_run_bad_input(cli: list[str], tmp_path: Path) -> None:
    err = sh(cli, "run", "iso-bench", "--out", tmp_path / "x.txt", code=2).stderr
    assert "--out" in err
    assert not (tmp_path / "x.txt").exists()
    sh(cli, "run", tmp_path / "missing.toml", code=2)
    sh(cli, "run", "iso-bench", "--threads", 0, code=2)
    bad = tmp_path / "bad.toml"
    bad.write_text(Scene.builtin("iso-bench").to_toml().replace("dt = ", "dt = -"))
    err = sh(cli, "check", bad, code=2).stderr
    assert "dt" in err


def test_run_interrupt(cli: list[str]) -> None:
    proc = subprocess.Popen(
        [*cli, "run", "iso-bench", "--paths", str(10**7), "--threads", "1", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
    )
    _, err, latency = interrupt(proc)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert latency < 3.0
