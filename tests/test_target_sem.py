"""[ensemble.target_sem]: the run stops at the first check (every `batch` paths)
where the target holds, reproducibly; the cap; the report; bad settings."""

from __future__ import annotations

import copy

import polars as pl
import pytest
import stochpore
import stochpore.cli
from _scale import BASE, assert_bitwise, assert_same_result, small_scene


def target(**kw) -> dict:
    return {"ensemble": {"target_sem": {"variables": ["a"], "batch": 128, **kw}}}


def run(sc: stochpore.Scene, **kw) -> stochpore.Result:
    return stochpore.run(sc, progress=False, **{"threads": 2, **kw})


def sem_ok(res: stochpore.Result, t: float, rel: float) -> bool:
    row = res.moments.filter((pl.col("variable") == "a") & (pl.col("t") == t))
    return bool(row["sem"][0] <= rel * abs(row["mean"][0]))


def test_stops_at_the_first_batch_that_meets_a_relative_target() -> None:
    sc = small_scene(**target(relative=2e-3))
    res = run(sc, paths=20_000, seed=4)
    n = res.stop["paths"]
    assert res.stop["target_met"] is True
    assert 128 <= n < 20_000 and n % 128 == 0
    assert (res.moments["n"] == n).all()
    # Every checked cell (variable a at all 4 output times) meets its bound ...
    assert res.target.height == 4 and res.target["met"].all()
    assert (res.target["sem"] <= res.target["limit"]).all()
    t_end = res.moments["t"].max()
    assert sem_ok(res, t_end, 2e-3)
    # ... it is exactly a plain run of n paths ...
    assert_same_result(res, run(small_scene(), paths=n, seed=4))
    # ... and one batch earlier the target did not hold (at the last time, where
    # the spread is largest).
    assert not sem_ok(run(small_scene(), paths=n - 128, seed=4), t_end, 2e-3)


def test_same_stop_and_tables_whatever_the_threads_and_chunk() -> None:
    sc = small_scene(**target(relative=1.5e-3))
    ref = run(sc, paths=20_000, seed=8, threads=1, chunk=64)
    for threads, chunk in [(2, 64), (2, 448), (1, 1000)]:
        res = run(sc, paths=20_000, seed=8, threads=threads, chunk=chunk)
        assert res.stop == ref.stop
        assert_same_result(res, ref)
        assert_bitwise(res.target, ref.target)


def test_the_cap_stops_an_unreachable_target() -> None:
    sc = small_scene(**target(relative=1e-7))
    res = run(sc, paths=300, seed=1)
    assert res.stop == {"paths": 300, "target_met": False}
    # At t = 0 every path is at a0 (sem 0): met there, not later.
    assert res.target.sort("t")["met"].to_list() == [True, False, False, False]


def test_absolute_bound_on_chosen_times() -> None:
    # sem of a (m) at 0.2 ns below 1e-9 m: std ~ 2e-8 m needs a few hundred paths.
    t = [2e-10]
    sc = small_scene(**target(absolute=1e-9, times=t))
    res = run(sc, paths=20_000, seed=3)
    assert res.stop["target_met"] is True
    assert res.target["t"].to_list() == pytest.approx(t, rel=1e-12)
    assert res.target["sem"][0] <= 1e-9
    n = res.stop["paths"]
    earlier = run(small_scene(), paths=n - 128, seed=3).moments
    row = earlier.filter((pl.col("variable") == "a") & (pl.col("t") == res.target["t"][0]))
    assert row["sem"][0] > 1e-9


def test_a_run_without_target_reports_none() -> None:
    res = run(small_scene(), paths=64)
    assert res.stop == {"paths": 64, "target_met": None}
    assert res.target.height == 0
    assert "met" in res.target.columns


@pytest.mark.parametrize(
    ("keys", "match"),
    [
        ({"relative": 0.01, "absolute": 1e-9}, "not both"),
        ({}, "needs relative"),
        ({"relative": -0.1}, r"target_sem.relative = -0.1"),
        ({"absolute": float("nan")}, "target_sem.absolute = NaN"),
        ({"relative": 0.01, "variables": ["P"]}, "target_sem.variables = P"),
        ({"relative": 0.01, "times": [1.23e-10]}, r"target_sem.times = 1.23e-10"),
        ({"relative": 0.01, "batch": 100}, "target_sem.batch = 100"),
        ({"relative": 0.01, "batch": 0}, "target_sem.batch = 0"),
        ({"relative": 0.01, "every": 3}, "every"),
    ],
)
def test_bad_targets_name_key_and_value(keys: dict, match: str) -> None:
    d = copy.deepcopy(BASE)
    d["output"].update(t_end=3e-10, times=4)
    d["ensemble"]["target_sem"] = keys
    with pytest.raises(stochpore.SceneError, match=match):
        stochpore.Scene.from_dict(d).plan()


def test_cli_reports_the_stop(tmp_path, capfd) -> None:
    sc = small_scene(**target(relative=2e-3))
    path = tmp_path / "t.toml"
    path.write_text(sc.to_toml())
    code = stochpore.cli.main(["run", str(path), "--paths", "20000",
                                  "--seed", "4", "--threads", "2"])
    out = capfd.readouterr().out
    assert code == 0
    n = run(sc, paths=20_000, seed=4).stop["paths"]
    assert f"target_sem met after {n} paths" in out
    code = stochpore.cli.main(["run", str(path), "--paths", "20000",
                                  "--seed", "4", "-q", "--out", str(tmp_path / "r.csv")])
    assert code == 0
    tgt = pl.read_csv(tmp_path / "r.target.csv")
    assert tgt["met"].to_list() == [1, 1, 1, 1]
    assert (tgt["n"] == n).all()
    capfd.readouterr()
    assert stochpore.cli.main(["check", str(path)]) == 0
    assert "sem <= 2e-3 |mean| in 4 cells, checked every 128 paths" in capfd.readouterr().out
    files = run(sc, paths=20_000, seed=4).write(tmp_path / "py.csv")
    assert tmp_path / "py.target.csv" in files
    assert pl.read_csv(tmp_path / "py.target.csv")["met"].all()
