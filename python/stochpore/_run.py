"""Running scenes."""

from __future__ import annotations

import os

from . import _args, _native
from ._result import Result
from ._scene import Scene
from .errors import SceneError


def as_scene(scene: Scene | str | os.PathLike[str]) -> Scene:
    """A Scene, from a Scene, a scene file path or a built-in scene name."""
    if isinstance(scene, Scene):
        return scene
    if not isinstance(scene, (str, os.PathLike)):
        names = ", ".join(n for n, _ in _native.builtin_scenes())
        raise SceneError(f"scene = {scene!r}: must be a Scene, a scene file path or a "
                         f"built-in scene name ({names}), not {type(scene).__name__}")
    spec = os.fspath(scene)
    # As in the CLI: an existing path, or anything that looks like one, is a file.
    looks_like_file = os.path.exists(spec) or spec.endswith(".toml") or os.sep in spec
    return Scene.load(spec) if looks_like_file else Scene.builtin(spec)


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
    paths, seed, chunk = _args.paths(paths), _args.seed(seed), _args.chunk(chunk)
    threads = _args.threads(threads)
    checkpoint_every = _args.seconds("checkpoint_every", checkpoint_every)
    resume = _args.flag("resume", resume)
    if checkpoint is not None and not isinstance(checkpoint, (str, os.PathLike)):
        raise SceneError(f"checkpoint = {checkpoint!r}: must be a file path (str or "
                         f"os.PathLike) or None, not {type(checkpoint).__name__}")
    if resume and checkpoint is None:
        raise SceneError("resume = True: needs checkpoint = the file to resume from")
    scene, note = fit_samples(as_scene(scene), paths)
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
    res = Result(raw, scene=scene.name)
    if note:
        res.plan.setdefault("notes", []).append(note)
    return res
