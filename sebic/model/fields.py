"""Named entries of the packed parameter vectors.

Each element module defines the order of its packed vector once, as a tuple of field names next to
its ``vector()`` (e.g. :data:`sebic.model.ground.GROUND_FIELDS`), and a :class:`FieldMap` built from
it. Code that reads a packed vector (NumPy or CasADi) asks for entries by name:

>>> from sebic.model.ground import GROUND, GroundParams
>>> gp = GROUND.of(GroundParams().vector(68.67))
>>> float(gp["mu_stick"])
0.9
"""

from __future__ import annotations

from typing import Any


class FieldMap(dict[str, int]):
    """``{name: position}`` of a packed vector laid out in ``names`` order (names unique)."""

    def __init__(self, names: tuple[str, ...]) -> None:
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate field names in {names!r}")
        super().__init__((n, i) for i, n in enumerate(names))
        self.names = names

    def of(self, vec: Any) -> Fields:
        """Name access to ``vec``, a packed vector of ``len(self)`` entries (NumPy or CasADi)."""
        return Fields(self, vec)

    def pack(self, values: dict[str, float]) -> list[float]:
        """``values`` by name to a list in field order (every field must be given)."""
        return [values[n] for n in self.names]


class Fields:
    """Read-only name access to a packed vector: ``GROUND.of(gp)["k_y"]`` is ``gp[GROUND["k_y"]]``.

    Entries come back as the vector's own element type (a NumPy scalar or a 1x1 CasADi value).
    """

    __slots__ = ("_map", "_vec")

    def __init__(self, fields: FieldMap, vec: Any) -> None:
        self._map = fields
        self._vec = vec

    def __getitem__(self, name: str) -> Any:
        return self._vec[self._map[name]]

    def get(self, *names: str) -> tuple[Any, ...]:
        """Several entries at once, in the order asked: ``k_y, v_y = gp.get("k_y", "v_y_max")``."""
        return tuple(self._vec[self._map[n]] for n in names)
