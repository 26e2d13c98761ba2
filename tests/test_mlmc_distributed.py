"""MLMC on a LocalCluster of 2 worker processes and with checkpoints: the tables equal
a local MLMC run's bit for bit; a run interrupted (Ctrl-C) after some rounds and
resumed equals one uninterrupted run; a checkpoint of another scene is refused by
name."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
import stochpore
from _scale import assert_bitwise
from stochpore import _native

TABLES = ("moments", "events", "levels", "mlmc")


def mlmc_iso(rmse: float = 1e-2) -> stochpore.Scene:
    """iso-bench to 1 ns, MLMC on the mean of a at 0.6 and 1 ns from 25 ps."""
    return stochpore.Scene.builtin("iso-bench").replace(
        output={"t_end": 1e-9, "times": 6},
        ensemble={"estimator": "mlmc", "rmse": rmse, "mlmc_target": ["a"],
                  "mlmc_times": [0.6e-9, 1e-9], "level0_dt": 2.5e-11})


def local(sc: stochpore.Scene, **kw) -> stochpore.Result:
    return stochpore.run(sc, progress=False, threads=2, **kw)


def assert_same_mlmc(a: stochpore.Result, b: stochpore.Result) -> None:
    for t in TABLES:
        assert_bitwise(getattr(a, t), getattr(b, t))


def test_dask_rounds_equal_the_local_run(request) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=":0") as cluster:
        with distributed.Client(cluster) as client:
            sc = mlmc_iso()
            dist = stochpore.distributed.run(sc, client, seed=3)
    ref = local(sc, seed=3)
    assert dist.plan["rounds"] >= 3 and dist.plan["tasks"] > dist.plan["rounds"]
    assert_same_mlmc(dist, ref)
    assert dist.levels["level"].max() >= 3
    # Not merely equal to some run: another seed differs.
    assert not local(sc, seed=4).moments["mean"].equals(dist.moments["mean"])


def test_rounds_by_hand_in_any_task_order_equal_the_local_run() -> None:
    # What the Dask driver does, without Dask: batches computed last first.
    sc = mlmc_iso()
    state = _native.mlmc_start(sc._native, seed=5)
    raw = None
    while raw is None:
        batches = _native.mlmc_batches(sc._native, state, 6, seed=5)
        out = [_native.mlmc_blocks(sc._native, state, lv, f, c, seed=5)
               for lv, f, c in reversed(batches)]
        state, raw = _native.mlmc_advance(sc._native, state, out[::-1], seed=5)
    assert_same_mlmc(stochpore.Result(raw, scene="iso"), local(sc, seed=5))
    # Results out of path order, or of another scene, are refused.
    state = _native.mlmc_start(sc._native, seed=5)
    batches = _native.mlmc_batches(sc._native, state, 6, seed=5)
    assert len(batches) >= 2
    out = [_native.mlmc_blocks(sc._native, state, lv, f, c, seed=5) for lv, f, c in batches]
    with pytest.raises(stochpore.SceneError, match="mlmc batch"):
        _native.mlmc_advance(sc._native, state, out[::-1], seed=5)
    other = mlmc_iso(2e-2)._native
    with pytest.raises(stochpore.SceneError, match="another scene"):
        _native.mlmc_advance(other, state, out, seed=5)


def test_checkpoint_resume_and_another_scene(tmp_path) -> None:
    sc = mlmc_iso()
    ck = tmp_path / "ml.ck"
    one = local(sc, seed=7)
    done = local(sc, seed=7, checkpoint=ck, checkpoint_every=0.0)
    assert_same_mlmc(done, one)
    info = stochpore.checkpoint.info(ck)
    assert info["paths"] == one.diagnostics["mlmc"]["samples"]
    assert stochpore.checkpoint.matches(ck, sc, seed=7)
    # Resuming a finished run gives its tables again.
    assert_same_mlmc(local(sc, seed=7, checkpoint=ck, resume=True), one)
    # Another target (or seed) is another scene: refused, naming the checkpoint.
    with pytest.raises(stochpore.SceneError, match="another scene"):
        local(mlmc_iso(2e-2), seed=7, checkpoint=ck, resume=True)
    with pytest.raises(stochpore.SceneError, match="another scene"):
        local(sc, seed=8, checkpoint=ck, resume=True)


def test_ctrl_c_after_some_rounds_then_resume_equals_one_run(tmp_path) -> None:
    sc = mlmc_iso(1.5e-3)
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(sc.to_toml())
    ck = tmp_path / "ml.ck"
    code = (
        "import stochpore\n"
        f"stochpore.run({str(scene_file)!r}, seed=2, threads=1, progress=False, "
        f"checkpoint={str(ck)!r}, checkpoint_every=0.0)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not ck.exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        # The first save follows the pilot round (~1/20 of the run's samples).
        time.sleep(0.05)
        assert proc.poll() is None, "the run ended before the interrupt"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert "KeyboardInterrupt" in err
    held = stochpore.checkpoint.info(ck)["paths"]
    one = local(sc, seed=2)
    assert 0 < held < one.diagnostics["mlmc"]["samples"]
    assert_same_mlmc(local(sc, seed=2, checkpoint=ck, resume=True), one)
