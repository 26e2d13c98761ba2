"""Parameter sweeps: the cartesian product in one tidy table whose rows are
exactly those of single runs, locally, on Dask and from the CLI; bad keys and
values are named."""

from __future__ import annotations

import polars as pl
import pytest
import stochpore
import stochpore.cli
from _scale import assert_bitwise, small_scene

PARAMS = {"loading.P": [1e9, 2e9], "geometry.a0": [1e-6, 1.2e-6, 1.4e-6]}


def single(sc: stochpore.Scene, p: float, a0: float, **kw) -> stochpore.Result:
    d = sc.to_dict()
    d["loading"]["P"] = p
    d["geometry"]["a0"] = a0
    return stochpore.run(stochpore.Scene.from_dict(d), progress=False, threads=2, **kw)


@pytest.fixture(scope="module")
def table() -> pl.DataFrame:
    return stochpore.sweep(small_scene(), PARAMS, paths=200, seed=5, threads=2)


def test_product_order_and_parameter_columns_first(table) -> None:
    assert table.columns[:2] == ["loading.P", "geometry.a0"]
    rows_per_run = 4 * 3  # times x variables
    assert table.height == 6 * rows_per_run
    points = table.select("loading.P", "geometry.a0").unique(maintain_order=True).rows()
    # The last key varies fastest.
    assert points == [(1e9, 1e-6), (1e9, 1.2e-6), (1e9, 1.4e-6),
                      (2e9, 1e-6), (2e9, 1.2e-6), (2e9, 1.4e-6)]


def test_each_point_is_bitwise_a_single_run(table) -> None:
    sc = small_scene()
    for p, a0 in [(1e9, 1.2e-6), (2e9, 1.4e-6)]:
        part = table.filter((pl.col("loading.P") == p) & (pl.col("geometry.a0") == a0))
        assert_bitwise(part.drop("loading.P", "geometry.a0"),
                       single(sc, p, a0, paths=200, seed=5).moments)
    # The parameters matter: a higher load shrinks the pore faster.
    last = table.filter(pl.col("t") == pl.col("t").max(), pl.col("variable") == "a",
                        pl.col("geometry.a0") == 1e-6).sort("loading.P")
    assert last["mean"][1] < last["mean"][0]


def test_events_table_and_string_values() -> None:
    ev = stochpore.sweep(small_scene(), {"noise.spatial": ["uniform", "white"]}, paths=64,
                         table="events")
    assert ev.columns[0] == "noise.spatial"
    assert ev["noise.spatial"].unique(maintain_order=True).to_list() == ["uniform", "white"]
    assert "fraction" in ev.columns


def test_sweep_on_dask_equals_the_local_sweep(table) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as c:
        dist = stochpore.sweep(small_scene(), PARAMS, paths=200, seed=5, client=c)
    assert_bitwise(dist, table)


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"loading.Px": [1e9]}, r"loading.Px = 1000000000.0.*unknown key"),
        ({"geometry.a0": [1e-6, -1.0]}, r"geometry.a0 = -1.0"),
        ({"loading.P.x": [1]}, r"'loading.P' is a value"),
        ({"P": [1e9]}, r"sweep key 'P'"),
        ({"loading.P": []}, r"sweep loading.P: needs at least one value"),
        ({}, r"non-empty dict"),
        ({"noise.spatial": ["pink"]}, r"noise.spatial = 'pink'"),
    ],
)
def test_bad_keys_and_values_are_named(params, match) -> None:
    with pytest.raises(stochpore.SceneError, match=match):
        stochpore.sweep(small_scene(), params, paths=64)


def test_bad_table_name() -> None:
    with pytest.raises(ValueError, match="table = 'moment'"):
        stochpore.sweep(small_scene(), {"loading.P": [1e9]}, table="moment")


def test_cli_sweep_writes_the_same_table(tmp_path, table, capfd) -> None:
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(small_scene().to_toml())
    out = tmp_path / "sweep.csv"
    code = stochpore.cli.main([
        "sweep", str(scene_file), "--set", "loading.P=1e9,2e9",
        "--set", "geometry.a0=1e-6,1.2e-6,1.4e-6", "--paths", "200", "--seed", "5",
        "--threads", "2", "-q", "--out", str(out)])
    assert code == 0
    got = pl.read_csv(out)
    assert got.columns == table.columns
    # CSV keeps each f64 in shortest round-trip form: equal lists mean equal bits.
    for col in ("loading.P", "geometry.a0", "t", "mean", "std", "q50"):
        assert got[col].to_list() == table[col].to_list(), col
    # Without --out the table goes to stdout as CSV.
    capfd.readouterr()
    assert stochpore.cli.main(["sweep", str(scene_file), "--set",
                                  "loading.P=1e9", "--paths", "64", "-q"]) == 0
    text = capfd.readouterr().out
    assert text.splitlines()[0].startswith("loading.P,t,variable,n,mean")
    assert stochpore.cli.main(["sweep", str(scene_file), "--set",
                                  "noise.spatial=uniform,white", "--paths", "64", "-q",
                                  "--table", "events"]) == 0
    lines = capfd.readouterr().out.splitlines()
    assert lines[0].startswith("noise.spatial,t,event,count,n,fraction")
    assert {ln.split(",")[0] for ln in lines[1:]} == {"uniform", "white"}


@pytest.mark.parametrize(
    ("arg", "match"),
    [
        ("loading.Px=1e9", "loading.Px"),
        ("geometry.a0=-1", "geometry.a0"),
        ("loading.P", "--set"),
        ("loading.P=1e9,,2e9", "--set loading.P"),
        (["loading.P=1e9", "loading.P=2e9"], "is given twice"),
    ],
)
def test_cli_bad_set_exits_2_naming_it(tmp_path, capfd, arg, match) -> None:
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(small_scene().to_toml())
    capfd.readouterr()
    sets = [a for x in ([arg] if isinstance(arg, str) else arg) for a in ("--set", x)]
    code = stochpore.cli.main(["sweep", str(scene_file), *sets,
                                  "--paths", "64", "-q"])
    assert code == 2
    assert match in capfd.readouterr().err
