"""The one error hierarchy: everything urwire raises derives from :class:`Error`."""

from __future__ import annotations

import builtins
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


class Error(Exception):
    """Base class of every error urwire raises."""


class ProtocolError(Error):
    """The bytes on the wire violate the protocol."""


class RemoteProtocolError(ProtocolError):
    """The peer sent something that is not valid for the protocol."""


class LocalProtocolError(ProtocolError):
    """We were asked to send something the protocol does not allow in this state."""


class TimeoutError(Error, builtins.TimeoutError):
    """A blocking operation did not complete in time; the message says what it waited for."""


class ConnectionLostError(Error, builtins.ConnectionError):
    """The connection was closed or broke while it was in use."""


class NotConnectedError(Error):
    """An operation needs a connection that is not open."""


class InvalidValueError(Error, ValueError):
    """A value given by the caller is out of range or of the wrong type."""


class VersionError(Error):
    """A feature is not available on the connected controller version."""


# RTDE field errors ---------------------------------------------------------------------------


class FieldError(Error):
    """A problem with one or more RTDE field names."""

    def __init__(self, message: str, fields: Sequence[str]) -> None:
        super().__init__(message)
        self.fields: tuple[str, ...] = tuple(fields)


class UnknownFieldError(FieldError, KeyError):
    """The name is not an RTDE field of that direction."""

    def __init__(self, name: str, suggestions: Iterable[str] = (), direction: str = "") -> None:
        self.suggestions = tuple(suggestions)
        kind = {"in": "input ", "out": "output "}.get(
            direction, f"{direction} " if direction else ""
        )
        message = f"{name!r} is not an RTDE {kind}field"
        if self.suggestions:
            message += ": did you mean " + " or ".join(self.suggestions) + "?"
        super().__init__(message, [name])

    def __str__(self) -> str:  # KeyError would add quotes around the message
        return str(self.args[0])


class FieldNotAvailableError(FieldError, VersionError):
    """The field exists but not on the connected controller's version or series."""

    def __init__(self, name: str, introduced: str | None, controller: str) -> None:
        self.introduced = introduced
        self.controller = controller
        if introduced is None:
            message = (
                f"{name!r} is not available on this controller series (controller is {controller})"
            )
        else:
            message = f"{name!r} was introduced in {introduced}; the controller is {controller}"
        super().__init__(message, [name])


class FieldNotFoundError(FieldError):
    """The controller answered NOT_FOUND for these fields."""

    def __init__(self, fields: Sequence[str]) -> None:
        super().__init__(
            "the controller does not know these fields (NOT_FOUND): " + ", ".join(fields), fields
        )


REGISTER_HINT = (
    "registers 0-23 are often owned by a fieldbus (EtherNet/IP, PROFINET, MODBUS); use 24-47"
)


class FieldInUseError(FieldError):
    """The controller answered IN_USE: another client or a fieldbus controls these inputs."""

    def __init__(self, fields: Sequence[str], hint: str | None = None) -> None:
        if hint is None and any(_is_low_register(name) for name in fields):
            hint = REGISTER_HINT
        self.hint = hint
        message = "these inputs are controlled by another RTDE client or a fieldbus (IN_USE): "
        message += ", ".join(fields)
        if hint:
            message += f" ({hint})"
        super().__init__(message, fields)


def _is_low_register(name: str) -> bool:
    for prefix in ("input_int_register_", "input_double_register_"):
        if name.startswith(prefix):
            suffix = name[len(prefix) :]
            return suffix.isdigit() and int(suffix) < 24
    return False


class SetupError(Error):
    """The controller refused a setup request."""


@dataclass(eq=False, repr=False)
class DashboardError(Error):
    """The dashboard server answered a command with a failure."""

    command: str
    reply: str

    def __post_init__(self) -> None:
        super().__init__(f"dashboard server refused {self.command!r}: {self.reply}")


class ScriptError(Error):
    """A URScript program failed to start or raised a runtime exception."""


class MissingDependencyError(Error, ImportError):
    """An optional dependency needed for this feature is not installed; the message says how."""


@dataclass(eq=False, repr=False)
class RobotAPIError(Error):
    """The PolyScope X Robot API refused a request; the message says which one and why."""

    operation: str
    status: int
    reason: str

    def __post_init__(self) -> None:
        super().__init__(f"Robot API refused {self.operation} (HTTP {self.status}): {self.reason}")


class RobotAPIVersionError(VersionError):
    """The controller's Robot API version does not have the endpoint asked for."""


@dataclass(eq=False, repr=False)
class InterpreterError(Error):
    """Interpreter mode (port 30020) discarded a statement; the message carries its reason."""

    statement: str
    reason: str

    def __post_init__(self) -> None:
        super().__init__(f"interpreter mode discarded {self.statement!r}: {self.reason}")


# Moving the robot (urwire.control) ---------------------------------------------------------------


class ControlError(Error):
    """A problem moving the robot with :mod:`urwire.control`."""


class NotInRemoteControlError(ControlError):
    """The controller is in local control: it does not accept programs from the network."""


class RobotNotReadyError(ControlError):
    """The robot cannot move: not RUNNING (powered, brakes released) or in a safety stop."""

    def __init__(self, message: str, robot_mode: int, safety_mode: int) -> None:
        super().__init__(message)
        self.robot_mode = robot_mode
        self.safety_mode = safety_mode


class MoveInterruptedError(ControlError):
    """A protective stop, e-stop or other safety event stopped the arm during a command."""

    def __init__(self, message: str, safety_mode: int, robot_mode: int) -> None:
        super().__init__(message)
        self.safety_mode = safety_mode
        self.robot_mode = robot_mode


class ControlScriptError(ControlError, ScriptError):
    """The control script is not running: it failed, was stopped or replaced by another program.

    ``text``, ``line`` and ``column`` are the controller's runtime exception, when it sent one.
    """

    def __init__(
        self,
        message: str,
        text: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        super().__init__(message)
        self.text = text
        self.line = line
        self.column = column


class UnreachableError(ControlError, InvalidValueError):
    """The controller's inverse kinematics found no joint positions for the target."""

    def __init__(self, message: str, target: Sequence[float] = ()) -> None:
        super().__init__(message)
        self.target = tuple(target)


class WatchdogError(ControlError):
    """The control script stopped the arm because the client went quiet for too long."""


class ControlRegistersInUseError(FieldInUseError, ControlError):
    """A register the control script needs is controlled by another RTDE client or a fieldbus."""
