"""The one exception of deltaest: :class:`Error`, a ``ValueError`` that says where and why."""

from __future__ import annotations

from typing import Any


class Error(ValueError):
    """A bad configuration value, argument or scenario.

    ``field`` is the user's own path of the value at fault (``"akf.n_r"``, ``"robot.la"``,
    ``"controller.kp"``, ``"sensors.accel_noise_var"``) or the argument's name (``"z"``), None
    where no single value is at fault. ``status`` is the :class:`deltaest.Status` behind the
    error (``Status.INVALID_CONFIG`` for a configuration value, ``Status.UNREACHABLE`` for a
    pose out of reach, ...), None where there is none. The message names the value too.

    >>> import deltaest as de
    >>> try:
    ...     de.Scenario({"akf": {"n_r": 1}})
    ... except de.Error as e:
    ...     print(e.field)
    akf.n_r
    """

    def __init__(self, message: str, field: str | None = None, status: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.status = status

    def under(self, prefix: str) -> Error:
        """The same error, its field ``prefix.field`` (the message renamed alike)."""
        message = str(self)
        if self.field is None:
            return type(self)(f"{prefix}: {message}", prefix, self.status)
        field = f"{prefix}.{self.field}"
        if message.startswith(self.field):
            message = field + message[len(self.field) :]
        else:
            message = f"{field}: {message}"
        return type(self)(message, field, self.status)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (str(self), self.field, self.status))
