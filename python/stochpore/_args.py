"""Checks of the public functions' arguments (counts, seeds, threads, seconds).

Each bad value raises :class:`stochpore.SceneError` naming the argument, the value
and what is allowed, before anything reaches the engine (whose integers are
unsigned 64-bit: without these checks Python would see ``OverflowError`` or
``TypeError`` from the conversion)."""

from __future__ import annotations

import math
import numbers
import operator
from typing import Any

from .errors import SceneError

U64_MAX = 2**64 - 1


def _integer(name: str, value: Any, allowed: str, minimum: int, maximum: int) -> int:
    """``value`` as an int in [minimum, maximum]; an integral float (``1e3``) counts,
    a bool, a non-integral float, NaN, inf or a non-number do not."""
    if isinstance(value, bool):
        raise SceneError(f"{name} = {value!r}: must be {allowed}, not a bool")
    if isinstance(value, numbers.Integral):
        n = operator.index(value)
    elif isinstance(value, numbers.Real):
        x = float(value)
        if not math.isfinite(x):
            raise SceneError(f"{name} = {value!r}: must be {allowed}")
        if not x.is_integer():
            raise SceneError(f"{name} = {value!r}: must be {allowed}, not a fraction")
        n = int(x)
    else:
        try:
            n = operator.index(value)
        except TypeError:
            raise SceneError(
                f"{name} = {value!r}: must be {allowed}, not {type(value).__name__}"
            ) from None
    if not minimum <= n <= maximum:
        raise SceneError(f"{name} = {value!r}: must be {allowed}")
    return n


def count(name: str, value: Any, *, minimum: int = 1, default: str | None = None) -> int | None:
    """A count of paths (or tasks, bins, ...): a whole number >= ``minimum``.
    ``None`` passes through when ``default`` says what it stands for."""
    if value is None and default is not None:
        return None
    allowed = f"a whole number >= {minimum}"
    if default is not None:
        allowed += f" (or None for {default})"
    return _integer(name, value, allowed, minimum, U64_MAX)


def paths(value: Any) -> int | None:
    return count("paths", value, default="the scene's [ensemble] paths")


def chunk(value: Any) -> int | None:
    return count("chunk", value, default="the scene's [ensemble] chunk")


def seed(value: Any, default: str = "the scene's [ensemble] seed") -> int | None:
    """A seed: a whole number in [0, 2^64 - 1], or None for ``default``."""
    if value is None:
        return None
    return _integer("seed", value, f"a whole number from 0 to 2^64 - 1 (or None for {default})",
                    0, U64_MAX)


def threads(value: Any, default: str | None = "all cores") -> int | None:
    """Worker threads: a whole number >= 1, or None for ``default``."""
    return count("threads", value, default=default)


def seconds(name: str, value: Any) -> float:
    """A duration (s): a finite number >= 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SceneError(f"{name} = {value!r}: must be a number of seconds >= 0, "
                         f"not {type(value).__name__}")
    x = float(value)
    if not (math.isfinite(x) and x >= 0):
        raise SceneError(f"{name} = {value!r}: must be a number of seconds >= 0")
    return x


def flag(name: str, value: Any) -> bool:
    """A bool (True or False; numpy bools count)."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return bool(value)
    raise SceneError(f"{name} = {value!r}: must be True or False, not {type(value).__name__}")


def cli_count(text: str) -> int:
    """An argparse ``type`` for counts: ``--paths -1`` exits 2 with ``argument --paths:
    -1: must be a whole number >= 1`` (and ``1e3`` counts as 1000)."""
    import argparse

    try:
        value: Any = int(text)
    except ValueError:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text}: must be a whole number >= 1") from None
    try:
        n = count("value", value)
    except SceneError:
        raise argparse.ArgumentTypeError(f"{text}: must be a whole number >= 1") from None
    assert n is not None
    return n


def cli_floats(text: str) -> list[float]:
    """An argparse ``type`` for comma-separated numbers (``1e-2,3e-3``)."""
    return [float(x) for x in text.split(",") if x.strip()]
