"""Checkpoints: resuming an interrupted run and extending a finished one give
tables bitwise identical to one uninterrupted run; Ctrl-C leaves the last
checkpoint whole; foreign, corrupt or mismatched checkpoints are refused."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import polars as pl
import pytest
import stochpore
import stochpore.cli
from _scale import assert_bitwise, assert_same_result, small_scene


def run(sc: stochpore.Scene, **kw) -> stochpore.Result:
    return stochpore.run(sc, progress=False, **{"threads": 2, **kw})


def test_extending_a_finished_run_equals_one_run(tmp_path) -> None:
    sc = small_scene()
    ck = tmp_path / "run.ck"
    first = run(sc, paths=300, seed=6, checkpoint=ck, checkpoint_every=0.0, threads=1)
    assert_same_result(first, run(sc, paths=300, seed=6))
    info = stochpore.checkpoint.info(ck)
    assert info["paths"] == 300 and info["format_version"] == 2
    assert stochpore.checkpoint.matches(ck, sc, seed=6)
    assert not stochpore.checkpoint.matches(ck, sc, seed=7)
    # Twice more, with other chunk and thread counts than the reference.
    more = run(sc, paths=1000, seed=6, checkpoint=ck, resume=True, chunk=192)
    assert more.stop["paths"] == 1000
    assert_same_result(more, run(sc, paths=1000, seed=6, threads=1))
    assert stochpore.checkpoint.info(ck)["paths"] == 1000
    # Resuming a finished run with the same paths simulates nothing new.
    again = run(sc, paths=1000, seed=6, checkpoint=ck, resume=True)
    assert_same_result(again, more)


def test_a_target_run_resumes_to_the_same_stop(tmp_path) -> None:
    sc = small_scene(ensemble={"target_sem": {"relative": 2e-3, "variables": ["a"],
                                              "batch": 128}})
    ref = run(sc, paths=20_000, seed=4)
    ck = tmp_path / "t.ck"
    # Part of the way (a plain 256-path run of the same scene), then the target run.
    run(sc, paths=256, seed=4, checkpoint=ck)
    res = run(sc, paths=20_000, seed=4, checkpoint=ck, resume=True)
    assert res.stop == ref.stop
    assert_same_result(res, ref)
    assert_bitwise(res.target, ref.target)


@pytest.mark.slow
def test_ctrl_c_keeps_the_last_checkpoint_and_resume_completes_it(tmp_path) -> None:
    sc = small_scene(output={"t_end": 1.5e-9, "histogram_bins": 8, "sample_paths": 3})
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(sc.to_toml())
    ck = tmp_path / "run.ck"
    total = 60_000
    code = (
        "import stochpore\n"
        f"stochpore.run({str(scene_file)!r}, paths={total}, seed=2, threads=1, "
        f"progress=False, checkpoint={str(ck)!r}, checkpoint_every=0.0)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not ck.exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        # The first save comes after one wave (~1000 paths of 60000): interrupt soon
        # after it, long before the run could end even on a fast machine.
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
    assert 0 < held < total and held % 64 == 0
    # No half-written temporary file is left beside it.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.ck", "s.toml"]
    resumed = run(sc, paths=total, seed=2, checkpoint=ck, resume=True)
    assert resumed.stop["paths"] == total
    assert_same_result(resumed, run(sc, paths=total, seed=2))


def test_a_flow_run_checkpointed_and_resumed_equals_one_run(tmp_path) -> None:
    # j2-creep at 192 paths (3 leaves), resumed to 384: the same tables, work
    # windows included, as one 384-path run, bitwise.
    ck = tmp_path / "flow.ck"
    first = run("j2-creep", paths=192, seed=4, checkpoint=ck)
    assert first.stop["paths"] == 192
    resumed = run("j2-creep", paths=384, seed=4, checkpoint=ck, resume=True)
    one = run("j2-creep", paths=384, seed=4)
    assert_same_result(resumed, one)
    assert_bitwise(resumed.work, one.work)
    assert one.work.height > 0
    assert not resumed.moments["mean"].equals(first.moments["mean"])


def test_mismatched_checkpoints_are_refused(tmp_path) -> None:
    sc = small_scene()
    ck = tmp_path / "run.ck"
    run(sc, paths=512, seed=1, checkpoint=ck)
    with pytest.raises(stochpore.SceneError, match="another scene"):
        run(sc, paths=1024, seed=2, checkpoint=ck, resume=True)
    with pytest.raises(stochpore.SceneError, match="another scene"):
        run(sc.replace(loading={"P": 2e9}), paths=1024, seed=1, checkpoint=ck, resume=True)
    with pytest.raises(stochpore.SceneError, match="already holds 512 paths"):
        run(sc, paths=256, seed=1, checkpoint=ck, resume=True)
    with pytest.raises(FileNotFoundError):
        run(sc, paths=1024, seed=1, checkpoint=tmp_path / "none.ck", resume=True)
    with pytest.raises(FileNotFoundError, match="no directory"):
        run(sc, paths=64, checkpoint=tmp_path / "missing" / "run.ck")
    flow_ck = tmp_path / "flow.ck"
    run("j2-creep", paths=192, checkpoint=flow_ck)
    with pytest.raises(stochpore.SceneError, match="another scene"):
        run(sc, paths=1024, seed=1, checkpoint=flow_ck, resume=True)
    with pytest.raises(stochpore.SceneError, match="resume = True"):
        run(sc, paths=1024, resume=True)
    with pytest.raises(stochpore.SceneError, match="checkpoint_every = -1"):
        run(sc, paths=64, checkpoint=ck, checkpoint_every=-1.0)
    bad = tmp_path / "bad.ck"
    bad.write_bytes(ck.read_bytes()[:100])
    with pytest.raises(stochpore.SceneError, match=r"corrupt \(truncated or extended"):
        run(sc, paths=1024, seed=1, checkpoint=bad, resume=True)
    # A run under one leaf had a smaller pilot: it cannot be extended exactly.
    tiny = tmp_path / "tiny.ck"
    run(sc, paths=40, seed=1, checkpoint=tiny)
    with pytest.raises(stochpore.SceneError, match="under one leaf"):
        run(sc, paths=100, seed=1, checkpoint=tiny, resume=True)


def test_cli_checkpoint_and_resume(tmp_path, capfd) -> None:
    sc = small_scene()
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(sc.to_toml())
    ck = tmp_path / "cli.ck"
    cli = stochpore.cli.main
    base = ["run", str(scene_file), "-q", "--checkpoint", str(ck)]
    assert cli([*base, "--seed", "3", "--paths", "256", "--checkpoint-every", "0"]) == 0
    out = tmp_path / "r.csv"
    assert cli([*base, "--seed", "3", "--paths", "640", "--resume", "--out", str(out)]) == 0
    ref = run(sc, paths=640, seed=3)
    got = pl.read_csv(out)
    # CSV holds each f64 in its shortest round-trip form: equal means bitwise.
    assert got["mean"].to_list() == ref.moments["mean"].to_list()
    assert got["n"].to_list() == ref.moments["n"].to_list()
    capfd.readouterr()
    assert cli(["run", str(scene_file), "--resume"]) == 2
    assert "--checkpoint" in capfd.readouterr().err
    assert cli([*base, "--paths", "64", "--resume", "--seed", "9"]) == 2
    assert "another scene" in capfd.readouterr().err
