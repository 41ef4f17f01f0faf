"""``ControlClient``: move the arm from Python, blocking.

It sends urwire's control script over the primary interface, then talks to it through RTDE
registers (see :mod:`urwire.control.protocol`). Every wait is bounded; problems are raised as
the errors of :mod:`urwire.errors` (``MoveInterruptedError``, ``ControlScriptError``, ...).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

from urwire import errors
from urwire.client_base import detach
from urwire.connection import ConnectOnEnter
from urwire.control import commands as specs
from urwire.control import session
from urwire.control.commands import Spec
from urwire.control.core import CyclePacer, Tick
from urwire.control.methods import ControlMethods, Halt, Motion
from urwire.control.move import Move
from urwire.control.protocol import (
    Command,
    Feedback,
)
from urwire.control.session import Call, Listen, NextPackage, Open, Procedure
from urwire.dashboard.client import DashboardClient
from urwire.primary.client import MessageStream, PrimaryClient
from urwire.primary.messages import ErrorCodeMessage, KeyMessage, RuntimeExceptionMessage
from urwire.procedure import drive
from urwire.rtde.client import RTDEClient
from urwire.rtde.recipe import DataPackage
from urwire.twin import Blocking

__all__ = ["ControlClient", "Move"]

logger = logging.getLogger("urwire.control")

T = TypeVar("T")

UNLOCK_WAIT = 5.0  # the controller refuses to unlock a protective stop within 5 s of it
MESSAGE_POLL = 0.02  # seconds between looks at the primary interface's messages


class ControlClient(ControlMethods, Blocking, ConnectOnEnter):
    """Moves a UR arm through urwire's control script.

    >>> with ControlClient("192.168.1.10") as control:          # doctest: +SKIP
    ...     control.move_j([0, -1.57, 1.57, -1.57, -1.57, 0])
    ...     for tick in control.cycles(500):
    ...         control.servo_j(next_target(tick.actual_q))

    The arguments are those of :class:`~urwire.control.session.ControlBase`: ``registers``
    ``"upper"`` (24-47, the default) or ``"lower"`` (0-23). The robot must be powered on with
    brakes released (this client never does either).
    """

    def _init_transport(self) -> None:
        self._lock = threading.RLock()
        self._rtde: RTDEClient | None = None
        self._primary: PrimaryClient | None = None
        self._dashboard: DashboardClient | None = None
        self._messages: MessageStream[Any] | None = None
        self._last_poll = 0.0
        self._keepalive: threading.Thread | None = None
        self._closing = threading.Event()
        self._performers: dict[type, Callable[[Any], Any]] = {
            Call: self._call,
            Open: self._open,
            NextPackage: self._next_package,
            session.Refresh: self._take_arrived,
            Listen: self._listen,
            session.Sleep: lambda request: time.sleep(request.seconds),
            session.Pause: lambda request: self._pause(request.seconds),
            session.Clock: lambda _: time.monotonic(),
        }

    # -- lifecycle ----------------------------------------------------------------------------

    @property
    def state(self) -> DataPackage:
        """The newest RTDE package (robot state and the script's registers)."""
        self._refresh()
        package = self._core.package
        assert package is not None
        return package

    def connect(self) -> None:
        """Connect, check the robot can be controlled, and send the control script."""
        with self._lock:
            self._closing.clear()
            try:
                self._drive(self._connecting())
            except BaseException:
                self._close_clients()
                raise
            self._keepalive = threading.Thread(
                target=self._keep_alive, name=f"urwire-control-{self.host}", daemon=True
            )
            self._keepalive.start()

    def close(self) -> None:
        """Stop the script (unless told not to) and the background work, close the connections."""
        self._closing.set()
        keepalive, self._keepalive = self._keepalive, None
        if keepalive is not None:
            keepalive.join(self.timeout)
        with self._lock:
            if self._core.settings.stop_script_on_close and self._rtde is not None:
                self._stop_script_quietly()
            self._close_clients()

    def _stop_script_quietly(self) -> None:
        """End the control script on close: by command (acknowledged), else ``stop program``."""
        try:
            self._refresh()
            if self._core.script_error() is not None:
                return  # not ours any more: leave whatever runs alone
            self._run(specs.simple(Command.STOP_SCRIPT))
        except (errors.Error, OSError) as exc:
            logger.debug("stopping the control script by command failed: %s", exc)
            if self._primary is not None and self._core.script_error() is None:
                with contextlib.suppress(errors.Error, OSError):
                    self._primary.stop_program()

    def _close_clients(self) -> None:
        for client in detach(self, ("_messages", "_rtde", "_primary", "_dashboard")):
            with contextlib.suppress(Exception):
                client.close()

    def _dashboard_client(self) -> DashboardClient:
        if self._dashboard is None:
            port = self.dashboard_port
            if port is None:
                raise errors.NotConnectedError("no dashboard port was given (dashboard_port=None)")
            client = DashboardClient(self.host, port, timeout=self.timeout)
            client.connect()
            self._dashboard = client
        return self._dashboard

    def reupload(self) -> None:
        """Send the control script (again) and wait until it runs; a running one is replaced."""
        with self._lock:
            self._drive(self._uploading())

    def _primary_client(self) -> PrimaryClient:
        return self._required(self._primary)

    def _rtde_client(self) -> RTDEClient:
        return self._required(self._rtde)

    def recover(self, timeout: float = 15.0) -> None:
        """After a stop: close the safety popup, unlock a protective stop, send the script.

        Waits for the controller's rule that a protective stop unlocks 5 s after it happened.
        It never powers on or releases brakes: a robot that is not RUNNING raises.
        """
        with self._lock:
            self._drive(self._recovering(timeout))

    @property
    def step_time(self) -> float:
        """The controller's control period [s], as the script reads it."""
        return self._drive_locked(self._step_timing())

    def cycles(self, frequency: float = 500.0, *, limit: int | None = None) -> Iterator[Tick]:
        """Pace a loop on the controller's own RTDE packages: one :class:`Tick` per period.

        Each tick carries the package that started the period. When the loop body takes longer
        than a period, the missed packages are skipped and counted (``tick.late``,
        ``tick.overruns``). ``limit``: stop after that many ticks.
        """
        pacer = CyclePacer(self.frequency, frequency)
        rtde = self._rtde_client()
        core = self._core
        yielded_at = 0.0
        slow = pacer.backlog_after
        while limit is None or pacer.index < limit:
            with self._lock:
                if pacer.last is None or time.monotonic() - yielded_at >= slow:
                    # The newest package: a backlog (the body overran) is skipped, not replayed.
                    package = rtde.receive_latest(self.timeout)
                else:
                    package = rtde.receive(self.timeout)  # the next one: cheaper, in order
                core.absorb(package)
                while not pacer.due(package):
                    package = rtde.receive(self.timeout)
                    core.absorb(package)
                tick = pacer.tick(package)
                self._check_stream()
                self._beat_if_quiet()
            yielded_at = time.monotonic()
            yield tick

    # -- internals -------------------------------------------------------------------------------

    def _drive(self, procedure: Procedure[T]) -> T:
        """Perform a procedure's requests (see :mod:`urwire.control.session`)."""
        performers = self._performers
        return drive(procedure, lambda request: performers[type(request)](request))

    def _call(self, request: Call) -> Any:
        target: Any = self._dashboard_client() if request.target == "dashboard" else None
        if request.target == "rtde":
            target = self._rtde_client()
        elif request.target == "primary":
            target = self._primary_client()
        return getattr(target, request.method)(*request.args, **request.kwargs)

    def _open(self, request: Open) -> None:
        if request.target == "rtde":
            rtde = RTDEClient(self.host, self.rtde_port, timeout=self.timeout)
            rtde.connect()
            self._rtde = rtde
        else:
            primary = PrimaryClient(self.host, self.primary_port, timeout=self.timeout)
            primary.connect()
            self._primary = primary

    def _next_package(self, request: NextPackage) -> None:
        self._core.absorb(self._rtde_client().receive(request.timeout))
        self._beat_if_quiet()

    def _listen(self, request: Listen) -> None:
        if self._messages is not None:
            self._messages.close()
        self._messages = self._primary_client().messages(
            timeout=0.0, kind=(KeyMessage, RuntimeExceptionMessage, ErrorCodeMessage)
        )

    def _drive_locked(self, procedure: Procedure[T]) -> T:
        with self._lock:
            return self._drive(procedure)

    def _run(self, spec: Spec) -> Feedback:
        """Send a command and wait for its acknowledgement (and completion, if immediate)."""
        return self._drive_locked(self._feedback(spec))

    def _move(self, motion: Motion) -> Move:
        """Send a motion; with ``wait``, return once it has ended."""
        spec = motion.spec
        with self._lock:
            seq, _ = self._drive(self._acknowledging(spec, spec.name))
            for point in motion.then:
                self._run(point)
            move = Move(self, spec, seq)
            if motion.wait:
                self._drive(self._finishing(spec, seq, motion.timeout))
            return move

    def _halt(self, halt: Halt) -> None:
        self._move(Motion(halt.spec, True, None))

    def _wait_motion(self, move: Move, timeout: float | None) -> None:
        with self._lock:
            self._drive(self._finishing(move.spec, move.seq, timeout))

    def _stream(self, command: Command, floats: tuple[float, ...]) -> None:
        with self._lock:
            core = self._core
            error = core.stream_error(command.name.lower())
            if error is not None:
                raise error
            recipe = self._stream_recipe
            assert recipe is not None
            self._rtde_client().send(recipe, core.session.encode_stream(command, floats))
            self._last_send = time.monotonic()

    def _check_stream(self) -> None:
        self._poll_messages()
        error = self._core.watchdog_error() or self._core.problem()
        if error is not None:
            self._drive(self._raising_explained(error))

    def _beat_if_quiet(self) -> None:
        now = time.monotonic()
        interval = self._core.beat_interval
        if now - self._last_send >= interval and not self._core.session.streaming:
            recipe = self._beat_recipe
            assert recipe is not None
            self._rtde_client().send(recipe, self._core.session.beat())
            self._last_send = now

    def _refresh(self, force: bool = False) -> None:
        """Take the packages that arrived (the newest is the state; wait if none yet) and the
        robot messages."""
        with self._lock:
            rtde = self._rtde_client()
            self._core.absorb(rtde.receive_latest(self.timeout))
            self._poll_messages(force)

    def _take_arrived(self, request: session.Refresh) -> None:
        if request.packages:
            self._refresh(request.force)
        else:
            self._poll_messages(request.force)

    def _poll_messages(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last_poll < MESSAGE_POLL:
            return
        self._last_poll = now
        stream = self._messages
        if stream is None:
            return
        while True:
            try:
                message = next(stream)
            except (errors.TimeoutError, StopIteration):
                return
            self._core.message(message)

    def _keep_alive(self) -> None:
        """Send heartbeats while the user's thread is elsewhere (not while streaming)."""
        interval = self._core.beat_interval
        while not self._closing.wait(interval):
            if not self._lock.acquire(blocking=False):
                continue
            try:
                if self._rtde is None or self._core.session.streaming:
                    continue
                if time.monotonic() - self._last_send >= interval:
                    self._rtde.receive_latest(self.timeout)
                    self._beat_if_quiet()
            except errors.Error as exc:
                logger.debug("control keep-alive: %s", exc)
            finally:
                self._lock.release()

    def _pause(self, seconds: float) -> None:
        """Wait while reading packages (so the stream does not back up) and beating."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self._core.absorb(self._rtde_client().receive(self.timeout))
            self._beat_if_quiet()
