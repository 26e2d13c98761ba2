"""Scenes: TOML files (or dicts) describing a model, its loading, noise, solver,
ensemble and outputs. All quantities are SI (Pa, m, s, K, kg)."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any

from . import _args, _native
from .errors import SceneError

# A float literal outside strings: digits, a point, digits, not part of a key or a word.
_FLOAT = re.compile(r"(?<![\w.\-])-?\d+\.\d+(?:[eE][+-]?\d+)?(?![\w.])")


def format_float(x: float) -> str:
    """The shortest text that reads back as ``x``, in exponent form outside
    [1e-3, 1e6): 1e-12 -> "1.0e-12", 1.5e-9 -> "1.5e-9", 300.0 -> "300.0"."""
    if x == 0.0 or not math.isfinite(x) or 1e-3 <= abs(x) < 1e6:
        return repr(x)
    for digits in range(17):
        text = f"{x:.{digits}e}"
        if float(text) == x:
            break
    mantissa, exp = text.split("e")
    if "." not in mantissa:
        mantissa += ".0"
    return f"{mantissa}e{int(exp)}"


def readable_floats(toml_text: str) -> str:
    """TOML text with its float literals (``0.000000000001``) in readable form
    (``1.0e-12``); strings are left alone."""
    out = []
    for line in toml_text.splitlines(keepends=True):
        parts = line.split('"')
        # Even parts lie outside double-quoted strings (the serializer escapes quotes
        # inside them, and no float is written in a key).
        for k in range(0, len(parts), 2):
            parts[k] = _FLOAT.sub(lambda m: format_float(float(m.group(0))), parts[k])
        out.append('"'.join(parts))
    return "".join(out)


# The scene's bool keys (rust/core/src/scene/schema.rs). The dict converter reads a
# bool by the value's truthiness ("yes" would be true); a TOML file refuses a non-bool,
# and so does from_dict, here.
_BOOL_KEYS = (("physics", "thermal"), ("solver", "adaptive"), ("solver", "richardson"),
              ("output", "profiles"))


def _check_bools(d: dict[str, Any]) -> None:
    for section, key in _BOOL_KEYS:
        keys = d.get(section)
        if not isinstance(keys, dict) or key not in keys:
            continue
        v = keys[key]
        if not (isinstance(v, bool) or type(v).__name__ == "bool_"):
            raise SceneError(f"{section}.{key} = {v!r} ({type(v).__name__}): "
                             f"must be true or false")


class Scene:
    """A validated scene. Build one with :meth:`load`, :meth:`builtin`,
    :meth:`from_toml` or :meth:`from_dict`; invalid input raises
    :class:`stochpore.SceneError` naming the key and the value."""

    __slots__ = ("_native", "_name")

    def __init__(self, native: _native.NativeScene, name: str | None = None) -> None:
        self._native = native
        # The built-in name or the file's stem: titles of plots. Not part of equality.
        self._name = name

    @property
    def name(self) -> str | None:
        """The built-in scene's name or the scene file's stem (None for a scene made
        from a string or a dict)."""
        return self._name

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Scene:
        """Read a scene file (TOML). Raises FileNotFoundError if it does not exist."""
        p = os.fspath(path)
        if not os.path.exists(p):
            raise FileNotFoundError(f"{p}: no such scene file")
        return cls(_native.NativeScene.load(p), Path(p).stem)

    @classmethod
    def builtin(cls, name: str) -> Scene:
        """A scene shipped with the package (see :func:`stochpore.builtin_scenes`)."""
        return cls(_native.NativeScene.from_toml(_native.builtin_scene_toml(name), name), name)

    @classmethod
    def from_toml(cls, text: str) -> Scene:
        return cls(_native.NativeScene.from_toml(text, "<string>"))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scene:
        """A scene from a nested dict with the TOML file's layout."""
        if not isinstance(d, dict):
            raise SceneError(f"Scene.from_dict: d = {d!r}: must be a dict of sections (the "
                             f"TOML file's layout), not {type(d).__name__}")
        _check_bools(d)
        return cls(_native.NativeScene.from_dict(d))

    def to_dict(self) -> dict[str, Any]:
        """The scene as a nested dict (defaults filled in)."""
        return self._native.to_dict()

    def to_toml(self) -> str:
        """The scene as TOML text (defaults filled in), floats written readably
        (``dt = 1.0e-12``, ``P = 1.0e9``); the text parses back to an equal scene."""
        raw = self._native.to_toml()
        text = readable_floats(raw)
        try:
            same = text == raw or _native.NativeScene.from_toml(text, "<to_toml>") == self._native
        except ValueError:
            same = False
        return text if same else raw  # never trade exactness for looks

    def plan(
        self,
        paths: int | None = None,
        seed: int | None = None,
        threads: int | None = None,
        chunk: int | None = None,
    ) -> dict[str, Any]:
        """What a run of this scene would do: variant, solver, steps, memory (B),
        stability limits (s), static threshold (Pa)."""
        paths = _args.paths(paths)
        scene, note = fit_samples(self, paths)
        plan = scene._native.plan(paths=paths, seed=_args.seed(seed),
                                  threads=_args.threads(threads), chunk=_args.chunk(chunk))
        if note:
            plan.setdefault("notes", []).append(note)
        return plan

    @property
    def model(self) -> str:
        """``"pore"`` or ``"flow"``."""
        return self._native.model

    def describe(self, paths: int | None = None, threads: int | None = None) -> str:
        """The plan in words, as ``stochpore check`` prints it."""
        scene, _ = fit_samples(self, _args.paths(paths))
        return scene._native.describe(paths=paths, threads=_args.threads(threads))

    def replace(self, **sections: dict[str, Any]) -> Scene:
        """A copy with some keys changed, e.g. ``scene.replace(noise={"sigma0": 0.0})``.
        Each keyword is a section whose given keys are updated; giving a new ``kind``
        (loading, noise) replaces the section, since each kind has its own keys."""
        d = self.to_dict()
        for name, keys in sections.items():
            old = d.get(name)
            if (
                isinstance(keys, dict)
                and isinstance(old, dict)
                and keys.get("kind", old.get("kind")) == old.get("kind")
            ):
                d[name] = {**old, **keys}
            else:
                d[name] = keys
        return Scene(Scene.from_dict(d)._native, self._name)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and self._native == other._native

    def __repr__(self) -> str:
        d = self.to_dict()
        return f"Scene(model={d['model']!r}, loading={d['loading'].get('kind')!r}, ...)"


def as_scene(scene: Scene | str | os.PathLike[str]) -> Scene:
    """A Scene, from a Scene, a scene file path or a built-in scene name (the core's
    rule: an existing path, or anything that looks like one, is a file)."""
    if isinstance(scene, Scene):
        return scene
    if not isinstance(scene, (str, os.PathLike)):
        names = ", ".join(n for n, _ in _native.builtin_scenes())
        raise SceneError(f"scene = {scene!r}: must be a Scene, a scene file path or a "
                         f"built-in scene name ({names}), not {type(scene).__name__}")
    spec = os.fspath(scene)
    return Scene(_native.NativeScene.load(spec), Path(spec).stem)


def fit_samples(scene: Scene, paths: int | None) -> tuple[Scene, str | None]:
    """The scene with ``output.sample_paths`` capped at ``paths`` (a run of fewer
    paths than the scene samples records every path it has), and a note saying so."""
    if paths is None:
        return scene, None
    d = scene.to_dict()
    sampled = int(d.get("output", {}).get("sample_paths", 0))
    if sampled <= paths:
        return scene, None
    note = f"output.sample_paths = {sampled} exceeds paths = {paths}: capped at {paths}"
    return scene.replace(output={"sample_paths": paths}), note
