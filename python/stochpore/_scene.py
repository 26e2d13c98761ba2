"""Scenes: TOML files (or dicts) describing a model, its loading, noise, solver,
ensemble and outputs. All quantities are SI (Pa, m, s, K, kg)."""

from __future__ import annotations

import os
from typing import Any

from . import _native

_Native = _native.NativeScene | _native.NativeFlowScene


def _from_toml(text: str, origin: str) -> _Native:
    """The native scene of either model, by the text's `model` key."""
    if _native.declares_flow(text):
        return _native.NativeFlowScene.from_toml(text, origin)
    return _native.NativeScene.from_toml(text, origin)


class Scene:
    """A validated scene. Build one with :meth:`load`, :meth:`builtin`,
    :meth:`from_toml` or :meth:`from_dict`; invalid input raises
    :class:`stochpore.SceneError` naming the key and the value."""

    __slots__ = ("_native",)

    def __init__(self, native: _Native) -> None:
        self._native = native

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Scene:
        """Read a scene file (TOML). Raises FileNotFoundError if it does not exist."""
        p = os.fspath(path)
        if not os.path.exists(p):
            raise FileNotFoundError(f"{p}: no such scene file")
        with open(p, encoding="utf-8") as f:
            return cls(_from_toml(f.read(), p))

    @classmethod
    def builtin(cls, name: str) -> Scene:
        """A scene shipped with the package (see :func:`stochpore.builtin_scenes`)."""
        return cls(_from_toml(_native.builtin_scene_toml(name), name))

    @classmethod
    def from_toml(cls, text: str) -> Scene:
        return cls(_from_toml(text, "<string>"))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scene:
        """A scene from a nested dict with the TOML file's layout."""
        if not isinstance(d, dict):
            raise TypeError(f"Scene.from_dict needs a dict, got {type(d).__name__}")
        if d.get("model") == "flow":
            return cls(_native.NativeFlowScene.from_dict(d))
        return cls(_native.NativeScene.from_dict(d))

    def to_dict(self) -> dict[str, Any]:
        """The scene as a nested dict (defaults filled in)."""
        return self._native.to_dict()

    def to_toml(self) -> str:
        return self._native.to_toml()

    def plan(
        self,
        paths: int | None = None,
        seed: int | None = None,
        threads: int | None = None,
        chunk: int | None = None,
    ) -> dict[str, Any]:
        """What a run of this scene would do: variant, solver, steps, memory (B),
        stability limits (s), static threshold (Pa)."""
        return self._native.plan(paths=paths, seed=seed, threads=threads, chunk=chunk)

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
        return Scene.from_dict(d)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Scene)
            and type(self._native) is type(other._native)
            and self._native == other._native
        )

    def __repr__(self) -> str:
        d = self.to_dict()
        return f"Scene(model={d['model']!r}, loading={d['loading'].get('kind')!r}, ...)"
