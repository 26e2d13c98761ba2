"""Running scenes."""

from __future__ import annotations

import os

from . import _native
from ._result import Result
from ._scene import Scene


def run(
    scene: Scene | str | os.PathLike[str],
    paths: int | None = None,
    seed: int | None = None,
    threads: int | None = None,
    progress: bool = True,
    chunk: int | None = None,
) -> Result:
    """Simulate an ensemble and return its statistics.

    Parameters
    ----------
    scene : Scene, or a scene file path, or a built-in scene name.
    paths, seed : override ``[ensemble] paths`` and ``seed``.
    threads : worker threads (default: all cores). Results do not depend on it.
    progress : show a progress bar on stderr for runs longer than about 1 s.
    chunk : paths per parallel work item (rounded up to a multiple of 64);
        results do not depend on it.

    The GIL is released while the paths run; Ctrl-C raises KeyboardInterrupt.
    """
    if not isinstance(scene, Scene):
        spec = os.fspath(scene)
        # As in the CLI: an existing path, or anything that looks like one, is a file.
        looks_like_file = os.path.exists(spec) or spec.endswith(".toml") or os.sep in spec
        scene = Scene.load(spec) if looks_like_file else Scene.builtin(spec)
    native = scene._native
    if isinstance(native, _native.NativeFlowScene):
        raw = _native.run_flow(native, paths=paths, seed=seed, threads=threads, chunk=chunk,
                               progress=progress)
    else:
        raw = _native.run(native, paths=paths, seed=seed, threads=threads, chunk=chunk,
                          progress=progress)
    return Result(raw)
