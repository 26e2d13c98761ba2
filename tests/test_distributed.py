"""stochpore.distributed on a LocalCluster of 2 worker processes: tables bitwise
equal to a local run, a worker killed mid-run, bad input, and no Dask."""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest
import stochpore
from _scale import assert_bitwise, assert_same_result, small_scene
from stochpore import _native

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=":0") as cluster:
        with distributed.Client(cluster) as c:
            yield c


def local(sc: stochpore.Scene, **kw) -> stochpore.Result:
    return stochpore.run(sc, progress=False, threads=2, **kw)


@pytest.mark.parametrize("chunk", [None, 64, 320])
def test_tables_are_bitwise_those_of_a_local_run(client, chunk) -> None:
    # 1000 paths: a partial last leaf (1000 = 15 x 64 + 40), so ranges end mid-leaf.
    sc = small_scene()
    dist = stochpore.distributed.run(sc, client, paths=1000, seed=11, chunk=chunk)
    assert dist.plan["tasks"] == (-(-1000 // chunk) if chunk else dist.plan["tasks"])
    assert dist.plan["tasks"] > 1
    assert_same_result(dist, local(sc, paths=1000, seed=11))
    # And not merely equal to some run: another seed differs.
    other = local(sc, paths=1000, seed=12)
    assert not dist.moments["mean"].equals(other.moments["mean"])


def test_collapsing_paths_drop_mode_and_a_scheduler_address(client) -> None:
    # A 2 GPa load collapses many paths (events, atoms in the quantiles), paths dropped.
    sc = small_scene(loading={"P": 4e9}, output={"collapsed": "drop", "t_end": 6e-10})
    addr = client.scheduler.address
    dist = stochpore.distributed.run(sc, addr, paths=700, seed=5, chunk=128)
    ref = local(sc, paths=700, seed=5)
    assert ref.events["count"].max() > 0
    assert_same_result(dist, ref)


def test_noise_free_scene_is_one_path(client) -> None:
    sc = small_scene().replace(noise={"kind": "none"})
    dist = stochpore.distributed.run(sc, client, paths=500)
    assert dist.moments["n"].max() == 1
    assert_same_result(dist, local(sc, paths=500))


def test_target_sem_stops_where_a_local_run_stops(client) -> None:
    sc = small_scene(ensemble={"target_sem": {"relative": 2e-3, "variables": ["a"],
                                              "batch": 128}})
    dist = stochpore.distributed.run(sc, client, paths=5000, seed=2, chunk=64)
    ref = local(sc, paths=5000, seed=2)
    assert ref.stop["target_met"] is True and ref.stop["paths"] < 5000
    assert dist.stop == ref.stop
    assert_same_result(dist, ref)
    assert_bitwise(dist.target, ref.target)


def test_flow_scenes_are_bitwise_a_local_run(client) -> None:
    # The flow rule on the same runner: work windows and the yield event too.
    for name, paths in (("j2-creep", 600), ("dp-triaxial", 200)):
        sc = stochpore.Scene.builtin(name)
        dist = stochpore.distributed.run(sc, client, paths=paths, seed=3, chunk=128)
        ref = local(sc, paths=paths, seed=3)
        assert dist.plan["tasks"] > 1
        assert_same_result(dist, ref)
        assert_bitwise(dist.work, ref.work)


def test_bad_task_size_threads_and_client(client) -> None:
    with pytest.raises(stochpore.SceneError, match="chunk = 0"):
        stochpore.distributed.run(small_scene(), client, paths=64, chunk=0)
    with pytest.raises(stochpore.SceneError, match="threads = 0"):
        stochpore.distributed.run(small_scene(), client, paths=64, threads=0)
    with pytest.raises(TypeError, match="tcp://10.0.0.5:8786"):
        stochpore.distributed.run(small_scene(), object(), paths=64)  # type: ignore[arg-type]


def test_merge_refuses_misordered_foreign_or_corrupt_bytes() -> None:
    sc = small_scene()._native
    setup = _native.pilot(sc, paths=256, seed=1)
    a = _native.run_range(sc, setup, 0, 128, paths=256, seed=1)
    b = _native.run_range(sc, setup, 128, 128, paths=256, seed=1)
    merged = _native.merge(sc, setup, [a, b], paths=256, seed=1)
    assert merged["stop"]["paths"] == 256
    with pytest.raises(stochpore.SceneError, match="path order"):
        _native.merge(sc, setup, [b, a], paths=256, seed=1)
    with pytest.raises(stochpore.SceneError, match="the run has 256 paths"):
        _native.merge(sc, setup, [a], paths=256, seed=1)
    with pytest.raises(stochpore.SceneError, match="corrupt or truncated"):
        _native.merge(sc, setup, [a[:-7], b], paths=256, seed=1)
    newer = a[:8] + (99).to_bytes(2, "little") + a[10:]
    with pytest.raises(stochpore.SceneError, match="format version 99"):
        _native.merge(sc, setup, [newer, b], paths=256, seed=1)
    with pytest.raises(stochpore.SceneError, match="bad magic"):
        _native.merge(sc, setup, [b"not an accumulator", b], paths=256, seed=1)
    # Accumulators of another seed carry another fingerprint.
    other = _native.pilot(sc, paths=256, seed=2)
    with pytest.raises(stochpore.SceneError, match="another scene"):
        _native.merge(sc, other, [a, b], paths=256, seed=1)
    with pytest.raises(stochpore.SceneError, match="multiple of the leaf size 64"):
        _native.run_range(sc, setup, 100, 28, paths=256, seed=1)


def test_without_dask_the_error_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ImportError, match=r"pip install \.\[distributed\]"):
        stochpore.distributed.run(small_scene(), "tcp://10.0.0.5:8786", paths=64)


@pytest.mark.slow
def test_a_worker_killed_mid_run_is_retried_and_the_table_is_unchanged() -> None:
    # 16 ranges of 2048 paths x 1500 steps (tens of ms each): the kill lands mid-run.
    sc = small_scene(output={"t_end": 1.5e-9})
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as c:
        job = stochpore.distributed.submit(sc, c, paths=32768, seed=9, chunk=2048)
        deadline = time.monotonic() + 60
        while not any(f.done() for f in job.futures):
            assert time.monotonic() < deadline
            time.sleep(0.02)
        busy = {w: keys for w, keys in c.processing().items() if keys}
        assert busy, "no task in flight when the worker was to be killed"
        victim = next(iter(busy))
        pid = c.run(os.getpid, workers=[victim])[victim]
        pending_at_kill = sum(not f.done() for f in job.futures)
        os.kill(pid, signal.SIGKILL)
        res = job.result()
        assert pending_at_kill > 0
        # The nanny started a fresh worker process in its place.
        assert pid not in c.run(os.getpid).values()
    assert_same_result(res, local(sc, paths=32768, seed=9))


def test_quasi_static_and_thermal_variants(client) -> None:
    # The path-model samplers (quasi-static SDE in a; thermal shells with profiles)
    # go through the same ranges and merge.
    qs = small_scene(material={"Y": 0.0}, physics={"inertia": False},
                     noise={"sigma0": 2e3}, loading={"P": 2e8})
    assert qs.plan()["variant"] == "quasi-static"
    assert_same_result(stochpore.distributed.run(qs, client, paths=300, seed=4, chunk=64),
                       local(qs, paths=300, seed=4))
    # Brownian increments from the bisection tree instead of the stream, and the
    # order-1.5 scheme.
    for solver in ({"brownian": "tree"}, {"method": "platen15"}):
        sc = small_scene(solver=solver)
        assert_same_result(stochpore.distributed.run(sc, client, paths=200, seed=6, chunk=64),
                           local(sc, paths=200, seed=6))
    th = stochpore.Scene.builtin("hmx-hotspot").replace(
        physics={"shells": 8}, output={"t_end": 2e-9, "times": 3})
    dist = stochpore.distributed.run(th, client, paths=130, seed=2, chunk=64)
    ref = local(th, paths=130, seed=2)
    assert_same_result(dist, ref)
    assert ref.profile_table.height > 0
    assert_bitwise(dist.profile_table, ref.profile_table)
