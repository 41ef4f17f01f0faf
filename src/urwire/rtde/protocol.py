"""Sans-IO RTDE connections: bytes in, events out; requests in, bytes out.

``ClientConnection`` and ``ServerConnection`` never touch a socket, thread or clock, so the blocking
and asyncio clients and the simulator's server are thin transports over the same state machines.

Errors in a package whose framing is intact are raised *after* the package is consumed, so a caller
may log them and carry on; a broken header (size < 3) or an overflowing buffer leaves the stream
unusable and every later call raises again.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, Final

from urwire.errors import (
    FieldInUseError,
    FieldNotFoundError,
    InvalidValueError,
    LocalProtocolError,
    RemoteProtocolError,
    SetupError,
)
from urwire.rtde import fields as catalog
from urwire.rtde.packets import (
    HEADER_SIZE,
    PACKAGE_NAMES,
    AnsweredRequest,
    ControllerVersionReply,
    GetControllerVersion,
    InputData,
    OutputData,
    PackageType,
    Pause,
    PauseReply,
    ProtocolVersionReply,
    Reply,
    Request,
    RequestProtocolVersion,
    SetupInputs,
    SetupInputsReply,
    SetupOutputs,
    SetupOutputsReply,
    Start,
    StartReply,
    TextMessage,
    decode_reply,
    decode_request,
    encode_reply,
    encode_request,
    frame,
)
from urwire.rtde.recipe import DataPackage, InputRecipe, OutputRecipe, field_names
from urwire.rtde.types import IN_USE, NOT_FOUND
from urwire.version import ControllerVersion


class _NeedData:
    def __repr__(self) -> str:
        return "NEED_DATA"


NEED_DATA: Final = _NeedData()
"""Returned by ``next_event`` when the buffer holds no complete package."""

DEFAULT_MAX_BUFFER = 1 << 20
_DATA_PACKAGE: Final = int(PackageType.DATA_PACKAGE)
SUPPORTED_PROTOCOL_VERSIONS = (1, 2)


class PackageBuffer:
    """Reassembles RTDE packages from a byte stream, bounded in size."""

    __slots__ = ("_broken", "_buf", "_pos", "max_size")

    def __init__(self, max_size: int = DEFAULT_MAX_BUFFER) -> None:
        self._buf = bytearray()
        self._pos = 0
        self._broken: RemoteProtocolError | None = None
        self.max_size = max_size

    def feed(self, data: bytes | bytearray | memoryview) -> None:
        """Append received bytes; raises once more than ``max_size`` would be pending."""
        if self._broken is not None:
            raise self._broken
        if self._pos and self._pos >= len(self._buf) // 2:
            del self._buf[: self._pos]
            self._pos = 0
        if len(self._buf) - self._pos + len(data) > self.max_size:
            # The bytes are dropped, so the stream has a hole: nothing after it can be trusted.
            self._broken = RemoteProtocolError(
                f"more than {self.max_size} bytes received without being consumed"
            )
            raise self._broken
        self._buf += data

    @property
    def broken(self) -> RemoteProtocolError | None:
        """Why the stream cannot be read any further (framing lost or overflow), or None."""
        return self._broken

    @property
    def pending(self) -> int:
        """Bytes received and not yet consumed."""
        return len(self._buf) - self._pos

    def next_package(self) -> tuple[int, int, int] | None:
        """``(type, payload offset, payload length)`` of the next whole package, or None.

        The offsets index :attr:`buffer` and stay valid until the next :meth:`feed`.
        """
        if self._broken is not None:
            raise self._broken
        buf, pos = self._buf, self._pos
        if len(buf) - pos < HEADER_SIZE:
            return None
        size = (buf[pos] << 8) | buf[pos + 1]
        if size < HEADER_SIZE:
            self._broken = RemoteProtocolError(
                f"package size {size} is smaller than the 3-byte header; the stream is out of sync"
            )
            raise self._broken
        if len(buf) - pos < size:
            return None
        self._pos = pos + size
        return buf[pos + 2], pos + HEADER_SIZE, size - HEADER_SIZE

    @property
    def buffer(self) -> bytearray:
        return self._buf


# Client-side events ----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ProtocolVersionAccepted:
    version: int
    accepted: bool


# A reply with nothing for the connection to add is its own event.
ControllerVersionReceived = ControllerVersionReply
Started = StartReply
Paused = PauseReply


@dataclass(frozen=True, slots=True)
class OutputsConfigured:
    """Reply to SETUP_OUTPUTS; ``recipe`` is None when some names came back NOT_FOUND."""

    names: tuple[str, ...]
    types: tuple[str, ...]
    recipe: OutputRecipe | None

    def raise_for_failure(self) -> OutputRecipe:
        if self.recipe is None:
            raise FieldNotFoundError(_failed(self.names, self.types, NOT_FOUND) or self.names)
        return self.recipe


@dataclass(frozen=True, slots=True)
class InputsConfigured:
    """Reply to SETUP_INPUTS; ``recipe`` is None when the controller refused it."""

    names: tuple[str, ...]
    types: tuple[str, ...]
    recipe_id: int
    recipe: InputRecipe | None

    def raise_for_failure(self) -> InputRecipe:
        if self.recipe is not None:
            return self.recipe
        not_found = _failed(self.names, self.types, NOT_FOUND)
        if not_found:
            raise FieldNotFoundError(not_found)
        in_use = _failed(self.names, self.types, IN_USE)
        if in_use:
            raise FieldInUseError(in_use)
        raise SetupError(
            f"the controller refused input recipe {', '.join(self.names)} "
            f"(id {self.recipe_id}, types {', '.join(self.types)})"
        )


def _failed(names: tuple[str, ...], types: tuple[str, ...], marker: str) -> list[str]:
    return [name for name, kind in zip(names, types, strict=False) if kind == marker]


ClientEvent = (
    ProtocolVersionAccepted
    | ControllerVersionReceived
    | OutputsConfigured
    | InputsConfigured
    | Started
    | Paused
    | TextMessage
    | DataPackage
)

_REPLY_TYPES = {
    RequestProtocolVersion: PackageType.REQUEST_PROTOCOL_VERSION,
    GetControllerVersion: PackageType.GET_URCONTROL_VERSION,
    SetupOutputs: PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS,
    SetupInputs: PackageType.CONTROL_PACKAGE_SETUP_INPUTS,
    Start: PackageType.CONTROL_PACKAGE_START,
    Pause: PackageType.CONTROL_PACKAGE_PAUSE,
}


class ClientConnection:
    """The client's side of one RTDE connection."""

    def __init__(self, max_buffer: int = DEFAULT_MAX_BUFFER) -> None:
        self.protocol_version = 1  # the controller speaks v1 until a version is accepted
        self.controller_version: ControllerVersion | None = None
        self.output_recipe: OutputRecipe | None = None
        self.input_recipes: dict[int, InputRecipe] = {}
        self.started = False
        self._buffer = PackageBuffer(max_buffer)
        self._pending: dict[int, deque[Request]] = {}
        self.receive_data = self._buffer.feed
        """Feed received bytes (any chunking); raises once the bounded buffer would overflow."""

    # -- sending ---------------------------------------------------------------------------

    def send(self, request: Request) -> bytes:
        """Encode a request; replies are matched to it when they arrive."""
        data = encode_request(request, self.protocol_version)
        reply_type = _REPLY_TYPES.get(type(request))
        if reply_type is not None:
            self._pending.setdefault(reply_type, deque()).append(request)
        return data

    def awaiting_reply(self) -> bool:
        return any(self._pending.values())

    def request_protocol_version(self, version: int = 2) -> bytes:
        return self.send(RequestProtocolVersion(version))

    def get_controller_version(self) -> bytes:
        return self.send(GetControllerVersion())

    def setup_outputs(self, names: Iterable[str], frequency: float | None = None) -> bytes:
        """Validate names (and frequency) against the catalog and controller, then encode.

        Protocol v1 carries no frequency (the controller sends at its maximum). In v2 a missing
        frequency means the controller's maximum, or 125 Hz (valid on every series) while the
        controller version is unknown.
        """
        names = self.check_names(names, "out")
        if frequency is not None:
            frequency = self.check_frequency(frequency)
        if self.protocol_version < 2:
            frequency = None
        elif frequency is None:
            known = self.controller_version
            frequency = 125.0 if known is None else known.max_frequency
        return self.send(SetupOutputs(names, frequency))

    def setup_inputs(self, names: Iterable[str]) -> bytes:
        return self.send(SetupInputs(self.check_names(names, "in")))

    def start(self) -> bytes:
        return self.send(Start())

    def pause(self) -> bytes:
        return self.send(Pause())

    def send_message(self, message: str, source: str = "urwire", level: int = 3) -> bytes:
        return self.send(TextMessage(message, source, level))

    def send_inputs(self, recipe: InputRecipe, values: Mapping[str, Any]) -> bytes:
        """Encode an input package for a recipe of this connection (every field needed)."""
        if recipe.recipe_id is None or self.input_recipes.get(recipe.recipe_id) is not recipe:
            raise LocalProtocolError(
                f"input recipe {recipe.recipe_id} ({', '.join(recipe.names)}) was not set up "
                "on this connection"
            )
        return frame(PackageType.DATA_PACKAGE, recipe.encode(values))

    def check_names(self, names: Iterable[str], direction: catalog.Direction) -> tuple[str, ...]:
        """Names known to the catalog (and the controller version, once known); a string is a
        comma-separated list."""
        names = field_names(names)
        if not names:
            raise InvalidValueError("a recipe needs at least one field")
        for name in names:
            if self.controller_version is None:
                catalog.lookup(name, direction)
            else:
                catalog.check_available(name, direction, self.controller_version)
        if len(set(names)) != len(names):
            raise InvalidValueError(f"a field is named twice in {', '.join(names)}")
        return names

    def check_frequency(self, frequency: float) -> float:
        """1..125 Hz on CB3, 1..500 Hz on e-Series (and while the version is unknown)."""
        known = self.controller_version
        maximum = 500.0 if known is None else known.max_frequency
        if isinstance(frequency, bool) or not isinstance(frequency, (int, float)):
            raise InvalidValueError(f"frequency must be a number, got {frequency!r}")
        if not (math.isfinite(frequency) and 1 <= frequency <= maximum):
            if known is None:
                which = "controller version not yet known"
            else:
                which = f"{'e-Series' if known.is_eseries else 'CB3'} controller {known}"
            raise InvalidValueError(
                f"frequency {frequency} Hz is outside 1..{maximum:g} Hz ({which})"
            )
        return float(frequency)

    # -- receiving -------------------------------------------------------------------------

    @property
    def pending_bytes(self) -> int:
        buffer = self._buffer  # read on every receive(): one property call, not two
        return len(buffer._buf) - buffer._pos

    def next_event(self) -> ClientEvent | _NeedData:
        # The hot path, inline: a whole data package of the output recipe at the buffer's start.
        buffer = self._buffer
        buf = buffer._buf
        pos = buffer._pos
        available = len(buf) - pos
        if available < HEADER_SIZE and buffer._broken is None:
            return NEED_DATA
        recipe = self.output_recipe
        if recipe is not None and available >= HEADER_SIZE and buf[pos + 2] == _DATA_PACKAGE:
            size = (buf[pos] << 8) | buf[pos + 1]
            if size == recipe.frame_size and available >= size:
                values = recipe.unpack_from(buf, pos + HEADER_SIZE)
                if recipe.check_id and values[0] != recipe.recipe_id:
                    buffer._pos = pos + size
                    raise RemoteProtocolError(
                        f"DATA_PACKAGE for recipe id {values[0]}, but the output recipe is "
                        f"{recipe.recipe_id}"
                    )
                buffer._pos = pos + size
                return recipe.package_type(recipe, values)
        return self._next_event()

    def receive_event(self, data: bytes) -> ClientEvent | _NeedData:
        """:meth:`receive_data` then :meth:`next_event`, in one call: the transports' hot path.

        Data that is exactly one package of the output recipe, arriving with nothing else
        buffered (one ``recv`` per package, the usual case at 500 Hz), is decoded where it is,
        without passing through the buffer.
        """
        buffer = self._buffer
        recipe = self.output_recipe
        if (
            recipe is not None
            and len(data) == recipe.frame_size
            and buffer._pos == len(buffer._buf)
            and data[2] == _DATA_PACKAGE
            and (data[0] << 8) | data[1] == len(data)
            and buffer._broken is None
            and len(data) <= buffer.max_size
        ):
            values = recipe.unpack_from(data, HEADER_SIZE)
            if recipe.check_id and values[0] != recipe.recipe_id:
                raise RemoteProtocolError(
                    f"DATA_PACKAGE for recipe id {values[0]}, but the output recipe is "
                    f"{recipe.recipe_id}"
                )
            return recipe.package_type(recipe, values)
        buffer.feed(data)
        return self.next_event()

    def _next_event(self) -> ClientEvent | _NeedData:
        located = self._buffer.next_package()
        if located is None:
            return NEED_DATA
        package_type, offset, length = located
        buf = self._buffer.buffer
        if package_type == PackageType.DATA_PACKAGE:
            recipe = self.output_recipe
            if recipe is None:
                raise RemoteProtocolError("DATA_PACKAGE received but no output recipe is set up")
            return recipe.decode_from(buf, offset, length)
        payload = bytes(buf[offset : offset + length])
        try:
            reply = decode_reply(package_type, payload, self.protocol_version)
        except RemoteProtocolError:
            # A malformed reply still answers its request; leaving the request queued would
            # match the next reply of this type to the wrong request.
            queue = self._pending.get(package_type)
            if queue:
                queue.popleft()
            raise
        if isinstance(reply, TextMessage):
            return reply
        request = self._take_pending(package_type)
        return self._on_reply(request, reply)

    def _take_pending(self, package_type: int) -> Request:
        queue = self._pending.get(package_type)
        if not queue:
            raise RemoteProtocolError(
                f"{PACKAGE_NAMES.get(package_type, package_type)} reply received, "
                "but no such request is outstanding"
            )
        return queue.popleft()

    def _on_reply(self, request: Request, reply: Reply) -> ClientEvent:
        if isinstance(reply, ProtocolVersionReply):
            assert isinstance(request, RequestProtocolVersion)
            if reply.accepted:
                self.protocol_version = request.version
            return ProtocolVersionAccepted(request.version, reply.accepted)
        if isinstance(reply, ControllerVersionReply):
            self.controller_version = reply.version
            return reply
        if isinstance(reply, SetupOutputsReply):
            assert isinstance(request, SetupOutputs)
            return self._outputs_configured(request, reply)
        if isinstance(reply, SetupInputsReply):
            assert isinstance(request, SetupInputs)
            return self._inputs_configured(request, reply)
        if isinstance(reply, StartReply):
            self.started = self.started or reply.accepted
            return reply
        if isinstance(reply, PauseReply):
            if reply.accepted:
                self.started = False
            return reply
        raise RemoteProtocolError(f"unexpected package {reply!r}")  # pragma: no cover

    def _outputs_configured(
        self, request: SetupOutputs, reply: SetupOutputsReply
    ) -> OutputsConfigured:
        if len(reply.types) != len(request.names):
            raise RemoteProtocolError(
                f"SETUP_OUTPUTS reply has {len(reply.types)} types for {len(request.names)} names"
            )
        if NOT_FOUND in reply.types:
            return OutputsConfigured(request.names, reply.types, None)
        try:
            recipe = OutputRecipe(
                request.names,
                reply.types,
                reply.recipe_id,
                protocol_version=self.protocol_version,
                frequency=request.frequency,
            )
        except InvalidValueError as exc:
            raise RemoteProtocolError(f"SETUP_OUTPUTS reply: {exc}") from None
        self.output_recipe = recipe
        return OutputsConfigured(request.names, reply.types, recipe)

    def _inputs_configured(self, request: SetupInputs, reply: SetupInputsReply) -> InputsConfigured:
        # Checked first: the failure markers are matched to names by position.
        if len(reply.types) != len(request.names):
            raise RemoteProtocolError(
                f"SETUP_INPUTS reply has {len(reply.types)} types for {len(request.names)} names"
            )
        if reply.recipe_id == 0 or NOT_FOUND in reply.types or IN_USE in reply.types:
            return InputsConfigured(request.names, reply.types, reply.recipe_id, None)
        try:
            recipe = InputRecipe(request.names, reply.types, reply.recipe_id)
        except InvalidValueError as exc:
            raise RemoteProtocolError(f"SETUP_INPUTS reply: {exc}") from None
        self.input_recipes[reply.recipe_id] = recipe
        return InputsConfigured(request.names, reply.types, reply.recipe_id, recipe)


# Server side -----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class InputsReceived:
    """An input data package for one of this connection's recipes, decoded."""

    recipe: InputRecipe
    package: DataPackage


ServerEvent = AnsweredRequest | TextMessage | InputsReceived


class ServerConnection:
    """The controller's side of one RTDE connection.

    The application decides the answers; this class encodes them in the connection's protocol
    version and remembers the recipes they create.
    """

    def __init__(self, max_buffer: int = DEFAULT_MAX_BUFFER) -> None:
        self.protocol_version = 1
        self.output_recipe: OutputRecipe | None = None
        self.input_recipes: dict[int, InputRecipe] = {}
        self.streaming = False
        self._buffer = PackageBuffer(max_buffer)
        self._requested_version: deque[int] = deque()
        self._output_requests: deque[SetupOutputs] = deque()
        self._input_requests: deque[SetupInputs] = deque()

    def receive_data(self, data: bytes | bytearray | memoryview) -> None:
        self._buffer.feed(data)

    @property
    def broken(self) -> RemoteProtocolError | None:
        """Why the client's stream cannot be read any further, or None while it can.

        Once set, every later call raises it again: the connection should be closed.
        """
        return self._buffer.broken

    def next_event(self) -> ServerEvent | _NeedData:
        located = self._buffer.next_package()
        if located is None:
            return NEED_DATA
        package_type, offset, length = located
        payload = bytes(self._buffer.buffer[offset : offset + length])
        request = decode_request(package_type, payload, self.protocol_version)
        if isinstance(request, RequestProtocolVersion):
            self._requested_version.append(request.version)
        elif isinstance(request, SetupOutputs):
            self._output_requests.append(request)
        elif isinstance(request, SetupInputs):
            self._input_requests.append(request)
        elif isinstance(request, InputData):
            recipe = self.input_recipes.get(request.recipe_id)
            if recipe is None:
                raise RemoteProtocolError(
                    f"input DATA_PACKAGE for unknown recipe id {request.recipe_id}"
                )
            return InputsReceived(recipe, recipe.decode(payload))
        return request

    def send(self, reply: Reply) -> bytes:
        """Encode a reply, updating the connection's state (version, recipes, streaming).

        A setup reply with a NOT_FOUND/IN_USE type or recipe id 0 (v2 outputs, inputs) is a
        refusal: no recipe is stored and the previous output recipe stays.
        """
        data = encode_reply(reply, self.protocol_version)
        if isinstance(reply, ProtocolVersionReply):
            version = self._take(self._requested_version, "REQUEST_PROTOCOL_VERSION")
            if reply.accepted:
                self.protocol_version = version
        elif isinstance(reply, SetupOutputsReply):
            request = self._take(self._output_requests, "SETUP_OUTPUTS")
            refused = self.protocol_version >= 2 and not reply.recipe_id
            if (
                not refused
                and NOT_FOUND not in reply.types
                and len(reply.types) == len(request.names)
            ):
                self.output_recipe = OutputRecipe(
                    request.names,
                    reply.types,
                    reply.recipe_id,
                    protocol_version=self.protocol_version,
                    frequency=request.frequency,
                )
        elif isinstance(reply, SetupInputsReply):
            inputs = self._take(self._input_requests, "SETUP_INPUTS")
            if reply.recipe_id and not {NOT_FOUND, IN_USE} & set(reply.types):
                self.input_recipes[reply.recipe_id] = InputRecipe(
                    inputs.names, reply.types, reply.recipe_id
                )
        elif isinstance(reply, StartReply):
            self.streaming = self.streaming or reply.accepted
        elif isinstance(reply, PauseReply):
            self.streaming = False
        return data

    @staticmethod
    def _take(queue: deque[Any], what: str) -> Any:
        if not queue:
            raise LocalProtocolError(f"no {what} request to answer")
        return queue.popleft()

    def encode_outputs(self, values: Any) -> bytes:
        """A whole DATA_PACKAGE (header included) for the output recipe, from flat values."""
        recipe = self.output_recipe
        if recipe is None:
            raise LocalProtocolError("no output recipe is set up on this connection")
        return frame(PackageType.DATA_PACKAGE, recipe.encode(values))

    def text_message(self, message: str, source: str = "", level: int = 3) -> bytes:
        return self.send(TextMessage(message, source, level))

    def output_data(self, data: bytes, recipe_id: int | None) -> bytes:
        return self.send(OutputData(recipe_id, data))
