"""What an RTDE client remembers between connections, and the policy both clients share.

The blocking and asyncio clients only move bytes. :class:`ClientSession` holds the rest: the
setup to repeat after a reconnect, the input values held per recipe, the package queue, the text
message log and the gap accounting. Multi-step exchanges (the handshake, a setup, the replay after
a reconnect) are *procedures*: generators that yield a :class:`Request` and are sent its reply, so
one piece of code drives both transports. :class:`RTDEBase` is the clients' common part that does
no I/O: their settings and the session's state as properties.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Generator, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

from urwire import errors
from urwire.client_base import ClientBase
from urwire.forwarding import Forwarded
from urwire.rtde.packets import MessageLevel, TextMessage
from urwire.rtde.protocol import (
    NEED_DATA,
    SUPPORTED_PROTOCOL_VERSIONS,
    ClientConnection,
    ClientEvent,
    ControllerVersionReceived,
    InputsConfigured,
    OutputsConfigured,
    Paused,
    ProtocolVersionAccepted,
    Started,
    _NeedData,
)
from urwire.rtde.recipe import DataPackage, InputRecipe, OutputRecipe, field_names
from urwire.version import ControllerVersion

logger = logging.getLogger("urwire.rtde")

_LOG_LEVELS = {
    MessageLevel.EXCEPTION: logging.ERROR,
    MessageLevel.ERROR: logging.ERROR,
    MessageLevel.WARNING: logging.WARNING,
    MessageLevel.INFO: logging.INFO,
}

RTDE_PORT = 30004
DEFAULT_TIMEOUT = 5.0
DEFAULT_MESSAGE_LOG = 200
DEFAULT_RECONNECT_TIMEOUT = 30.0

# Errors after which a reconnect attempt is worth repeating. IN_USE is among them: a controller
# may not have released the inputs of the broken connection yet.
RETRIABLE = (errors.ConnectionLostError, errors.TimeoutError, errors.FieldInUseError)

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Request:
    """One step of a procedure: bytes to send and the kind of reply to wait for."""

    data: bytes
    reply: type
    what: str


Procedure = Generator[Request, Any, T]
"""A generator yielding requests; the transport sends each its reply; its return is the result."""


@dataclass(frozen=True, slots=True)
class Gap:
    """Packages missed while the connection was down, measured from ``timestamp``."""

    last_timestamp: float | None
    resumed_timestamp: float | None
    missed_packages: int | None
    downtime: float  # wall-clock seconds between losing and regaining the connection


@dataclass
class SetupRecord:
    """The setup to repeat after a reconnect, in the order it was made."""

    output_names: tuple[str, ...] | None = None
    output_frequency: float | None = None
    inputs: list[InputRecipe] = field(default_factory=list)
    started: bool = False


class MessageLog:
    """A bounded log of the controller's text messages, also passed to ``logging``."""

    def __init__(self, size: int = DEFAULT_MESSAGE_LOG) -> None:
        self.messages: deque[TextMessage] = deque(maxlen=size)

    def add(self, message: TextMessage) -> None:
        self.messages.append(message)
        level = _LOG_LEVELS.get(message.level, logging.INFO)  # type: ignore[call-overload]
        logger.log(
            level, "controller %s from %r: %s", message.level_name, message.source, message.message
        )


class Backoff:
    """Delays between reconnect attempts: doubling up to ``maximum``, within a time budget."""

    def __init__(
        self, budget: float, now: float, first: float = 0.05, maximum: float = 2.0
    ) -> None:
        self.started = now
        self.deadline = now + budget
        self.budget = budget
        self._delay = first
        self._maximum = maximum

    def next_delay(self, now: float, failure: BaseException, where: str) -> float:
        """The wait before the next attempt; ``ConnectionLostError`` once the budget is spent."""
        delay = self._delay
        if now + delay > self.deadline:
            raise errors.ConnectionLostError(
                f"RTDE connection to {where} lost and not re-established within "
                f"{self.budget:g} s: {failure}"
            ) from failure
        self._delay = min(delay * 2, self._maximum)
        return delay


class ClientSession:
    """One RTDE client's state and policy; the transport feeds it bytes, drives its procedures."""

    def __init__(
        self, preferred_protocol: int = 2, message_log_size: int = DEFAULT_MESSAGE_LOG
    ) -> None:
        if preferred_protocol not in SUPPORTED_PROTOCOL_VERSIONS:
            raise errors.InvalidValueError(
                f"RTDE protocol version must be one of {SUPPORTED_PROTOCOL_VERSIONS}, "
                f"not {preferred_protocol!r}"
            )
        self.preferred_protocol = preferred_protocol
        self.conn = ClientConnection()
        self.setup = SetupRecord()
        self.log = MessageLog(message_log_size)
        self.queue: deque[DataPackage] = deque()
        self.gaps: list[Gap] = []
        self.skipped = 0
        self._held: dict[int, tuple[InputRecipe, dict[str, Any]]] = {}
        self._last_package: DataPackage | None = None  # for the gap accounting of a reconnect
        self._outage: _Outage | None = None

    # -- connections -----------------------------------------------------------------------

    def new_connection(self) -> None:
        """Forget the state of the previous connection (not the setup record or held values)."""
        self.conn = ClientConnection()

    def reset(self) -> None:
        """Start afresh (a ``connect()``): no setup to repeat, nothing queued or held."""
        self.setup = SetupRecord()
        self.queue.clear()
        self._held.clear()
        self._last_package = None
        self._outage = None

    # -- procedures ------------------------------------------------------------------------

    def handshake(self) -> Procedure[ControllerVersion]:
        """Negotiate the protocol version (preferred, then lower ones) and read the version."""
        conn = self.conn
        for version in range(self.preferred_protocol, 0, -1):
            reply = yield Request(
                conn.request_protocol_version(version),
                ProtocolVersionAccepted,
                f"REQUEST_PROTOCOL_VERSION {version}",
            )
            if _expect(reply, ProtocolVersionAccepted).accepted:
                break
            logger.info("the controller refused RTDE protocol version %d", version)
        else:
            raise errors.SetupError("the controller accepted no RTDE protocol version")
        reply = yield Request(
            conn.get_controller_version(), ControllerVersionReceived, "GET_URCONTROL_VERSION"
        )
        return _expect(reply, ControllerVersionReceived).version

    def setup_outputs(
        self, names: Iterable[str], frequency: float | None = None
    ) -> Procedure[OutputRecipe]:
        wanted = field_names(names)
        recipe = yield from self._outputs(wanted, frequency)
        self.setup.output_names = wanted
        self.setup.output_frequency = frequency
        self._last_package = None
        return recipe

    def setup_inputs(self, names: Iterable[str]) -> Procedure[InputRecipe]:
        recipe = yield from self._inputs(field_names(names))
        self.setup.inputs.append(recipe)
        return recipe

    def start(self) -> Procedure[None]:
        yield from self._start()
        self.setup.started = True

    def pause(self) -> Procedure[None]:
        reply = yield Request(self.conn.pause(), Paused, "PAUSE")
        if not _expect(reply, Paused).accepted:
            raise errors.SetupError("the controller refused PAUSE")
        self.setup.started = False

    def restore(self) -> Procedure[None]:
        """Repeat the whole setup on a new connection: handshake, recipes (same objects), start.

        The record is only read, so a failed attempt can simply be run again.
        """
        record = self.setup
        if self._outage is None:  # a repeated attempt keeps measuring from the first
            last = self._last_package
            self._outage = _Outage(_timestamp(last) if last is not None else None)
        yield from self.handshake()
        if record.output_names is not None:
            yield from self._outputs(record.output_names, record.output_frequency)
        for old in record.inputs:
            new = yield from self._inputs(old.names)
            self._adopt(old, new)
        if record.started:
            yield from self._start()

    def _outputs(self, names: tuple[str, ...], frequency: float | None) -> Procedure[OutputRecipe]:
        conn = self.conn
        if frequency is not None and conn.protocol_version < 2:
            logger.warning(
                "RTDE protocol v1 cannot set an output frequency; "
                "the controller sends at its maximum rate"
            )
        if frequency is None and conn.controller_version is not None:
            frequency = conn.controller_version.max_frequency
        data = conn.setup_outputs(names, frequency)
        reply = yield Request(data, OutputsConfigured, "SETUP_OUTPUTS")
        return _expect(reply, OutputsConfigured).raise_for_failure()

    def _inputs(self, names: tuple[str, ...]) -> Procedure[InputRecipe]:
        reply = yield Request(self.conn.setup_inputs(names), InputsConfigured, "SETUP_INPUTS")
        return _expect(reply, InputsConfigured).raise_for_failure()

    def _start(self) -> Procedure[None]:
        reply = yield Request(self.conn.start(), Started, "START")
        if not _expect(reply, Started).accepted:
            raise errors.SetupError("the controller refused START (is an output recipe set up?)")

    def _adopt(self, old: InputRecipe, new: InputRecipe) -> None:
        """Keep a user's recipe object valid after a reconnect gave it a new id."""
        if old.types != new.types:
            raise errors.SetupError(
                f"after reconnecting, input recipe {', '.join(old.names)} has types "
                f"{', '.join(new.types)} instead of {', '.join(old.types)}"
            )
        assert new.recipe_id is not None
        old.recipe_id = new.recipe_id
        self.conn.input_recipes[new.recipe_id] = old

    # -- events ----------------------------------------------------------------------------

    def pull(self) -> ClientEvent | None:
        """The next buffered event, or None when more bytes are needed.

        A ``RemoteProtocolError`` from here ends the connection in both clients: the stream may
        be out of sync, and the recipes the controller holds are no longer certain.
        """
        event = self.conn.next_event()
        if event is NEED_DATA:
            return None
        if isinstance(event, DataPackage):
            self._last_package = event
            if self._outage is not None:
                self._received(event)
        return event  # type: ignore[return-value]

    def absorb(self, event: ClientEvent) -> None:
        """File an event no request waits for: queue a package, log a message, drop a late reply."""
        if isinstance(event, DataPackage):
            self.queue.append(event)
        elif isinstance(event, TextMessage):
            self.log.add(event)
        else:
            logger.debug("ignoring a late reply: %r", event)

    def receive_package(self, data: bytes) -> DataPackage | None:
        """Feed received bytes; then the next package in order, or None if none is complete.

        The blocking transport's hot path: one call per ``recv``.
        """
        if self.queue:
            self.conn.receive_data(data)
            return self.queue.popleft()
        event = self.conn.receive_event(data)
        if isinstance(event, DataPackage):
            self._last_package = event
            if self._outage is not None:
                self._received(event)
            return event
        return self.after_event(event)

    def after_event(self, event: ClientEvent | _NeedData) -> DataPackage | None:
        """File a non-package event the transport pulled itself; then the next package, if any."""
        if event is not NEED_DATA:
            self.absorb(event)  # type: ignore[arg-type]
        return self.next_package()

    def next_package(self) -> DataPackage | None:
        """The next package in order (queued first, then buffered), or None if none is complete."""
        if self.queue:
            return self.queue.popleft()
        while True:
            event = self.conn.next_event()
            if isinstance(event, DataPackage):  # the hot path: what pull() does, inline
                self._last_package = event
                if self._outage is not None:
                    self._received(event)
                return event
            if event is NEED_DATA:
                return None
            self.absorb(event)  # type: ignore[arg-type]

    def next_reply(self, kind: type) -> ClientEvent | None:
        """The next buffered event of ``kind``, absorbing others; None if none is complete."""
        while True:
            event = self.pull()
            if event is None or isinstance(event, kind):
                return event
            self.absorb(event)

    def absorb_buffered(self) -> None:
        """Queue every complete package (and file every message) already buffered."""
        while True:
            event = self.pull()
            if event is None:
                return
            self.absorb(event)

    def latest_package(self) -> DataPackage | None:
        """The newest queued package; the older ones are dropped and counted in :attr:`skipped`."""
        if not self.queue:
            return None
        newest = self.queue.pop()
        self.skipped += len(self.queue)
        self.queue.clear()
        return newest

    def _received(self, package: DataPackage) -> None:
        """The first package after a reconnect closes the gap it measures."""
        outage = self._outage
        if outage is not None and not outage.resumed:
            outage.resumed = True
            outage.resumed_timestamp = _timestamp(package)
            self._close_gap()

    # -- inputs ----------------------------------------------------------------------------

    def input_package(
        self, recipe: InputRecipe, values: Mapping[str, Any] | None, fields: Mapping[str, Any]
    ) -> bytes:
        """Encode an input package: fields not given keep their held value, masks default to 0.

        Masks are never held, so an old mask cannot re-apply a stale output.
        """
        held = self._held_values(recipe)
        given = {**(values or {}), **fields}
        merged = {**held, **dict.fromkeys(recipe.mask_fields, 0), **given}
        data = self.conn.send_inputs(recipe, merged)
        held.update((k, v) for k, v in given.items() if k not in recipe.mask_fields)
        return data

    def _held_values(self, recipe: InputRecipe) -> dict[str, Any]:
        entry = self._held.get(id(recipe))
        if entry is None or entry[0] is not recipe:
            entry = self._held[id(recipe)] = (recipe, recipe.defaults())
        return entry[1]

    # -- reconnects ------------------------------------------------------------------------

    def reconnected(self, downtime: float) -> None:
        """Note that :meth:`restore` succeeded; the gap closes at the first package received."""
        outage = self._outage
        if outage is None:
            return
        outage.downtime = downtime
        if not self.setup.started:
            self.gaps.append(Gap(outage.last_timestamp, None, None, downtime))
            self._outage = None
        else:
            self._close_gap()

    def _close_gap(self) -> None:
        outage = self._outage
        if outage is None or outage.downtime is None or not outage.resumed:
            return
        self._outage = None
        last, resumed = outage.last_timestamp, outage.resumed_timestamp
        period = self.stream_period()
        missed: int | None = None
        if last is not None and resumed is not None and period:
            missed = max(0, round((resumed - last) / period) - 1)
        self.gaps.append(Gap(last, resumed, missed, outage.downtime))

    def stream_period(self) -> float | None:
        """Seconds between output packages: every ``floor(max / frequency)`` control cycles."""
        version = self.conn.controller_version
        if version is None:
            return None
        maximum = version.max_frequency
        frequency = self.setup.output_frequency
        if frequency is None or self.conn.protocol_version < 2 or frequency >= maximum:
            return 1.0 / maximum
        return max(1, math.floor(maximum / frequency)) / maximum


@dataclass(eq=False, repr=False)
class ConnectionSettings:
    """Where an RTDE client connects, how long it waits, whether and how long it reconnects."""

    host: str
    port: int
    timeout: float
    auto_reconnect: bool
    reconnect_timeout: float


class RTDEBase(ConnectionSettings, ClientBase):
    """What the blocking and asyncio RTDE clients share: settings, the session, why it broke.

    The settings are plain attributes (``client.timeout``...), read on every receive.
    The transports add the connection (``connected``), the I/O and the reconnecting.
    """

    def __init__(
        self,
        host: str,
        port: int = RTDE_PORT,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        protocol_version: int = 2,
        auto_reconnect: bool = False,
        reconnect_timeout: float = DEFAULT_RECONNECT_TIMEOUT,
        message_log_size: int = DEFAULT_MESSAGE_LOG,
    ) -> None:
        super().__init__(host, port, timeout, auto_reconnect, reconnect_timeout)
        self._session = ClientSession(protocol_version, message_log_size)
        self._lost: BaseException | None = None  # why the connection broke, until reconnected
        self._lost_at = 0.0
        self._init_transport()

    preferred_protocol = Forwarded[int](
        "_session.preferred_protocol", "The RTDE protocol version asked for on connecting."
    )
    protocol_version = Forwarded[int](
        "_session.conn.protocol_version",
        "The negotiated RTDE protocol version (1 until a version is accepted).",
    )

    @property
    def controller_version(self) -> ControllerVersion:
        version = self._session.conn.controller_version
        if version is None:
            raise errors.NotConnectedError("not connected: the controller version is not known yet")
        return version

    output_recipe = Forwarded[OutputRecipe | None](
        "_session.conn.output_recipe", "The output recipe set up, or None."
    )

    @property
    def input_recipes(self) -> list[InputRecipe]:
        return list(self._session.setup.inputs)

    messages = Forwarded[deque[TextMessage]](
        "_session.log.messages",
        "Text messages the controller sent (bounded; oldest dropped first).",
    )
    gaps = Forwarded[list[Gap]](
        "_session.gaps",
        "One entry per reconnect: when the stream stopped and resumed, packages missed.",
    )

    @property
    def skipped(self) -> int:
        """Packages :meth:`receive_latest` dropped in favour of newer ones."""
        return self._session.skipped

    @skipped.setter
    def skipped(self, value: int) -> None:
        self._session.skipped = value

    is_started = Forwarded[bool](
        "_session.conn.started", "True from an accepted START until an accepted PAUSE."
    )

    def _lost_error(self) -> errors.ConnectionLostError:
        error = errors.ConnectionLostError(
            f"the RTDE connection to {self.where} was lost: {self._lost}"
        )
        error.__cause__ = self._lost
        return error

    def _unavailable(self) -> errors.Error:
        """The error for an operation without a connection: lost (and why), or never opened."""
        if self._lost is not None:
            return self._lost_error()
        return errors.NotConnectedError(f"not connected to RTDE at {self.where}")


@dataclass
class _Outage:
    """A reconnect in progress: the last timestamp before it, the first after it, the downtime."""

    last_timestamp: float | None
    resumed: bool = False
    resumed_timestamp: float | None = None
    downtime: float | None = None


def _expect(event: object, kind: type[T]) -> T:
    if not isinstance(event, kind):  # pragma: no cover - the transports match replies by type
        raise errors.SetupError(f"expected a {kind.__name__} reply, got {event!r}")
    return event


def _timestamp(package: DataPackage) -> float | None:
    if "timestamp" not in package:
        return None
    return float(package["timestamp"])
