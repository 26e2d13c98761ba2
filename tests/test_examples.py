"""Every scene shipped in examples/ loads, plans and runs: a few paths give tables
whose means are finite in every cell that holds values (a windowed increment has none
before its window), every variable has such cells, and the plan names its variant."""

import math
from pathlib import Path

import polars as pl
import pytest
import stochpore

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCENES = sorted(EXAMPLES.glob("*.toml"))


def test_the_examples_are_found() -> None:
    assert len(SCENES) >= 7, SCENES


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_example_scene_runs(path: Path) -> None:
    sc = stochpore.Scene.load(path)
    plan = sc.plan(paths=8)
    assert plan["variant"], plan
    res = stochpore.run(sc, paths=8, threads=1, progress=False)
    m = res.moments
    filled = m.filter(pl.col("n") > 0)
    assert set(filled["variable"]) == set(m["variable"]), path.name
    means = filled["mean"].to_list()
    assert all(math.isfinite(x) for x in means), (path.name, means)
