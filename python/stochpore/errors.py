"""Exceptions raised by stochpore. Each names the scene key and the bad value."""


class StochporeError(Exception):
    """Base class of stochpore's own errors."""


class SceneError(StochporeError, ValueError):
    """A scene that does not parse or validate: unknown key, wrong type, bad value."""


class SimulationError(StochporeError, RuntimeError):
    """A run that left the model's domain (a non-finite state): reduce ``solver.dt``."""
