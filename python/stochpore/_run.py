"""Running scenes."""

from __future__ import annotations

import os

from . import _args, _native
from ._result import Result
from ._scene import Scene, as_scene, fit_samples
from .errors import SceneError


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
    chunk : most paths per parallel work item (rounded up to a multiple of 64;
        runs too small for several items per thread are split finer); results do
        not depend on it.
    checkpoint : a file to save the run's accumulators to, atomically (temporary
        file + rename), at least ``checkpoint_every`` seconds (s) apart and when the
        run ends. Ctrl-C leaves the last complete save in place. MLMC runs save their
        state after rounds (see :mod:`stochpore.checkpoint`).
    resume : continue from ``checkpoint`` (it must exist) up to ``paths``, which may
        exceed the paths it holds ("add more paths later"). The tables are bitwise
        those of one uninterrupted run.

    The GIL is released while the paths run; Ctrl-C raises KeyboardInterrupt.
    """
    return execute(scene, paths=paths, seed=seed, threads=threads, progress=progress,
                   chunk=chunk, checkpoint=checkpoint, checkpoint_every=checkpoint_every,
                   resume=resume)[0]


def execute(
    scene: Scene | str | os.PathLike[str],
    *,
    paths: int | None,
    seed: int | None,
    threads: int | None,
    progress: bool,
    chunk: int | None,
    checkpoint: str | os.PathLike[str] | None,
    checkpoint_every: float,
    resume: bool,
    summary: str | None = None,
) -> tuple[Result, str | None]:
    """:func:`run`, and with ``summary`` (the name to show) the digest that
    ``stochpore run`` prints (the console script's)."""
    paths, seed, chunk = _args.paths(paths), _args.seed(seed), _args.chunk(chunk)
    threads = _args.threads(threads)
    checkpoint_every = _args.seconds("checkpoint_every", checkpoint_every)
    resume = _args.flag("resume", resume)
    if checkpoint is not None and not isinstance(checkpoint, (str, os.PathLike)):
        raise SceneError(f"checkpoint = {checkpoint!r}: must be a file path (str or "
                         f"os.PathLike) or None, not {type(checkpoint).__name__}")
    scene, note = fit_samples(as_scene(scene), paths)
    raw = _native.run(scene._native, paths=paths, seed=seed, threads=threads, chunk=chunk,
                      progress=progress,
                      checkpoint=None if checkpoint is None else os.fspath(checkpoint),
                      checkpoint_every=checkpoint_every, resume=resume, summary=summary)
    res = Result(raw, scene=scene.name)
    if note:
        res.plan.setdefault("notes", []).append(note)
    return res, raw.get("summary")
