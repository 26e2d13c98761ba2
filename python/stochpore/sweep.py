"""Parameter sweeps: one scene run over the cartesian product of parameter values,
gathered into one tidy polars table whose first columns are the parameters.

    stochpore.sweep("iso-bench", {"loading.P": [1e9, 2e9], "geometry.a0": [1e-6, 2e-6]},
                    paths=2000)

Keys are dotted paths into the scene dict (:meth:`Scene.to_dict`), e.g. ``loading.P``,
``noise.sigma0``, ``output.collapse``. A bad key or value raises
:class:`stochpore.SceneError` naming both, before anything runs. The points are
expanded by the engine (``stochpore_core::sweep``), as ``stochpore sweep --set`` is.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import polars as pl

from . import _args, _native
from ._result import Result
from ._run import run
from ._scene import Scene, as_scene
from .errors import SceneError

if TYPE_CHECKING:
    from distributed import Client

TABLES = ("moments", "events", "histograms", "target")


def _values(values: Any) -> list[Any]:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        values = [values]
    return [v.item() if hasattr(v, "item") else v for v in values]


def scenes(scene: Scene | str | os.PathLike[str],
           params: Mapping[str, Any] | Sequence[tuple[str, Any]]
           ) -> list[tuple[dict[str, Any], Scene]]:
    """The sweep points in order (the last key varies fastest): (parameter values,
    validated scene) each. ``params`` maps keys to values (or lists (key, values)
    pairs, where a repeated key is refused). Errors name the key and value."""
    items = list(params.items()) if isinstance(params, Mapping) else list(params)
    if not items:
        raise SceneError(f"sweep parameters: need a non-empty dict of key -> values, got "
                         f"{params!r}")
    axes = [(str(k), _values(v)) for k, v in items]
    base = as_scene(scene)
    out = []
    for picks, d in _native.sweep_points(base._native, axes):
        point = {k: values[i] for (k, values), i in zip(axes, picks, strict=True)}
        try:
            sc = Scene.from_dict(d)
        except SceneError as e:
            desc = ", ".join(f"{k} = {v!r}" for k, v in point.items())
            raise SceneError(f"sweep point {desc}: {e}") from e
        out.append((point, sc))
    return out


def sweep(
    scene: Scene | str | os.PathLike[str],
    params: Mapping[str, Any] | Sequence[tuple[str, Any]],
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


__all__ = ["sweep", "scenes"]
