"""Bad input, end to end: every malformed scene in tests/malformed is rejected by the
Python API (SceneError, a ValueError) and by the CLI (exit 2), with a message that
names the key and the bad value, and never with a panic.

Each file in tests/malformed is a small complete scene with one defect; its first
lines, ``# expect: <fragment>``, give text the error message must contain."""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import stochpore

MALFORMED = Path(__file__).parent / "malformed"
FILES = sorted(MALFORMED.glob("*.toml"))

# Corpus files whose message is known to fall short, with the reason (strict xfail).
KNOWN_BAD: dict[str, str] = {}

PANIC_MARKERS = ("panicked", "RUST_BACKTRACE", "stack backtrace")


def expectations(path: Path) -> list[str]:
    """The `# expect:` fragments at the top of a corpus file."""
    frags = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("# expect: "):
            break
        frags.append(line.removeprefix("# expect: "))
    return frags


def corpus_params() -> list:
    return [
        pytest.param(
            p,
            id=p.stem,
            marks=[pytest.mark.xfail(reason=KNOWN_BAD[p.stem], strict=True)]
            if p.stem in KNOWN_BAD
            else [],
        )
        for p in FILES
    ]


def cli_exe() -> str:
    """The `stochpore` console script of this interpreter (skipping a pyenv shim,
    which costs about 0.2 s per call), else whatever `stochpore` is on PATH."""
    here = Path(sys.executable).with_name("stochpore")
    if here.is_file() and os.access(here, os.X_OK):
        return str(here)
    found = shutil.which("stochpore")
    assert found is not None, "the stochpore console command is not installed"
    return found


def cli_env() -> dict[str, str]:
    # Without RUST_BACKTRACE a panic prints "run with `RUST_BACKTRACE=1`", which we catch.
    return {k: v for k, v in os.environ.items() if k != "RUST_BACKTRACE"}


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [cli_exe(), *args], capture_output=True, text=True, env=cli_env(), timeout=60
    )


def cli_many(*argvs: list[str]) -> list[tuple[int, str, str]]:
    """Run several CLI invocations concurrently; (returncode, stdout, stderr) each."""
    procs = [
        subprocess.Popen(
            [cli_exe(), *a],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=cli_env(),
        )
        for a in argvs
    ]
    out = []
    for p in procs:
        so, se = p.communicate(timeout=60)
        out.append((p.returncode, so, se))
    return out


def assert_no_panic(text: str) -> None:
    for marker in PANIC_MARKERS:
        assert marker not in text, f"panic output in:\n{text}"


def assert_fragments(message: str, frags: list[str]) -> None:
    for f in frags:
        assert f in message, f"expected {f!r} in the message:\n{message}"


# --- the corpus -------------------------------------------------------------------


def test_corpus_is_large_and_well_formed():
    assert len(FILES) >= 30
    for p in FILES:
        first = p.read_text(encoding="utf-8").splitlines()[0]
        assert first.startswith("# expect: "), p.name
        assert 1 <= len(expectations(p)) <= 2, p.name
    assert set(KNOWN_BAD) <= {p.stem for p in FILES}


@pytest.mark.parametrize("path", corpus_params())
def test_scene_load_raises_scene_error(path: Path):
    with pytest.raises(stochpore.SceneError) as info:
        stochpore.Scene.load(path)
    assert isinstance(info.value, ValueError)
    assert_no_panic(str(info.value))
    assert_fragments(str(info.value), expectations(path))


@pytest.mark.parametrize("path", corpus_params())
def test_run_raises_scene_error(path: Path):
    with pytest.raises(stochpore.SceneError) as info:
        stochpore.run(path, threads=1, progress=False)
    assert isinstance(info.value, ValueError)
    assert_fragments(str(info.value), expectations(path))
    # The same text for a str path as for a Path.
    with pytest.raises(stochpore.SceneError) as again:
        stochpore.run(str(path), threads=1, progress=False)
    assert str(again.value) == str(info.value)


@pytest.mark.parametrize("path", corpus_params())
def test_cli_run_and_check_exit_2(path: Path):
    frags = expectations(path)
    results = cli_many(["run", str(path), "--quiet"], ["check", str(path)])
    for (code, out, err), cmd in zip(results, ["run", "check"], strict=True):
        assert_no_panic(err)
        assert code == 2, f"stochpore {cmd}: exit {code}, stderr:\n{err}"
        assert err.startswith("stochpore: error: "), err
        assert_fragments(err, frags)
        assert out == "", f"stochpore {cmd} printed to stdout:\n{out}"


# --- missing files, unknown built-ins ----------------------------------------------


def test_missing_file_scene_load(tmp_path: Path):
    missing = tmp_path / "nosuch.toml"
    with pytest.raises(FileNotFoundError, match="nosuch.toml"):
        stochpore.Scene.load(missing)


def test_missing_file_run(tmp_path: Path):
    missing = tmp_path / "nosuch.toml"
    with pytest.raises(FileNotFoundError, match="nosuch.toml"):
        stochpore.run(missing, threads=1, progress=False)


def test_missing_file_cli(tmp_path: Path):
    missing = str(tmp_path / "nosuch.toml")
    for code, _, err in cli_many(["run", missing, "--quiet"], ["check", missing]):
        assert_no_panic(err)
        assert code == 2, err
        assert missing in err and "no such scene file" in err, err


def builtin_names() -> list[str]:
    names = [name for name, _ in stochpore.builtin_scenes()]
    assert "iso-bench" in names
    return names


def test_unknown_builtin_python():
    for call in (
        lambda: stochpore.Scene.builtin("no-such-scene"),
        lambda: stochpore.run("no-such-scene", threads=1, progress=False),
    ):
        with pytest.raises(stochpore.SceneError) as info:
            call()
        assert isinstance(info.value, ValueError)
        msg = str(info.value)
        assert "no-such-scene" in msg, msg
        for name in builtin_names():
            assert name in msg, msg


def test_unknown_builtin_cli():
    names = builtin_names()
    for code, _, err in cli_many(["run", "no-such-scene", "--quiet"], ["check", "no-such-scene"]):
        assert_no_panic(err)
        assert code == 2, err
        assert "no-such-scene" in err, err
        for name in names:
            assert name in err, err


# --- Scene.from_dict ----------------------------------------------------------------


def valid_dict() -> dict:
    d = stochpore.Scene.builtin("iso-bench").to_dict()
    stochpore.Scene.from_dict(copy.deepcopy(d))  # the base itself is valid
    return d


def merged(section: str, key: str, value: object) -> dict:
    d = valid_dict()
    if section:
        d[section] = {**d[section], key: value}
    else:
        d[key] = value
    return d


@pytest.mark.parametrize(
    ("section", "key", "value", "frags"),
    [
        ("geometry", "a0", "big", ["geometry.a0"]),
        ("solver", "dt", [1e-12], ["solver.dt"]),
        ("ensemble", "paths", -5, ["ensemble.paths"]),
        ("ensemble", "paths", 2.5, ["ensemble.paths"]),
        ("physics", "thermal", "no", ["physics.thermal"]),
        ("output", "variables", ["a", "T"], ["output.variables[1]", '"T": must be one of']),
        ("geometry", "a0", float("nan"), ["geometry.a0 = NaN"]),
        ("output", "t_end", float("nan"), ["output.t_end = NaN"]),
        ("material", "rho", float("inf"), ["material.rho = inf"]),
        ("output", "quantiles", [0.5, float("nan")], ["output.quantiles[1] = NaN"]),
        ("geometry", "c0", 3e-6, ["geometry.c0", "unknown key; [geometry] takes a0, b0, alpha0"]),
        ("output", "colour", "red", ["output.colour", "unknown key; [output] takes"]),
        ("", "colour", "red", ["colour", "unknown key; the scene takes"]),
    ],
    ids=lambda x: x if isinstance(x, str) else None,
)
def test_from_dict_names_the_key(section, key, value, frags):
    with pytest.raises(stochpore.SceneError) as info:
        stochpore.Scene.from_dict(merged(section, key, value))
    assert isinstance(info.value, ValueError)
    assert_fragments(str(info.value), frags)


def test_replace_with_bad_value_names_the_key():
    scene = stochpore.Scene.builtin("iso-bench")
    with pytest.raises(stochpore.SceneError, match=r"geometry\.b0 = 5e-7"):
        scene.replace(geometry={"b0": 5e-7})


# --- run(...) and CLI arguments -----------------------------------------------------


def test_run_threads_zero_is_scene_error():
    scene = stochpore.Scene.builtin("iso-bench")
    with pytest.raises(stochpore.SceneError, match="threads") as info:
        stochpore.run(scene, paths=64, threads=0, progress=False)
    assert isinstance(info.value, ValueError)


def test_run_paths_zero_is_scene_error():
    scene = stochpore.Scene.builtin("iso-bench")
    with pytest.raises(stochpore.SceneError, match=r"^paths = 0: must be a whole number >= 1"):
        stochpore.run(scene, paths=0, threads=1, progress=False)
    # The scene file's own key says its name.
    with pytest.raises(stochpore.SceneError, match="ensemble.paths = 0"):
        scene.replace(ensemble={"paths": 0})


CLI_BAD_ARGS = [
    (["run", "iso-bench", "--threads", "0", "--quiet"], ["--threads", "'0'"]),
    (["check", "iso-bench", "--threads", "0"], ["--threads", "'0'"]),
    (["run", "iso-bench", "--paths", "abc", "--quiet"], ["--paths", "'abc'"]),
    (["run", "iso-bench", "--seed", "-1", "--quiet"], ["-1"]),
    (["run", "iso-bench", "--frobnicate"], ["--frobnicate"]),
    (["check", "iso-bench", "--frobnicate"], ["--frobnicate"]),
    (["frobnicate"], ["frobnicate"]),
    (["run", "iso-bench", "--paths", "0", "--quiet"], ["ensemble.paths = 0"]),
    (["run", "iso-bench", "--chunk", "0", "--quiet"], ["ensemble.chunk = 0"]),
]


@pytest.mark.parametrize(
    ("args", "frags"), CLI_BAD_ARGS, ids=[" ".join(a) for a, _ in CLI_BAD_ARGS]
)
def test_cli_bad_arguments_exit_2(args, frags):
    r = cli(*args)
    assert_no_panic(r.stderr)
    assert r.returncode == 2, r.stderr
    assert_fragments(r.stderr, frags)


def test_cli_out_with_unknown_suffix(tmp_path: Path):
    out = tmp_path / "file.xyz"
    r = cli("run", "iso-bench", "--paths", "64", "--threads", "1", "--out", str(out), "--quiet")
    assert_no_panic(r.stderr)
    assert r.returncode == 2, r.stderr
    assert ".xyz" in r.stderr and ".csv" in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []
