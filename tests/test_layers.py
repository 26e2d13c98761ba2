"""The core crate's layer check (.ci/layers.py): the real tree passes, and
the check does catch a cycle, a long file and the `use crate::{..}` forms."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / ".ci" / "layers.py"


def run(*args):
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)],
        capture_output=True,
        text=True,
        check=False,
    )


def write(root, rel, text):
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)


def test_core_crate_has_no_cycle_and_no_long_file():
    r = run()
    assert r.returncode == 0, r.stdout + r.stderr
    assert "scene" in r.stdout and "->" in r.stdout


def test_detects_a_cycle_through_a_use_group(tmp_path):
    # a -> b through a nested group, b -> a through an inline path; the
    # comment and the string naming c must not count.
    write(tmp_path, "lib.rs", "pub mod a;\npub mod b;\npub mod c;\n")
    write(tmp_path, "a/mod.rs", "use crate::{lanes, b::{x, y::Z}};\n// crate::c::f()\n")
    write(tmp_path, "b.rs", 'fn f() { crate::a::g(); let s = "crate::c"; }\nuse super::q;\n')
    write(tmp_path, "c.rs", "use crate::a::A;\n")
    r = run(tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "import cycle: a -> b -> a" in r.stderr
    assert "c          -> a" in r.stdout
    assert "b          -> a\n" in r.stdout  # not c: the string is no import


def test_acyclic_tree_passes_and_long_file_fails(tmp_path):
    write(tmp_path, "lib.rs", "pub mod a;\npub mod b;\npub use a::A;\n")
    write(tmp_path, "a.rs", "pub struct A;\n")
    write(tmp_path, "b.rs", "use crate::A;\n")  # a root re-export of a
    r = run(tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "b          -> a" in r.stdout
    write(tmp_path, "b.rs", "use crate::A;\n" + "\n" * 700)
    r = run(tmp_path)
    assert r.returncode == 1
    assert "b.rs has 701 lines" in r.stderr
