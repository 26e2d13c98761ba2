"""Helpers of the scale-out tests (distributed, sweeps, targets, checkpoints)."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import polars as pl
import stochpore

BASE = stochpore.Scene.builtin("iso-bench").to_dict()


def small_scene(**sections: dict[str, Any]) -> stochpore.Scene:
    """iso-bench cut to 0.3 ns and 4 output times (a few ms per 100 paths), with
    histograms, sampled paths and quantiles on, so every table has content."""
    d = copy.deepcopy(BASE)
    d["output"].update(t_end=3e-10, times=4, histogram_bins=12, sample_paths=5)
    for name, keys in sections.items():
        d[name] = {**d.get(name, {}), **keys}
    return stochpore.Scene.from_dict(d)


def assert_bitwise(a: pl.DataFrame, b: pl.DataFrame) -> None:
    """Same columns, dtypes and values bit for bit (NaN payloads included)."""
    assert a.columns == b.columns
    assert a.dtypes == b.dtypes
    assert a.height == b.height
    for name in a.columns:
        x, y = a[name].to_numpy(), b[name].to_numpy()
        if x.dtype == np.float64:
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), name
        else:
            assert (x == y).all(), name


def assert_same_result(a: stochpore.Result, b: stochpore.Result) -> None:
    for table in ("moments", "events", "histograms", "paths"):
        assert_bitwise(getattr(a, table), getattr(b, table))
