"""stochpore: Rust-accelerated ensembles of stochastic pore-collapse models.

Units are SI throughout: Pa, m, s, K, kg. Quick use::

    import stochpore
    res = stochpore.run(stochpore.Scene.builtin("iso-bench"), paths=2000)
    res.moments        # polars DataFrame, one row per (t, variable)
"""

from __future__ import annotations

from typing import Any

from . import _native, checkpoint, distributed
from ._result import Result
from ._run import run
from ._scene import Scene
from .errors import SceneError, SimulationError, StochporeError
from .sweep import sweep
from .work_precision import work_precision

__version__: str = _native.__version__


def builtin_scenes() -> list[tuple[str, str]]:
    """The scenes shipped with the package, as (name, summary)."""
    return list(_native.builtin_scenes())


def materials() -> list[dict[str, Any]]:
    """Built-in materials: rho (kg/m^3), cv (J/(kg K)), Y1 (Pa), Tm (K), eta_m (Pa s),
    B (K), and the source of the values."""
    return list(_native.materials())


__all__ = [
    "Result",
    "Scene",
    "SceneError",
    "SimulationError",
    "StochporeError",
    "builtin_scenes",
    "materials",
    "checkpoint",
    "distributed",
    "run",
    "simd_level",
    "sweep",
    "work_precision",
    "__version__",
]


def simd_level() -> tuple[str, int]:
    """(instruction set, paths per vector) the isothermal lane kernel runs on this CPU:
    "avx512", "avx2" or "baseline". ``STOCHPORE_SIMD=avx2`` or ``=baseline`` in the
    environment (read once per process) narrows it; the tables are the same bits
    either way, only the speed differs."""
    level, width = _native.simd_level()
    return str(level), int(width)
