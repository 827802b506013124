"""The scenario error: one message naming the key, the value and what is allowed."""

from __future__ import annotations

from adcs_opt.errors import AdcsOptError


class ScenarioError(AdcsOptError):
    """A scenario value is missing, unknown, of the wrong type or not physical.

    Attributes ``key`` (dotted path, e.g. ``orbit.eccentricity``), ``value`` and ``allowed``.
    """

    def __init__(self, key: str, value: object, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        shown = "<missing>" if value is _MISSING else repr(value)
        if len(shown) > 120:
            shown = shown[:117] + "..."
        super().__init__(f"scenario key '{key}': got {shown}; {allowed}")


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()
MISSING = _MISSING
