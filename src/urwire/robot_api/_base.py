"""What the blocking and the asyncio Robot API clients share: addresses, versions, errors."""

from __future__ import annotations

from collections.abc import Callable, Generator
from pathlib import Path
from typing import Any, Concatenate, ParamSpec, TypeVar, overload

import httpx

from urwire import errors
from urwire.enums import OperationalMode, ProgramState, RobotMode, SafetyMode
from urwire.procedure import Clock, Sleep, polling
from urwire.robot_api import protocol as proto
from urwire.twin import Declared, Preset, presets

T = TypeVar("T")
P = ParamSpec("P")
Procedure = Generator[proto.Call[Any] | Sleep | Clock, Any, T]

DEFAULT_TIMEOUT = 10.0
POLL_INTERVAL = 0.05  # seconds between the state polls of wait=True
DEFAULT_WAIT = 30.0  # seconds wait=True waits when the caller gives no timeout

# The program state each program action leads to (what wait=True waits for).
_REACHES = {
    proto.ProgramAction.PLAY: ProgramState.PLAYING,
    proto.ProgramAction.PAUSE: ProgramState.PAUSED,
    proto.ProgramAction.RESUME: ProgramState.PLAYING,
    proto.ProgramAction.STOP: ProgramState.STOPPED,
}


class RobotAPIBase:
    """Host, port and the API version learnt from ``/openapi.json``."""

    def __init__(
        self, host: str, port: int = proto.DEFAULT_PORT, *, timeout: float = DEFAULT_TIMEOUT
    ):
        if timeout <= 0:
            raise errors.InvalidValueError(f"timeout must be > 0 s, got {timeout}")
        self.host = host
        self.port = port
        self.timeout = timeout
        self.api_version: proto.ApiVersion | None = None
        self._init_transport()

    def _init_transport(self) -> None:
        """Set up the transport's own state; called at the end of ``__init__``."""

    @property
    def base_url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}{proto.BASE_PATH}"

    def _where(self) -> str:
        return f"{proto.INTERFACE} at {self.host}:{self.port}"

    def _http_options(self) -> dict[str, Any]:
        return {
            "base_url": self.base_url,
            "follow_redirects": True,  # UR redirects moved endpoints to their new paths
            "timeout": httpx.Timeout(self.timeout),
            "trust_env": False,  # a robot on the cell network is never reached through a proxy
        }

    def _prepare(self, call: proto.Call[Any]) -> tuple[str, str, bytes, dict[str, str]]:
        if call.endpoint is not proto.OPENAPI:
            proto.check_available(call.endpoint, self.api_version)
        body, content_type = call.request.encode()
        headers = {"accept": "application/json"}
        if content_type is not None:
            headers["content-type"] = content_type
        return call.request.method, call.request.path, body, headers

    def _transport_error(self, call: proto.Call[Any], exc: httpx.HTTPError) -> errors.Error:
        if isinstance(exc, httpx.TimeoutException):
            return errors.TimeoutError(
                f"{self._where()}: no reply to {call.describe()} within {self.timeout} s"
            )
        if isinstance(exc, httpx.TooManyRedirects):
            return errors.RemoteProtocolError(f"{self._where()}: {call.describe()}: {exc}")
        return errors.ConnectionLostError(f"{self._where()}: {call.describe()} failed: {exc}")

    @staticmethod
    def _response(reply: httpx.Response) -> proto.Response:
        return proto.Response(
            reply.status_code, reply.content, reply.headers.get("content-type", "")
        )

    def _load_call(self, program: str) -> proto.Call[str]:
        return proto.load_program(program, self.api_version)

    def _wait_error(self, wait: proto.Wait[Any], budget: float, last: Any) -> errors.TimeoutError:
        shown = getattr(last, "name", last)
        return errors.TimeoutError(
            f"{self._where()}: {wait.description} not reached within {budget} s (last: {shown})"
        )


@overload
def declared(declaration: Callable[Concatenate[Any, P], proto.Call[T]]) -> Declared[P, T, T]: ...
@overload
def declared(declaration: Callable[Concatenate[Any, P], Procedure[T]]) -> Declared[P, T, T]: ...
def declared(declaration: Callable[Concatenate[Any, P], Any]) -> Declared[P, Any, Any]:
    """A method of both Robot API clients: one call, or a procedure of calls and waits."""
    return Declared(declaration)


# Robot state actions: what wait=True waits for after each, and the docstring of its method.
_SETTLED: dict[proto.RobotStateAction, proto.Wait[Any]] = {
    proto.RobotStateAction.POWER_ON: proto.wait_robot_mode(RobotMode.IDLE, RobotMode.RUNNING),
    proto.RobotStateAction.POWER_OFF: proto.wait_robot_mode(RobotMode.POWER_OFF),
    proto.RobotStateAction.BRAKE_RELEASE: proto.wait_robot_mode(RobotMode.RUNNING),
    proto.RobotStateAction.RESTART_SAFETY: proto.wait_robot_mode(RobotMode.POWER_OFF),
    proto.RobotStateAction.UNLOCK_PROTECTIVE_STOP: proto.wait_safety_normal(),
}
_CHANGES = {
    proto.RobotStateAction.POWER_ON: (
        "Power the arm on (brakes stay engaged); ``wait``: until the robot mode is IDLE."
    ),
    proto.RobotStateAction.POWER_OFF: (
        "Power the arm off; ``wait``: until the robot mode is POWER_OFF."
    ),
    proto.RobotStateAction.BRAKE_RELEASE: (
        "Release the brakes (the arm may move slightly); ``wait``: until RUNNING."
    ),
    proto.RobotStateAction.RESTART_SAFETY: (
        "Restart the safety system; ``wait``: until the robot mode is POWER_OFF."
    ),
    proto.RobotStateAction.UNLOCK_PROTECTIVE_STOP: (
        "Unlock a protective stop; ``wait``: until the safety mode is NORMAL."
    ),
}


def _change(
    self: RobotAPIMethods,
    action: proto.RobotStateAction,
    *,
    wait: bool = False,
    timeout: float | None = None,
) -> Procedure[None]:
    return self._acting(proto.robot_state(action), _SETTLED[action] if wait else None, timeout)


_changing = presets(_change, _CHANGES)


class RobotAPIMethods(RobotAPIBase):
    """The operations of both Robot API clients (blocking, and awaited on the asyncio one).

    Each returns a :class:`~urwire.robot_api.protocol.Call` or a procedure that yields calls,
    :class:`~urwire.procedure.Sleep` and :class:`~urwire.procedure.Clock`; the client's
    transport performs them.
    """

    def _acting(
        self, call: proto.Call[Any], wait: proto.Wait[Any] | None, timeout: float | None
    ) -> Procedure[None]:
        """Make ``call``, then wait for ``wait`` (where this API version can ask)."""
        yield call
        yield from self._settling(wait, timeout)

    def _settling(self, wait: proto.Wait[Any] | None, timeout: float | None) -> Procedure[None]:
        if wait is not None and wait.query.endpoint.available(self.api_version or proto.V_ANY):
            yield from self._waiting(wait, DEFAULT_WAIT if timeout is None else timeout)

    @staticmethod
    def _only(call: proto.Call[Any]) -> Procedure[None]:
        """Make ``call``; its result is not the method's."""
        yield call

    def _waiting(self, wait: proto.Wait[Any], timeout: float) -> Procedure[Any]:
        reached, value = yield from polling(wait.query, wait.accept, timeout, POLL_INTERVAL)
        if not reached:
            raise self._wait_error(wait, timeout, value)
        return value

    @declared
    def wait_for(self, wait: proto.Wait[Any], timeout: float) -> Procedure[Any]:
        """Poll ``wait.query`` until ``wait.accept`` takes its value; returns that value."""
        return self._waiting(wait, timeout)

    # -- robot state -------------------------------------------------------------------------

    power_on = _changing(proto.RobotStateAction.POWER_ON)
    power_off = _changing(proto.RobotStateAction.POWER_OFF)
    brake_release = _changing(proto.RobotStateAction.BRAKE_RELEASE)
    restart_safety = _changing(proto.RobotStateAction.RESTART_SAFETY)
    unlock_protective_stop = _changing(proto.RobotStateAction.UNLOCK_PROTECTIVE_STOP)

    @declared
    def robot_mode(self) -> proto.Call[RobotMode | str]:
        """The robot mode (text where the controller answers one urwire does not know)."""
        return proto.get_robot_mode()

    @declared
    def safety_mode(self) -> proto.Call[SafetyMode | str]:
        """The safety mode (text where the controller answers one urwire does not know)."""
        return proto.get_safety_mode()

    # -- programs ----------------------------------------------------------------------------

    @declared
    def load(
        self, program: str, *, wait: bool = False, timeout: float | None = None
    ) -> Procedure[str]:
        """Load a program by name (without ``.urpx``); ``wait``: until it shows as loaded."""
        name: str = yield self._load_call(program)
        yield from self._settling(proto.wait_loaded(program) if wait else None, timeout)
        return name

    @declared
    def loaded_program(self) -> proto.Call[str | None]:
        """The loaded program's name, or None."""
        return proto.get_loaded_program()

    @declared
    def program_state(self) -> proto.Call[ProgramState]:
        """The program state."""
        return proto.get_program_state()

    def _program(
        self, action: proto.ProgramAction, *, wait: bool = False, timeout: float | None = None
    ) -> Procedure[None]:
        target = proto.wait_program_state(_REACHES[action]) if wait else None
        return self._acting(proto.program_action(action), target, timeout)

    play = Preset(
        _program, proto.ProgramAction.PLAY, "Play the loaded program; ``wait``: until PLAYING."
    )
    pause = Preset(
        _program, proto.ProgramAction.PAUSE, "Pause the program; ``wait``: until PAUSED."
    )
    resume = Preset(
        _program, proto.ProgramAction.RESUME, "Resume a paused program; ``wait``: until PLAYING."
    )
    stop = Preset(_program, proto.ProgramAction.STOP, "Stop the program; ``wait``: until STOPPED.")

    # -- modes -------------------------------------------------------------------------------

    @declared
    def control_mode(self) -> proto.Call[proto.ControlMode]:
        """Local or remote control."""
        return proto.get_control_mode()

    @declared
    def is_in_remote_control(self) -> Procedure[bool]:
        """Whether the controller is in remote control."""
        return (yield proto.get_control_mode()) is proto.ControlMode.REMOTE

    @declared
    def operational_mode(self) -> proto.Call[OperationalMode]:
        """The operational mode (manual or automatic)."""
        return proto.get_operational_mode()

    # -- program files -----------------------------------------------------------------------

    @declared
    def programs(self) -> proto.Call[list[proto.ProgramInfo]]:
        """The programs on the controller."""
        return proto.list_programs()

    @declared
    def upload_program(
        self, source: str | Path | bytes, filename: str | None = None, *, replace: bool = False
    ) -> proto.Call[str]:
        """Upload a ``.urpx`` (a path, or bytes with ``filename``); returns the program name."""
        content, name = _file(source, filename)
        return proto.upload_program(name, content, replace=replace)

    @declared
    def download_program(
        self, name: str, destination: str | Path | None = None
    ) -> Procedure[bytes]:
        """The program file's bytes; also written to ``destination`` when given."""
        content: bytes = yield proto.download_program(name)
        if destination is not None:
            Path(destination).write_bytes(content)
        return content

    # -- PolyScope X 10.14 (Robot API 5.0.107) -----------------------------------------------

    @declared
    def popup(self, message: str, title: str = "") -> Procedure[None]:
        """Show a popup on the teach pendant."""
        return self._only(proto.show_popup(message, title))

    @declared
    def close_popup(self) -> Procedure[None]:
        """Close the popup."""
        return self._only(proto.close_popup())

    @declared
    def close_safety_popup(self) -> Procedure[None]:
        """Close the safety popup."""
        return self._only(proto.close_safety_popup())

    @declared
    def versions(self) -> proto.Call[proto.SoftwareVersions]:
        """The controller's software versions."""
        return proto.get_versions()

    @declared
    def information(self) -> proto.Call[proto.RobotInformation]:
        """The robot's identity (model, serial number, ...)."""
        return proto.get_information()

    @declared
    def add_log(self, message: str) -> Procedure[None]:
        """Add a line to the controller's log."""
        return self._only(proto.add_log(message))

    @declared
    def shutdown(self) -> Procedure[None]:
        """Shut the controller down."""
        return self._only(proto.shutdown())


def _file(source: str | Path | bytes, filename: str | None) -> tuple[bytes, str]:
    if isinstance(source, bytes):
        if not filename:
            raise ValueError("uploading bytes needs a filename (e.g. 'pick.urpx')")
        return source, filename
    path = Path(source)
    return path.read_bytes(), filename or path.name
