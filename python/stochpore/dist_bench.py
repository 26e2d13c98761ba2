"""Distributed overhead: the same ensemble locally (threads = workers) and on a
Dask LocalCluster (workers processes x 1 thread), timed after a warm-up, with the
tables checked bitwise equal.

    python -m stochpore.dist_bench                       # iso-bench, 2 workers
    python -m stochpore.dist_bench --paths 2048 20000 --workers 2 --repeat 3

Prints, per path count: best wall time (s) of the local run and of the
distributed run (client already connected; pilot, task submission, transfer of
the accumulator bytes and the merge included), their ratio, the tasks and the
mean overhead per task (ms) = (distributed - local) / tasks, and the size of one
task's accumulators (kB). The cluster's start-up time is printed once.
"""

from __future__ import annotations

import argparse
import time

from . import _args, _native
from ._run import run
from ._scene import as_scene


def _best(fn, repeat: int) -> float:
    """Best of `repeat` timed calls fn(seed), each with a fresh seed: Dask keys
    ranges by their content, so a repeated seed could be served from its memory."""
    times = []
    for i in range(repeat):
        t = time.perf_counter()
        fn(1000 + i)
        times.append(time.perf_counter() - t)
    return min(times)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="iso-bench")
    ap.add_argument("--paths", type=_args.cli_count, nargs="+", default=[2048, 20_000])
    ap.add_argument("--workers", type=_args.cli_count, default=2)
    ap.add_argument("--chunk", type=_args.cli_count, default=None, help="paths per task")
    ap.add_argument("--repeat", type=_args.cli_count, default=3)
    args = ap.parse_args(argv)

    from distributed import Client, LocalCluster

    from . import distributed as dist

    scene = as_scene(args.scene)
    t0 = time.perf_counter()
    with LocalCluster(n_workers=args.workers, processes=True, threads_per_worker=1,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        print(f"cluster start: {time.perf_counter() - t0:.2f} s "
              f"({args.workers} worker processes x 1 thread)")
        steps = scene.plan()["steps"]
        print(f"{'paths':>8} {'steps':>6} {'local s':>9} {'dask s':>9} {'ratio':>6} "
              f"{'tasks':>6} {'ms/task':>8} {'kB/task':>8}")
        for n in args.paths:
            local = run(scene, paths=n, threads=args.workers, progress=False)
            remote = dist.run(scene, client, paths=n, chunk=args.chunk)  # warm-up
            if not remote.moments.equals(local.moments):
                raise SystemExit(f"paths = {n}: distributed moments differ from local")
            tasks = remote.plan["tasks"]
            size = remote.plan["task_paths"]
            native = scene._native
            setup = _native.pilot(native, paths=n)
            one = _native.run_range(native, setup, 0, min(size, n), paths=n)
            t_local = _best(lambda s, n=n: run(scene, paths=n, seed=s, threads=args.workers,
                                               progress=False), args.repeat)
            t_dist = _best(lambda s, n=n: dist.run(scene, client, paths=n, seed=s,
                                                   chunk=args.chunk), args.repeat)
            print(f"{n:>8} {steps:>6} {t_local:>9.3f} {t_dist:>9.3f} "
                  f"{t_dist / t_local:>6.2f} {tasks:>6} "
                  f"{1e3 * (t_dist - t_local) / tasks:>8.1f} {len(one) / 1e3:>8.1f}")


if __name__ == "__main__":
    main()
