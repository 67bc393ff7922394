"""Checks shared by the parameter dataclasses: each raises ``ValueError`` naming the field."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np


def finite(owner: str, name: str, value: float) -> float:
    """``value`` as a float; ``ValueError`` if it is not a finite number (strings and booleans are not)."""
    if isinstance(value, str | bool):
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{owner}.{name} must be finite, got {value!r}")
    return x


def positive(owner: str, name: str, value: float) -> float:
    x = finite(owner, name, value)
    if x <= 0:
        raise ValueError(f"{owner}.{name} must be positive, got {value!r}")
    return x


def non_negative(owner: str, name: str, value: float) -> float:
    x = finite(owner, name, value)
    if x < 0:
        raise ValueError(f"{owner}.{name} must be non-negative, got {value!r}")
    return x


def integer(owner: str, name: str, value: object, minimum: int = 1) -> int:
    """``value`` as an int; ``ValueError`` if it is not an integer (booleans are not) or below ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{owner}.{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def choice(owner: str, name: str, value: str, allowed: Sequence[str]) -> str:
    if value not in allowed:
        raise ValueError(f"{owner}.{name} must be one of {list(allowed)}, got {value!r}")
    return value


#: Dtype kinds of arrays that hold real numbers: signed and unsigned integers, floats.
_REAL_KINDS = "iuf"


def _not_real(item: object) -> bool:
    """Whether ``item`` (one element) is something other than a real number: a string, bytes, a
    boolean (Python's or NumPy's), a complex number, ``None`` or any other non-number."""
    return isinstance(item, str | bytes | bool | np.bool_) or not isinstance(item, numbers.Real)


def _elements(value: object) -> list[object]:
    """The leaves of nested lists / tuples / object arrays ``value`` (other arrays are leaves)."""
    if isinstance(value, list | tuple):
        return [leaf for v in value for leaf in _elements(v)]
    if isinstance(value, np.ndarray) and value.dtype.kind == "O":
        return [leaf for v in value.ravel().tolist() for leaf in _elements(v)]
    if isinstance(value, np.ndarray):
        return [value]
    return [value]


def numeric(name: str, value: object) -> np.ndarray:
    """``value`` as a float64 array of any shape, non-finite entries kept; ``ValueError`` naming ``name``
    unless every entry is a real number.

    Refused: strings and bytes (also NumPy ``'U'`` / ``'S'`` arrays), booleans (also ``'b'`` arrays),
    complex numbers (``'c'`` arrays: the imaginary part would be dropped), ``None``, dates and
    object arrays holding any of those, and ragged nestings. Integers and floats of any width pass.
    """
    for leaf in _elements(value):
        if isinstance(leaf, np.ndarray):
            if leaf.dtype.kind not in _REAL_KINDS:
                raise ValueError(f"{name} must hold real numbers, got an array of dtype {leaf.dtype}")
        elif _not_real(leaf):
            raise ValueError(f"{name} must hold real numbers, got {leaf!r} in {value!r}")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array, got {value!r}") from None


def vector(name: str, value: object, size: int) -> np.ndarray:
    """``value`` as a finite float array of shape ``(size,)``; ``ValueError`` naming ``name`` otherwise
    (strings, booleans and complex numbers are not real numbers, as lists or as NumPy arrays:
    :func:`numeric`)."""
    arr = numeric(name, value)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def batch(name: str, value: object, size: int) -> np.ndarray:
    """``value`` as a finite float array of shape ``(n, size)`` (a single ``(size,)`` becomes ``(1, size)``;
    ``n`` may be 0); the elements checked as by :func:`numeric`."""
    arr = numeric(name, value)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != size:
        raise ValueError(f"{name} must have shape ({size},) or (n, {size}), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        rows = sorted({int(i) for i in np.argwhere(~np.isfinite(arr))[:, 0]})
        raise ValueError(f"{name} must be finite (rows {rows[:10]} are not)")
    return arr


def real(
    owner: str,
    name: str,
    value: object,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = True,
    high_open: bool = True,
) -> float:
    """``value`` as a float inside the interval from ``low`` to ``high`` (open or closed at each end);
    ``ValueError`` naming ``owner.name`` and the interval otherwise. Strings, booleans and NaN are not
    real numbers; infinities pass only where a closed infinite end admits them."""
    if isinstance(value, str | bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{owner}.{name} must be a real number, got {value!r}")
    x = float(value)
    above = x > low if low_open else x >= low
    below = x < high if high_open else x <= high
    if math.isnan(x) or not (above and below):
        interval = f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
        raise ValueError(f"{owner}.{name} must be in {interval}, got {value!r}")
    return x
