"""Ensembles on a Dask cluster, bitwise identical to a local :func:`stochpore.run`.

Each Dask task runs one range of paths [first, first + count) in the Rust engine
(``first`` a multiple of the 64-path leaf) and returns its mergeable accumulators
as bytes in a versioned binary format. The driver merges them in path order, leaf
by leaf, exactly as the local runner does, so the moment, event, histogram and
path tables equal a local run's with the same seed bit for bit, whatever the
number of workers, the task size, or which worker ran (or re-ran) a task.

Multilevel Monte Carlo scenes (``[ensemble] estimator = "mlmc"``) run in rounds: the
adaptive driver stays here (it decides the levels and samples), and each round's level
batches (level l, paths [i0, i1), whole blocks) are Dask tasks. A batch depends only on
(seed, level, path); the driver adds the batches' block sums in path order, so the
tables equal a local MLMC run's bit for bit as well.

Needs the optional extra: ``pip install .[distributed]`` (Dask distributed).

    from dask.distributed import Client
    client = Client("tcp://10.0.0.5:8786")          # a running dask scheduler
    res = stochpore.distributed.run("iso-bench", client, paths=100_000, seed=1)
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from . import _args, _native
from ._result import Result
from ._scene import Scene, as_scene, fit_samples
from .errors import SceneError

if TYPE_CHECKING:
    from distributed import Client, Future

# Ranges start on multiples of the engine's merge leaf (stochpore_core::ensemble::LEAF).
LEAF: int = _native.LEAF
EXTRA_HINT = (
    "stochpore.distributed needs Dask's distributed scheduler: install the extra with "
    "`pip install .[distributed]` (or `pip install \"stochpore[distributed]\"`)"
)


def _require_dask() -> Any:
    try:
        import distributed
    except ImportError as e:
        raise ImportError(EXTRA_HINT) from e
    return distributed


def _task(toml: str, setup: bytes, first: int, count: int, paths: int | None,
          seed: int | None, threads: int) -> bytes:
    """Run on a worker: paths [first, first + count) as chunk-accumulator bytes."""
    scene = _native.NativeScene.from_toml(toml, "<dask task>")
    return _native.run_range(scene, setup, first, count, paths=paths, seed=seed,
                             threads=threads)


def _mlmc_task(toml: str, state: bytes, level: int, first: int, count: int,
               seed: int | None, threads: int) -> bytes:
    """Run on a worker: one MLMC batch's block sums as bytes."""
    scene = _native.NativeScene.from_toml(toml, "<dask task>")
    return _native.mlmc_blocks(scene, state, level, first, count, seed=seed, threads=threads)


def _ranges(start: int, end: int, size: int) -> list[tuple[int, int]]:
    return [(f, min(size, end - f)) for f in range(start, end, size)]


def _leaf_multiple(name: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SceneError(f"{name} = {value!r}: must be a positive whole number of paths")
    return -(-value // LEAF) * LEAF


class _Distributed:
    """What every distributed run holds: the scene, the client and the settings
    that each native call on a worker is given."""

    def __init__(self, scene: Scene, client: Client, seed: int | None, threads: int,
                 retries: int) -> None:
        self.scene = scene
        self.native: _native.NativeScene = scene._native
        self.client = client
        self.seed = seed
        self.threads = threads
        self.retries = retries
        self.note: str | None = None


class Job(_Distributed):
    """A distributed run in flight: its futures, in path order, and the merge.

    Build one with :func:`submit`; :meth:`result` waits and merges. Lost workers
    and their results are recomputed by Dask; the merge order does not change."""

    def __init__(self, scene: Scene, client: Client, paths: int | None, seed: int | None,
                 chunk: int | None, threads: int, retries: int) -> None:
        super().__init__(scene, client, seed, threads, retries)
        plan = scene.plan(paths=paths, seed=seed)
        # What every native call is given, as a local run would be...
        self.requested = paths
        # ...and the paths that plan simulates: 1 for a noise-free scene, else the
        # (cap of) paths.
        self.paths: int = int(plan["paths"])
        d = scene.to_dict()
        self.target = d.get("ensemble", {}).get("target_sem")
        self.batch = int(self.target["batch"]) if self.target else self.paths
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        if chunk is None:
            # About four tasks per worker and batch: enough to balance, few enough
            # that the per-task overhead (scene parse, pilot ship, bytes back) stays small.
            chunk = max(LEAF, -(-min(self.batch, self.paths) // (4 * workers)))
        self.chunk = _leaf_multiple("chunk", chunk)
        self.toml = scene.to_toml()
        # The pilot (first leaf) fixes quantile references and histogram ranges:
        # computed once here and shipped with every task (a few kB).
        self.setup: bytes = _native.pilot(self.native, paths=paths, seed=seed)
        self.futures: list[Future] = []
        self.ranges: list[tuple[int, int]] = []
        self.submitted = 0
        self._chunks: list[bytes] = []
        self._submit_until(self._batch_end(0))
        if self.target is not None:
            # One batch ahead, so that workers keep busy while the driver merges
            # and checks; a batch past the stop is cancelled, never merged.
            self._submit_until(self._batch_end(self.submitted))

    def _batch_end(self, start: int) -> int:
        if self.target is None:
            return self.paths
        return min((start // self.batch + 1) * self.batch, self.paths)

    def _submit_until(self, end: int) -> None:
        from dask.base import tokenize

        for first, count in _ranges(self.submitted, end, self.chunk):
            # A deterministic key: the same range of the same run is the same result.
            key = "stochpore-range-" + tokenize(self.toml, self.setup, first, count,
                                               self.requested, self.seed)
            self.futures.append(self.client.submit(
                _task, self.toml, self.setup, first, count, self.requested, self.seed,
                self.threads, key=key, retries=self.retries))
            self.ranges.append((first, count))
        self.submitted = max(self.submitted, end)

    def _merge(self) -> dict[str, Any]:
        # Against the whole plan; with a target the chunks may end at an earlier check.
        return _native.merge(self.native, self.setup, self._chunks,
                             paths=self.requested, seed=self.seed)

    def result(self) -> Result:
        """Wait for every range and merge in path order. With
        ``[ensemble.target_sem]``, batches are submitted one after another and the
        target is checked after each, at the same path counts as a local run."""
        done = 0
        while True:
            end = self._batch_end(done)
            batch = [f for f, (first, _) in zip(self.futures, self.ranges, strict=True)
                     if done <= first < end]
            self._chunks.extend(self.client.gather(batch))
            done = end
            raw = self._merge()
            if self.target is None or raw["stop"]["target_met"] or done >= self.paths:
                break
            self._submit_until(self._batch_end(self.submitted))
        extra = [f for f, (first, _) in zip(self.futures, self.ranges, strict=True)
                 if first >= done]
        if extra:
            self.client.cancel(extra)
        # Report the plan as a local run would: with the requested cap of paths.
        raw["plan"] = self.scene.plan(paths=self.requested, seed=self.seed)
        raw["plan"]["tasks"] = len(self._chunks)
        raw["plan"]["task_paths"] = self.chunk
        if self.note:
            raw["plan"].setdefault("notes", []).append(self.note)
        return Result(raw, scene=self.scene.name)


class MlmcJob(_Distributed):
    """A distributed MLMC run: the driver here, each round's level batches on Dask.

    Build one with :func:`submit`; :meth:`result` runs the rounds. Each round is
    split into about ``tasks_per_worker`` tasks per worker by model path-steps (a
    task is whole blocks of one level); lost workers' tasks are recomputed by Dask."""

    def __init__(self, scene: Scene, client: Client, seed: int | None, threads: int,
                 retries: int, tasks_per_worker: int = 4) -> None:
        super().__init__(scene, client, seed, threads, retries)
        self.tasks_per_worker = tasks_per_worker
        self.toml = scene.to_toml()
        self.rounds = 0
        self.tasks = 0
        # The pilot shift (level 0's first leaf) is computed here, once.
        self.state: bytes = _native.mlmc_start(self.native, seed=seed)

    def result(self) -> Result:
        """Run rounds until the RMSE target holds (or the levels_max error)."""
        from dask.base import tokenize

        while True:
            workers = max(1, len(self.client.scheduler_info().get("workers", {})))
            batches = _native.mlmc_batches(self.native, self.state,
                                           self.tasks_per_worker * workers, seed=self.seed)
            futures = []
            for level, first, count in batches:
                key = "stochpore-mlmc-" + tokenize(self.toml, self.state, level, first,
                                                  count, self.seed)
                futures.append(self.client.submit(
                    _mlmc_task, self.toml, self.state, level, first, count, self.seed,
                    self.threads, key=key, retries=self.retries))
            results = self.client.gather(futures)
            self.tasks += len(futures)
            self.rounds += 1
            self.state, raw = _native.mlmc_advance(self.native, self.state, results,
                                                   seed=self.seed)
            if raw is not None:
                break
        raw["plan"] = self.scene.plan(seed=self.seed)
        raw["plan"]["tasks"] = self.tasks
        raw["plan"]["rounds"] = self.rounds
        if self.note:
            raw["plan"].setdefault("notes", []).append(self.note)
        return Result(raw, scene=self.scene.name)


def _is_mlmc(scene: Scene) -> bool:
    return scene.to_dict().get("ensemble", {}).get("estimator") == "mlmc"


def _client(client: Client | str) -> tuple[Client, bool]:
    distributed = _require_dask()
    if isinstance(client, str):
        return distributed.Client(client), True
    if not isinstance(client, distributed.Client):
        raise TypeError(
            f"client must be a dask.distributed.Client or a scheduler address such as "
            f"'tcp://10.0.0.5:8786', got {type(client).__name__}"
        )
    return client, False


def submit(
    scene: Scene | str | os.PathLike[str],
    client: Client,
    paths: int | None = None,
    seed: int | None = None,
    chunk: int | None = None,
    threads: int = 1,
    retries: int = 2,
) -> Job | MlmcJob:
    """Start a distributed run without waiting; see :func:`run`."""
    paths, seed = _args.paths(paths), _args.seed(seed)
    threads = _args.count("threads", threads)
    retries = _args.count("retries", retries, minimum=0)
    if chunk is not None:
        chunk = _args.count("chunk", chunk, default="about four tasks per worker")
    _require_dask()
    c, _ = _client(client)
    sc, note = fit_samples(as_scene(scene), paths)
    job: Job | MlmcJob
    if _is_mlmc(sc):
        job = MlmcJob(sc, c, seed, threads, retries)
    else:
        job = Job(sc, c, paths, seed, chunk, threads, retries)
    job.note = note
    return job


def run(
    scene: Scene | str | os.PathLike[str],
    client: Client | str,
    paths: int | None = None,
    seed: int | None = None,
    chunk: int | None = None,
    threads: int = 1,
    retries: int = 2,
) -> Result:
    """Run an ensemble on a Dask cluster; the tables equal ``stochpore.run(scene,
    paths=paths, seed=seed)`` bit for bit.

    Parameters
    ----------
    scene : Scene, scene file path or built-in name.
    client : a ``dask.distributed.Client``, or a scheduler address such as
        ``"tcp://10.0.0.5:8786"`` (a client is opened and closed for the run).
    paths, seed : as in :func:`stochpore.run` (``[ensemble.target_sem]`` is honoured:
        batches run until the target holds at a check or the cap is reached).
    chunk : paths per Dask task, rounded up to a multiple of LEAF (64; default: about four
        tasks per worker). MLMC scenes split each round into about four tasks per worker
        by model path-steps instead (their samples per level come from the target).
    threads : engine threads inside each task (1 suits one-thread workers).
    retries : Dask retries of a task that raised; a task whose worker died is
        rescheduled by the scheduler regardless.
    """
    c, owned = _client(client)
    try:
        return submit(scene, c, paths=paths, seed=seed, chunk=chunk, threads=threads,
                      retries=retries).result()
    finally:
        if owned:
            c.close()


__all__ = ["Job", "MlmcJob", "run", "submit", "EXTRA_HINT"]
