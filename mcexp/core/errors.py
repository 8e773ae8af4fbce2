"""The error a core class raises for a bad constructor argument.

The message is one line, ``name=value: must be <what is accepted>``, and ``field`` names the
argument, so that a caller that took the argument from a config key (``policy.n_basis``,
``optimizer.popsize``) can name the key: the class's own check is the one place that checks
the value.
"""

from __future__ import annotations

__all__ = ["ParamError"]


class ParamError(ValueError):
    """``field=value: must be accepted``, in one line; ``field`` and ``value`` kept apart."""

    def __init__(self, field: str, value, accepted: str):
        super().__init__(f"{field}={value!r}: must be {accepted}")
        self.field, self.value = field, value
