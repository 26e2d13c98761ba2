"""Parameter sweeps: one scene run over the cartesian product of parameter values,
gathered into one tidy polars table whose first columns are the parameters.

    stochpore.sweep("iso-bench", {"loading.P": [1e9, 2e9], "geometry.a0": [1e-6, 2e-6]},
                    paths=2000)

Keys are dotted paths into the scene dict (:meth:`Scene.to_dict`), e.g. ``loading.P``,
``noise.sigma0``, ``output.collapse``. A bad key or value raises
:class:`stochpore.SceneError` naming both, before anything runs.
"""

from __future__ import annotations

import copy
import itertools
import os
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import polars as pl

from . import _args
from ._result import Result
from ._run import as_scene, run
from ._scene import Scene
from .errors import SceneError

if TYPE_CHECKING:
    from distributed import Client

TABLES = ("moments", "events", "histograms", "target")


def _values(key: str, values: Any) -> list[Any]:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        values = [values]
    out = list(values)
    if not out:
        raise SceneError(f"sweep {key}: needs at least one value, got an empty list")
    return [v.item() if hasattr(v, "item") else v for v in out]


def set_key(d: dict[str, Any], key: str, value: Any) -> None:
    """Set dotted ``key`` of the scene dict ``d`` in place (missing tables are created)."""
    parts = key.split(".")
    if len(parts) < 2 or any(not p for p in parts):
        raise SceneError(
            f"sweep key {key!r}: must be a dotted scene key such as 'loading.P' or "
            f"'geometry.a0'"
        )
    node = d
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            where = ".".join(parts[: i + 1])
            raise SceneError(f"sweep key {key!r}: {where!r} is a value, not a table of the scene")
        node = nxt
    node[parts[-1]] = value


def scenes(scene: Scene | str | os.PathLike[str],
           params: Mapping[str, Any]) -> list[tuple[dict[str, Any], Scene]]:
    """The sweep points in order (the last key varies fastest): (parameter values,
    validated scene) each. Errors name the key and value."""
    if not isinstance(params, Mapping) or not params:
        raise SceneError(f"sweep parameters: need a non-empty dict of key -> values, got "
                         f"{params!r}")
    base = as_scene(scene).to_dict()
    axes = {str(k): _values(str(k), v) for k, v in params.items()}
    out = []
    for combo in itertools.product(*axes.values()):
        point = dict(zip(axes, combo, strict=True))
        d = copy.deepcopy(base)
        for k, v in point.items():
            set_key(d, k, v)
        try:
            sc = Scene.from_dict(d)
        except SceneError as e:
            desc = ", ".join(f"{k} = {v!r}" for k, v in point.items())
            raise SceneError(f"sweep point {desc}: {e}") from e
        out.append((point, sc))
    return out


def sweep(
    scene: Scene | str | os.PathLike[str],
    params: Mapping[str, Any],
    paths: int | None = None,
    seed: int | None = None,
    threads: int | None = None,
    client: Client | str | None = None,
    table: str = "moments",
    progress: bool = False,
) -> pl.DataFrame:
    """Run every combination of ``params`` (key -> list of values) and return one table.

    The result is ``table`` ("moments", "events", "histograms" or "target") of each
    run, with one leading column per parameter (named by its key) holding that run's
    value. With ``client`` (a Dask client or scheduler address) every point runs on
    the cluster, all points submitted at once; each point's rows equal a local run's
    bit for bit. Same seed for every point: common random numbers, so differences
    between points are not blurred by independent noise.
    """
    paths, seed, threads = _args.paths(paths), _args.seed(seed), _args.threads(threads)
    if table not in TABLES:
        raise ValueError(f"sweep table = {table!r}: choose one of {', '.join(TABLES)}")
    points = scenes(scene, params)
    results: list[Result]
    if client is None:
        results = [run(sc, paths=paths, seed=seed, threads=threads, progress=progress)
                   for _, sc in points]
    else:
        from . import distributed

        c, owned = distributed._client(client)
        try:
            jobs = [distributed.submit(sc, c, paths=paths, seed=seed) for _, sc in points]
            results = [j.result() for j in jobs]
        finally:
            if owned:
                c.close()
    frames: list[pl.DataFrame] = []
    keys = list(points[0][0])
    for (point, _), res in zip(points, results, strict=True):
        df: pl.DataFrame = getattr(res, table)
        if df.height:
            lead = pl.DataFrame({k: [point[k]] * df.height for k in keys}, strict=False)
            frames.append(pl.concat([lead, df], how="horizontal"))
    if not frames:
        return pl.DataFrame()
    return pl.concat(frames, how="vertical_relaxed")


__all__ = ["sweep", "scenes", "set_key"]
