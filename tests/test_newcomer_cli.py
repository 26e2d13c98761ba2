"""The command line for a newcomer (issue 15): flags and scene errors in the project's
words, `run --help` that explains SCENE, --paths and --seed, a summary with units and
context, `check` that explains the collapse-radius limit, an aligned materials table,
an optional [solver], and a corrupt checkpoint refused with exit 2."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import stochpore

PANIC = ("panicked", "RUST_BACKTRACE")
CLAP_WORDS = ("use '-- -5'", "invalid digit", "is not in 1..", "tip:", "For more information")


def exe() -> str:
    here = Path(sys.executable).with_name("stochpore")
    if here.is_file() and os.access(here, os.X_OK):
        return str(here)
    found = shutil.which("stochpore")
    assert found is not None, "the stochpore console command is not installed"
    return found


def sh(*args: object, code: int = 0) -> subprocess.CompletedProcess[str]:
    r = subprocess.run([exe(), *map(str, args)], capture_output=True, text=True, timeout=120,
                       stdin=subprocess.DEVNULL)
    for p in PANIC:
        assert p not in r.stderr, r.stderr
    assert r.returncode == code, (r.returncode, r.stdout, r.stderr)
    return r


@pytest.mark.parametrize(("args", "start"), [
    (["--threads", "0"], "stochpore: error: --threads = '0': must be a number of threads >= 1"),
    (["--paths", "-5"], "stochpore: error: --paths = '-5': must be a number of paths >= 1, not"),
    (["--paths", "1.5"], "stochpore: error: --paths = '1.5': must be a number of paths (a whole"),
    (["--paths", "abc"], "stochpore: error: --paths = 'abc': must be a number of paths (a whole"),
    (["--seed", "-1"], "stochpore: error: --seed = '-1': must be a seed >= 0"),
    (["--chunk", "x"], "stochpore: error: --chunk = 'x': must be a number of paths per work"),
])
def test_bad_flags_say_flag_value_and_what_is_allowed(args: list[str], start: str) -> None:
    err = sh("run", "iso-bench", *args, "--quiet", code=2).stderr
    assert err.startswith(start), err
    assert "(see `stochpore run --help`)" in err
    for w in CLAP_WORDS:
        assert w not in err, err


def test_zero_paths_names_the_scene_key() -> None:
    err = sh("run", "iso-bench", "--paths", "0", "--quiet", code=2).stderr
    assert err.startswith("stochpore: error: ensemble.paths = 0: must be between 1 and"), err


def test_integral_float_counts_are_accepted() -> None:
    out = sh("check", "iso-bench", "--paths", "1e5", "--json").stdout
    assert '"paths": 100000' in out


def test_run_help_describes_scene_paths_and_seed() -> None:
    out = sh("run", "--help").stdout
    assert re.search(r"<SCENE>\s+The scene: a TOML file, or a built-in name", out), out
    assert re.search(r"--paths <N>\s+Paths to simulate.*\[default: the scene's ensemble.paths, "
                     r"1000 if it gives none\]", out), out
    assert re.search(r"--seed <N>\s+Seed of the noise.*\[default: the scene's ensemble.seed, "
                     r"1 if it gives none\]", out), out


def test_summary_names_the_context_and_units() -> None:
    out = sh("run", "iso-bench", "--paths", 128, "--threads", 1).stdout
    lines = out.splitlines()
    assert lines[0] == ("scene iso-bench: isothermal-stochastic, solver euler, dt 1 ps, "
                        "seed 1, 128 paths"), lines[0]
    assert any(ln.startswith("a ") and ln.endswith("(in m: pore radius)") for ln in lines)
    assert any(ln.startswith("v ") and ln.endswith("(in m/s: pore wall velocity)")
               for ln in lines)
    assert any(ln.startswith("alpha ") and "(dimensionless: distension)" in ln for ln in lines)
    assert "t = 0.3 ns" in out and "t = 1.5 ns" in out


def test_check_explains_the_collapse_radius_limit(tmp_path: Path) -> None:
    fixed = tmp_path / "hot-fixed.toml"
    fixed.write_text(stochpore.Scene.builtin("hmx-hotspot").to_toml()
                     .replace("adaptive = true\n", ""))
    for name in ("iso-bench", fixed):
        out = sh("check", name).stdout
        note = next(ln for ln in out.splitlines() if ln.startswith("note"))
        assert "binds only below a = " in note and "near the collapse radius" in note, note
        assert "expected" in note and "adaptive = true" in note and "implicit" in note, note
        assert not any(ln.startswith("warning:") for ln in out.splitlines()), out
    # The shipped hot-spot scene steps adaptively: neither a note nor a warning.
    out = sh("check", "hmx-hotspot").stdout
    assert not any(ln.startswith(("warning:", "note")) for ln in out.splitlines()), out


def test_materials_table_is_aligned() -> None:
    lines = sh("materials").stdout.splitlines()
    head, rows = lines[0], [ln for ln in lines[1:] if not ln.startswith("units")]
    assert head.split("  ")[0].strip() == "name" and "rho (kg/m^3)" in head
    # Each numeric column ends at the same place in every row.
    for col in ("rho (kg/m^3)", "Y1 (Pa)", "B (K)"):
        end = head.index(col) + len(col)
        for r in rows:
            assert r[end - 1] != " " and r[end] == " ", (col, r)
    names = {r.split()[0] for r in rows}
    assert names == {m["name"] for m in stochpore.materials()}


def test_scene_file_errors(tmp_path: Path) -> None:
    text = stochpore.Scene.builtin("iso-bench").to_toml()
    no_mat = re.sub(r"\[material\]\n(?:[^\[]*\n)", "", text, count=1)
    f = tmp_path / "scene.toml"
    f.write_text(no_mat)
    err = sh("check", f, code=2).stderr
    assert err.strip() == (f'stochpore: error: {f}: missing section [material] '
                           f'(give name = "HMX" or rho, Y, eta)'), err
    assert "line 1" not in err and "^" not in err
    f.write_text(text.replace('method = "euler"', 'method = "rk4"'))
    err = sh("check", f, code=2).stderr
    assert f'{f}: solver.method = "rk4": must be one of "euler", "heun"' in err, err


def test_a_scene_without_solver_runs(tmp_path: Path) -> None:
    text = stochpore.Scene.builtin("hmx-hotspot").to_toml()
    f = tmp_path / "hot.toml"
    f.write_text(re.sub(r"\[solver\]\n(?:[^\[]*\n)", "", text, count=1))
    out = sh("check", f).stdout
    assert re.search(r"^dt chosen\s+solver.dt not given: dt = ", out, re.M), out
    assert "thermal: adaptive steps (heun, rtol 0.001)" in out
    out = sh("run", f, "--paths", 8, "--threads", 1).stdout
    assert "solver heun (adaptive), dt 100 ps (chosen by the plan)" in out.splitlines()[0]


def test_corrupt_checkpoint_exit_2(tmp_path: Path) -> None:
    ck = tmp_path / "run.ck"
    sh("run", "iso-bench", "--paths", 128, "--threads", 1, "--quiet", "--checkpoint", ck)
    b = bytearray(ck.read_bytes())
    b[len(b) // 2] ^= 0x04
    ck.write_bytes(bytes(b))
    err = sh("run", "iso-bench", "--paths", 256, "--threads", 1, "--quiet", "--checkpoint", ck,
             "--resume", code=2).stderr
    assert f"checkpoint {ck} = <{len(b)} bytes>: corrupt (checksum mismatch)" in err, err
    with pytest.raises(stochpore.SceneError, match=r"corrupt \(checksum mismatch\)"):
        stochpore.checkpoint.info(ck)
