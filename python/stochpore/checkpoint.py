"""Checkpoints: a run's accumulators on disk, so that a long run can be resumed
after a crash or Ctrl-C, or extended with more paths later, with tables bitwise
identical to one uninterrupted run.

    stochpore.run(scene, paths=10**6, checkpoint="run.ck", checkpoint_every=60)
    # ... interrupted, or finished and wanting more paths:
    stochpore.run(scene, paths=4 * 10**6, checkpoint="run.ck", resume=True)

The file is written atomically (a temporary file beside it, synced, then renamed),
at least ``checkpoint_every`` seconds apart at the end of a wave of chunks, and when
the run ends; an interrupted run leaves the last complete save in place. It holds
the accumulators of paths [0, n), the pilot setup, and a fingerprint of the scene
(all but ``[ensemble]`` paths, chunk and target_sem): resuming with another scene
raises :class:`stochpore.SceneError`. The format is versioned (magic ``STOCHACC``).

An MLMC run (``[ensemble] estimator = "mlmc"``) saves its driver's state instead, after
its rounds (levels, samples per level, per-level sums, pilot shift): resuming continues
the rounds to the tables of one uninterrupted run, bit for bit. Its fingerprint keeps
the RMSE target, so a checkpoint resumes only the run it came from; :func:`info` gives
its samples over all levels as ``paths``.
"""

from __future__ import annotations

import os
from typing import Any

from . import _args, _native
from ._scene import Scene, as_scene
from .errors import SceneError


def info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """``{"paths": n, "fingerprint": hex, "format_version": v}`` of a checkpoint file."""
    if not isinstance(path, (str, os.PathLike)):
        raise SceneError(f"path = {path!r}: must be a checkpoint file path (str or "
                         f"os.PathLike), not {type(path).__name__}")
    return dict(_native.checkpoint_info(os.fspath(path)))


def fingerprint(scene: Scene | str | os.PathLike[str], seed: int | None = None) -> str:
    """The fingerprint (hex) a checkpoint of ``scene`` run with ``seed`` (default: the
    scene's) carries."""
    return _native.fingerprint(as_scene(scene)._native, seed=_args.seed(seed))


def matches(path: str | os.PathLike[str], scene: Scene | str | os.PathLike[str],
            seed: int | None = None) -> bool:
    """Whether the checkpoint at ``path`` can resume ``scene`` run with ``seed``."""
    return info(path)["fingerprint"] == fingerprint(scene, seed)


__all__ = ["info", "fingerprint", "matches"]
