"""Mutation fuzz of scene dicts (issue 15, "a newcomer's first hour").

Each built-in pore scene's dict (``Scene.builtin(name).to_dict()``) is mutated — wrong
types, negative, zero, NaN and infinite numbers, unknown keys, deleted keys, strings
for numbers, lists for scalars — and given to ``Scene.from_dict``. Every rejection must
be a ``stochpore.SceneError`` whose message starts with the key path it concerns
(``geometry.a0 ...``): for type, unknown-key and deleted-key mutations the mutated key
itself; for a value the schema takes but validation refuses, a scene key that names
the mutated key somewhere in the message. No other exception type may escape.

Seeded, and bounded to about 20 s (``SCENE_FUZZ_SECONDS`` changes the budget).
"""

from __future__ import annotations

import copy
import math
import os
import random
import re
import time
from typing import Any

import pytest
import stochpore

SCENES = ["iso-bench", "hmx-step", "hmx-hotspot"]
SEED = 15
BUDGET_S = float(os.environ.get("SCENE_FUZZ_SECONDS", "20"))
SECTIONS = ("model", "description", "material", "geometry", "loading", "physics", "noise",
            "solver", "ensemble", "output")
SERDE_WORDS = ("invalid type", "invalid value", "expected u64", "expected f64",
               "unknown variant", "unknown field", "missing field", "expected either",
               "TypeError", "not str", "PyString", "pythonize")

Path = tuple[Any, ...]


def key_path(path: Path) -> str:
    """("output", "quantiles", 1) -> "output.quantiles[1]"."""
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + p
    return out


def all_paths(d: Any, here: Path = ()) -> list[Path]:
    found: list[Path] = []
    if isinstance(d, dict):
        for k, v in d.items():
            found.append((*here, k))
            found.extend(all_paths(v, (*here, k)))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            found.append((*here, i))
            found.extend(all_paths(v, (*here, i)))
    return found


def parent_of(d: Any, path: Path) -> Any:
    for p in path[:-1]:
        d = d[p]
    return d


# (kind, value maker): "type" mutations must be reported at the mutated key itself,
# "value" ones by a message that names it.
def mutations(rng: random.Random, old: Any) -> list[tuple[str, Any]]:
    num = isinstance(old, (int, float)) and not isinstance(old, bool)
    muts: list[tuple[str, Any]] = [
        ("type", "x"),
        ("type", [old] if not isinstance(old, list) else {"a": 1}),
        ("type", {"x": 1}),
    ]
    if num:
        muts += [
            ("value", -abs(old) if old else -1.0),
            ("value", 0),
            ("value", 0.0),
            ("value", math.nan),
            ("value", math.inf),
            ("value", -math.inf),
            ("value", old * 1e300 if old else 1e300),
            ("value", 5e-324),
            ("value", rng.choice([2.5, -7, 1e-30, 1e30])),
            ("type", str(old)),
        ]
    elif isinstance(old, str):
        muts += [("type", 3), ("type", 1.5), ("value", old + "x"), ("value", "")]
    elif isinstance(old, bool):
        muts += [("type", "yes"), ("type", 1), ("type", "false")]
    elif isinstance(old, list):
        muts += [("type", 1.0), ("value", []), ("value", [*old, *old])]
    return muts


def check_rejection(msg: str, kind: str, path: Path) -> None:
    key = key_path(path)
    assert "\n" not in msg, msg
    for w in SERDE_WORDS:
        assert w not in msg, f"`{w}` in: {msg}"
    first = re.split(r"[ =:]", msg, maxsplit=1)[0]
    assert first == key or first.split(".")[0].split("[")[0] in SECTIONS, f"{key}: {msg}"
    if kind == "type":
        assert msg.startswith(key), f"{key}: {msg}"
    elif kind == "delete":
        # The deleted key, or what its absence leaves missing in its section
        # (no material.name: material.rho = missing ...), or a message naming it
        # (no [physics]: output.variables = T_surface ... set physics.thermal = true).
        section = key.split(".")[0].split("[")[0]
        assert msg.startswith((key, section + ".", section + ":")) or key in msg, (
            f"{key}: {msg}")
    else:
        # The mutated key leads, or is named (a cross-key check such as
        # geometry.b0 > geometry.a0, or a value derived from physics.T0).
        assert msg.startswith(key) or key in msg or key.split("[")[0] in msg, (
            f"{key}: {msg}")


def try_scene(d: dict, kind: str, path: Path, stats: dict) -> None:
    try:
        stochpore.Scene.from_dict(d)
    except stochpore.SceneError as e:
        stats["refused"] += 1
        check_rejection(str(e), kind, path)
    except Exception as e:  # noqa: BLE001 - the point: nothing else escapes
        pytest.fail(f"{type(e).__name__} escaped for {key_path(path)} = {d!r}: {e}")
    else:
        stats["accepted"] += 1


def test_mutated_builtin_dicts_are_refused_by_key() -> None:
    rng = random.Random(SEED)
    bases = {name: stochpore.Scene.builtin(name).to_dict() for name in SCENES}
    stats = {"accepted": 0, "refused": 0, "cases": 0}
    deadline = time.monotonic() + BUDGET_S
    # A first pass over every key of every scene, then random ones until the budget ends.
    plan: list[tuple[str, Path]] = [(n, p) for n, b in bases.items() for p in all_paths(b)]
    i = 0
    while time.monotonic() < deadline:
        if i < len(plan):
            name, path = plan[i]
        else:
            name = rng.choice(SCENES)
            path = rng.choice(all_paths(bases[name]))
        i += 1
        base = bases[name]
        old = parent_of(base, path)[path[-1]]
        if path == ("model",):
            continue  # "flow" would switch models; other values are tested below
        for kind, value in mutations(rng, old):
            d = copy.deepcopy(base)
            parent_of(d, path)[path[-1]] = value
            stats["cases"] += 1
            try_scene(d, kind, path, stats)
        # Deleted key.
        d = copy.deepcopy(base)
        parent = parent_of(d, path)
        if isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent.pop(path[-1])
        stats["cases"] += 1
        try_scene(d, "value" if isinstance(parent, list) else "delete", path, stats)
        # Unknown key beside it.
        if isinstance(parent, dict):
            d = copy.deepcopy(base)
            parent_of(d, path)["colour"] = 1
            stats["cases"] += 1
            try_scene(d, "type", (*path[:-1], "colour"), stats)
    assert i >= len(plan), f"the budget ended before every key was tried once ({i})"
    assert stats["refused"] > 100 and stats["accepted"] > 10, stats
    print(f"scene fuzz: {stats}")


@pytest.mark.parametrize(("value", "start"), [
    ("pore2", 'model = "pore2": must be "pore"'),
    (3, 'model = 3: got a value that is not a string; must be "pore"'),
])
def test_bad_model(value: Any, start: str) -> None:
    d = stochpore.Scene.builtin("iso-bench").to_dict()
    d["model"] = value
    with pytest.raises(stochpore.SceneError) as info:
        stochpore.Scene.from_dict(d)
    assert str(info.value).startswith(start), str(info.value)


def test_missing_sections_and_optional_solver() -> None:
    d = stochpore.Scene.builtin("iso-bench").to_dict()
    for section in ("material", "geometry", "loading", "output"):
        e = copy.deepcopy(d)
        del e[section]
        with pytest.raises(stochpore.SceneError) as info:
            stochpore.Scene.from_dict(e)
        assert str(info.value).startswith(f"{section}: missing section (give "), str(info.value)
    e = copy.deepcopy(d)
    del e["model"]
    with pytest.raises(stochpore.SceneError, match=r'^model: missing \(give model = "pore"'):
        stochpore.Scene.from_dict(e)
    # Without [solver] the plan chooses dt, and says how.
    e = copy.deepcopy(d)
    del e["solver"]
    plan = stochpore.Scene.from_dict(e).plan()
    assert plan["dt_max"] == 1.3e-12
    assert "the inertial time / 1000" in plan["dt_rule"]
    assert plan["solver"] == "platen15"


def test_strict_booleans_and_integral_counts() -> None:
    d = stochpore.Scene.builtin("iso-bench").to_dict()
    d["physics"]["thermal"] = "no"  # a truthy string is not a boolean
    with pytest.raises(stochpore.SceneError,
                       match=r"^physics.thermal = 'no' \(str\): must be true or false"):
        stochpore.Scene.from_dict(d)
    d = stochpore.Scene.builtin("iso-bench").to_dict()
    d["ensemble"]["paths"] = 1e4
    assert stochpore.Scene.from_dict(d).to_dict()["ensemble"]["paths"] == 10000
    d["ensemble"]["paths"] = 2.5
    with pytest.raises(stochpore.SceneError, match=r"^ensemble.paths = 2.5: must be a whole"):
        stochpore.Scene.from_dict(d)
