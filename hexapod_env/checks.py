"""Checks of the numbers a caller passes in, each error naming the argument and its range.

A wrong kind of value (a string, a boolean, a complex number, None, an array) raises
``TypeError``; a number outside the allowed range, or NaN or inf, raises ``ValueError``. The
messages name the argument, the allowed range and its unit, so that a bad keyword argument
of an environment is reported where it enters (``gym.make``), not at the first step.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import fields

import numpy as np


def _interval(low: float, high: float, low_open: bool, high_open: bool, unit: str) -> str:
    left, right = "(" if low_open else "[", ")" if high_open else "]"
    return f"{left}{low:g}, {high:g}{right}" + (f" {unit}" if unit else "")


def is_real(value) -> bool:
    """Whether ``value`` is a real number (Python or NumPy, integer or float), not a bool."""
    if type(value) is float or type(value) is int:  # the common case, without the ABC check
        return True
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def check_real(
    name: str,
    value,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a float, if it is a finite real number within [low, high].

    Args:
        name: The argument's name, for the message.
        value: What the caller passed.
        low, high: The allowed range, closed unless ``low_open`` / ``high_open``.
        unit: The range's unit, for the message (e.g. ``"m/s"``).

    Raises:
        TypeError: ``value`` is not a real number (str, bool, complex, None, array, ...).
        ValueError: ``value`` is NaN, infinite or outside the range.
    """
    if not is_real(value):
        interval = _interval(low, high, low_open, high_open, unit)
        raise TypeError(
            f"{name} must be a real number within {interval}, got {value!r} "
            f"of type {type(value).__name__}"
        )
    v = float(value)
    inside = (v > low if low_open else v >= low) and (v < high if high_open else v <= high)
    if not (math.isfinite(v) and inside):
        interval = _interval(low, high, low_open, high_open, unit)
        raise ValueError(f"{name} must be within {interval}, got {value!r}")
    return v


def check_integer(name: str, value, low: int, high: int, unit: str = "") -> int:
    """``value`` as an int, if it is an integer (Python or NumPy, not a bool or a float)
    within [low, high].

    Raises:
        TypeError: ``value`` is not an integer (2.0 and NaN included).
        ValueError: ``value`` is outside the range.
    """
    interval = _interval(low, high, False, False, unit)
    if not isinstance(value, numbers.Integral) or isinstance(value, bool | np.bool_):
        raise TypeError(
            f"{name} must be an integer within {interval}, got {value!r} "
            f"of type {type(value).__name__}"
        )
    if not low <= value <= high:
        raise ValueError(f"{name} must be an integer within {interval}, got {value!r}")
    return int(value)


def check_bool(name: str, value) -> bool:
    """``value`` if it is a bool (Python or NumPy), else ``TypeError`` naming ``name``: a
    number or string is never read as a flag."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(
            f"{name} must be True or False, got {value!r} of type {type(value).__name__}"
        )
    return bool(value)


def check_choice(name: str, value, choices) -> str:
    """``value`` if it is one of ``choices`` (strings), else ``ValueError`` listing them."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {tuple(choices)}, got {value!r}")
    return value


def dataclass_from(cls, name: str, value, accepted: str):
    """``value`` as a ``cls`` (a dataclass): an instance as it is, a mapping of some of its
    field names as ``cls(**value)``, which checks the values.

    Args:
        cls: The dataclass.
        name: The argument's name, for the messages.
        value: The argument.
        accepted: What else the caller accepts, for the message (e.g. "None, a Cls").

    Raises:
        TypeError: naming the argument, for any other type or an unknown field name.
    """
    if isinstance(value, cls):
        return value
    names = tuple(f.name for f in fields(cls))
    if not isinstance(value, Mapping):
        raise TypeError(
            f"{name} must be {accepted} or a dict with keys from {names}, got {value!r} of "
            f"type {type(value).__name__}"
        )
    unknown = [k for k in value if k not in names]
    if unknown:
        raise TypeError(f"{name} has unknown keys {unknown}; allowed: {names}")
    return cls(**value)
