"""Running scenes."""

from __future__ import annotations

import os

from . import _native
from ._result import Result
from ._scene import Scene
from .errors import SceneError


def as_scene(scene: Scene | str | os.PathLike[str]) -> Scene:
    """A Scene, from a Scene, a scene file path or a built-in scene name."""
    if isinstance(scene, Scene):
        return scene
    spec = os.fspath(scene)
    # As in the CLI: an existing path, or anything that looks like one, is a file.
    looks_like_file = os.path.exists(spec) or spec.endswith(".toml") or os.sep in spec
    return Scene.load(spec) if looks_like_file else Scene.builtin(spec)


def run(
    scene: Scene | str | os.PathLike[str],
    paths: int | None = None,
    seed: int | None = None,
    threads: int | None = None,
    progress: bool = True,
    chunk: int | None = None,
    checkpoint: str | os.PathLike[str] | None = None,
    checkpoint_every: float = 60.0,
    resume: bool = False,
) -> Result:
    """Simulate an ensemble and return its statistics.

    Parameters
    ----------
    scene : Scene, or a scene file path, or a built-in scene name.
    paths, seed : override ``[ensemble] paths`` and ``seed``. With
        ``[ensemble.target_sem]``, ``paths`` is the cap: the run stops at the first
        check (every ``batch`` paths) where the target holds; ``Result.stop`` and
        ``Result.target`` tell where and whether it was met.
    threads : worker threads (default: all cores). Results do not depend on it.
    progress : show a progress bar on stderr for runs longer than about 1 s.
    chunk : paths per parallel work item (rounded up to a multiple of 64);
        results do not depend on it.
    checkpoint : a file to save the run's accumulators to, atomically (temporary
        file + rename), at least ``checkpoint_every`` seconds (s) apart and when the
        run ends. Ctrl-C leaves the last complete save in place.
    resume : continue from ``checkpoint`` (it must exist) up to ``paths``, which may
        exceed the paths it holds ("add more paths later"). The tables are bitwise
        those of one uninterrupted run.

    The GIL is released while the paths run; Ctrl-C raises KeyboardInterrupt.
    """
    scene = as_scene(scene)
    native = scene._native
    if isinstance(native, _native.NativeFlowScene):
        if checkpoint is not None or resume:
            raise SceneError("checkpoint: model = \"flow\" scenes do not checkpoint yet; "
                             "run them without checkpoint/resume")
        raw = _native.run_flow(native, paths=paths, seed=seed, threads=threads, chunk=chunk,
                               progress=progress)
    else:
        raw = _native.run(native, paths=paths, seed=seed, threads=threads, chunk=chunk,
                          progress=progress,
                          checkpoint=None if checkpoint is None else os.fspath(checkpoint),
                          checkpoint_every=checkpoint_every, resume=resume)
    return Result(raw)
