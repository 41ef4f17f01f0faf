"""RTDE package layouts: encode and decode every package type, both roles, protocol v1 and v2.

Requests flow client -> controller and replies controller -> client; a request and its reply share
the type byte, so decoding needs to know which side is reading. Everything here is pure: bytes in,
dataclasses out, and back.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass

from urwire.errors import LocalProtocolError, RemoteProtocolError
from urwire.version import ControllerVersion

HEADER = struct.Struct(">HB")
HEADER_SIZE = HEADER.size
MAX_PACKAGE_SIZE = 0xFFFF


class PackageType(enum.IntEnum):
    """The type byte of an RTDE package (the ASCII letter of its name)."""

    REQUEST_PROTOCOL_VERSION = ord("V")
    GET_URCONTROL_VERSION = ord("v")
    TEXT_MESSAGE = ord("M")
    DATA_PACKAGE = ord("U")
    CONTROL_PACKAGE_SETUP_OUTPUTS = ord("O")
    CONTROL_PACKAGE_SETUP_INPUTS = ord("I")
    CONTROL_PACKAGE_START = ord("S")
    CONTROL_PACKAGE_PAUSE = ord("P")


class MessageLevel(enum.IntEnum):
    """Severity of an RTDE text message."""

    EXCEPTION = 0
    ERROR = 1
    WARNING = 2
    INFO = 3


PACKAGE_NAMES = {t.value: t.name for t in PackageType}


# Requests (client -> controller) -------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RequestProtocolVersion:
    version: int


@dataclass(frozen=True, slots=True)
class GetControllerVersion:
    pass


@dataclass(frozen=True, slots=True)
class SetupOutputs:
    names: tuple[str, ...]
    frequency: float | None = None  # v2 only; v1 packages carry no frequency


@dataclass(frozen=True, slots=True)
class SetupInputs:
    names: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Start:
    pass


@dataclass(frozen=True, slots=True)
class Pause:
    pass


@dataclass(frozen=True, slots=True)
class InputData:
    """An input data package: recipe id and the encoded field bytes that follow it."""

    recipe_id: int
    data: bytes


# Replies (controller -> client) --------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Verdict:
    """A reply that only says whether the controller accepted the request."""

    accepted: bool


class ProtocolVersionReply(_Verdict):
    __slots__ = ()


@dataclass(frozen=True, slots=True)
class ControllerVersionReply:
    version: ControllerVersion


@dataclass(frozen=True, slots=True)
class SetupOutputsReply:
    recipe_id: int | None  # None in protocol v1
    types: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class SetupInputsReply:
    recipe_id: int
    types: tuple[str, ...]


class StartReply(_Verdict):
    __slots__ = ()


class PauseReply(_Verdict):
    __slots__ = ()


@dataclass(frozen=True, slots=True)
class OutputData:
    """An output data package, undecoded: the recipe id (None in v1) and the field bytes."""

    recipe_id: int | None
    data: bytes


# Both directions -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TextMessage:
    message: str
    source: str = ""
    level: int = MessageLevel.INFO

    @property
    def level_name(self) -> str:
        try:
            return MessageLevel(self.level).name
        except ValueError:
            return f"LEVEL_{self.level}"


AnsweredRequest = (
    RequestProtocolVersion | GetControllerVersion | SetupOutputs | SetupInputs | Start | Pause
)
"""The requests the controller answers with a package of the same type."""
Request = AnsweredRequest | InputData | TextMessage
Reply = (
    ProtocolVersionReply
    | ControllerVersionReply
    | SetupOutputsReply
    | SetupInputsReply
    | StartReply
    | PauseReply
    | OutputData
    | TextMessage
)

_U8 = struct.Struct(">B")
_U16 = struct.Struct(">H")
_F64 = struct.Struct(">d")
_VERSION = struct.Struct(">IIII")


def frame(package_type: int, payload: bytes = b"") -> bytes:
    """Prefix a payload with the 3-byte header."""
    _unsigned(package_type, 8, "package type")
    size = HEADER_SIZE + len(payload)
    if size > MAX_PACKAGE_SIZE:
        raise LocalProtocolError(
            f"{PACKAGE_NAMES.get(package_type, package_type)} package of {size} bytes exceeds "
            f"the {MAX_PACKAGE_SIZE}-byte maximum"
        )
    return HEADER.pack(size, package_type) + payload


def join_names(names: tuple[str, ...], what: str = "field name") -> bytes:
    """Comma-join ASCII names; an empty name or one holding a comma cannot be sent."""
    for name in names:
        if not isinstance(name, str) or not name or "," in name or not name.isascii():
            raise LocalProtocolError(f"invalid RTDE {what} {name!r}")
    return ",".join(names).encode("ascii")


def _unsigned(value: int, bits: int, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < (1 << bits):
        raise LocalProtocolError(f"{what} must be an integer 0..{(1 << bits) - 1}, got {value!r}")
    return value


def _u8(value: int, what: str) -> bytes:
    return _U8.pack(_unsigned(value, 8, what))


def split_names(payload: bytes | memoryview, what: str) -> tuple[str, ...]:
    """Split a comma-separated list, tolerating spaces, CR/LF and a trailing comma."""
    text = _decode_text(payload, what)
    return tuple(token for token in (part.strip() for part in text.split(",")) if token)


def _decode_text(payload: bytes | memoryview, what: str) -> str:
    try:
        return bytes(payload).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RemoteProtocolError(
            f"{what}: text is not valid UTF-8 ({exc.reason} at byte {exc.start})"
        ) from None


def _encode_text(text: str, what: str) -> bytes:
    try:
        return text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise LocalProtocolError(f"{what} cannot be encoded as UTF-8: {exc.reason}") from None


def _short_text(text: str, what: str) -> bytes:
    raw = _encode_text(text, what)
    if len(raw) > 255:
        raise LocalProtocolError(f"{what} is {len(raw)} bytes; at most 255 fit in a text message")
    return _U8.pack(len(raw)) + raw


def _exact(payload: bytes | memoryview, size: int, what: str) -> None:
    if len(payload) != size:
        raise RemoteProtocolError(
            f"{what} payload is {len(payload)} bytes, expected exactly {size}"
        )


# Text messages -------------------------------------------------------------------------------


def encode_text_message(msg: TextMessage, protocol_version: int, from_controller: bool) -> bytes:
    if protocol_version == 1 and from_controller:
        payload = _u8(msg.level, "text message level") + _encode_text(msg.message, "message")
    else:
        payload = (
            _short_text(msg.message, "message")
            + _short_text(msg.source, "source")
            + _u8(msg.level, "text message level")
        )
    return frame(PackageType.TEXT_MESSAGE, payload)


def decode_text_message(
    payload: bytes | memoryview, protocol_version: int, from_controller: bool
) -> TextMessage:
    what = "TEXT_MESSAGE"
    if protocol_version == 1 and from_controller:
        if len(payload) < 1:
            raise RemoteProtocolError(f"{what} payload is empty, expected a level byte")
        return TextMessage(_decode_text(payload[1:], what), "", payload[0])
    if len(payload) < 1:
        raise RemoteProtocolError(f"{what} payload is empty")
    msg_len = payload[0]
    src_at = 1 + msg_len
    if len(payload) < src_at + 1:
        raise RemoteProtocolError(f"{what} message length {msg_len} runs past the payload")
    src_len = payload[src_at]
    level_at = src_at + 1 + src_len
    if len(payload) != level_at + 1:
        raise RemoteProtocolError(
            f"{what} payload is {len(payload)} bytes, but its lengths ({msg_len}, {src_len}) "
            f"need {level_at + 1}"
        )
    message = _decode_text(payload[1:src_at], what)
    source = _decode_text(payload[src_at + 1 : level_at], what)
    return TextMessage(message, source, payload[level_at])


# Requests ------------------------------------------------------------------------------------


def encode_request(request: Request, protocol_version: int) -> bytes:
    """Bytes a client sends for a request."""
    if isinstance(request, RequestProtocolVersion):
        version = _unsigned(request.version, 16, "protocol version")
        return frame(PackageType.REQUEST_PROTOCOL_VERSION, _U16.pack(version))
    if isinstance(request, GetControllerVersion):
        return frame(PackageType.GET_URCONTROL_VERSION)
    if isinstance(request, SetupOutputs):
        names = join_names(request.names)
        if protocol_version >= 2:
            frequency = 0.0 if request.frequency is None else request.frequency
            if isinstance(frequency, bool) or not isinstance(frequency, (int, float)):
                raise LocalProtocolError(f"output frequency must be a number, got {frequency!r}")
            return frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, _F64.pack(frequency) + names)
        return frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, names)
    if isinstance(request, SetupInputs):
        return frame(PackageType.CONTROL_PACKAGE_SETUP_INPUTS, join_names(request.names))
    if isinstance(request, Start):
        return frame(PackageType.CONTROL_PACKAGE_START)
    if isinstance(request, Pause):
        return frame(PackageType.CONTROL_PACKAGE_PAUSE)
    if isinstance(request, InputData):
        recipe_id = _u8(request.recipe_id, "input recipe id")
        return frame(PackageType.DATA_PACKAGE, recipe_id + bytes(request.data))
    if isinstance(request, TextMessage):
        return encode_text_message(request, protocol_version, from_controller=False)
    raise LocalProtocolError(f"not an RTDE request: {request!r}")


def decode_request(
    package_type: int, payload: bytes | memoryview, protocol_version: int
) -> Request:
    """Decode what a controller receives."""
    if package_type == PackageType.REQUEST_PROTOCOL_VERSION:
        _exact(payload, 2, "REQUEST_PROTOCOL_VERSION")
        return RequestProtocolVersion(_U16.unpack_from(payload)[0])
    if package_type == PackageType.GET_URCONTROL_VERSION:
        _exact(payload, 0, "GET_URCONTROL_VERSION")
        return GetControllerVersion()
    if package_type == PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS:
        if protocol_version >= 2:
            if len(payload) < 8:
                raise RemoteProtocolError(
                    f"SETUP_OUTPUTS payload is {len(payload)} bytes, too short for the frequency"
                )
            frequency = _F64.unpack_from(payload)[0]
            return SetupOutputs(split_names(payload[8:], "SETUP_OUTPUTS"), frequency)
        return SetupOutputs(split_names(payload, "SETUP_OUTPUTS"), None)
    if package_type == PackageType.CONTROL_PACKAGE_SETUP_INPUTS:
        return SetupInputs(split_names(payload, "SETUP_INPUTS"))
    if package_type == PackageType.CONTROL_PACKAGE_START:
        _exact(payload, 0, "START")
        return Start()
    if package_type == PackageType.CONTROL_PACKAGE_PAUSE:
        _exact(payload, 0, "PAUSE")
        return Pause()
    if package_type == PackageType.DATA_PACKAGE:
        if len(payload) < 1:
            raise RemoteProtocolError("DATA_PACKAGE payload is empty, expected a recipe id")
        return InputData(payload[0], bytes(payload[1:]))
    if package_type == PackageType.TEXT_MESSAGE:
        return decode_text_message(payload, protocol_version, from_controller=False)
    raise RemoteProtocolError(
        f"unknown RTDE package type {package_type} ({_printable(package_type)})"
    )


# Replies -------------------------------------------------------------------------------------


def _accepted(flag: bool) -> bytes:
    return _U8.pack(1 if flag else 0)


def encode_reply(reply: Reply, protocol_version: int) -> bytes:
    """Bytes a controller sends for a reply or an output package."""
    if isinstance(reply, ProtocolVersionReply):
        return frame(PackageType.REQUEST_PROTOCOL_VERSION, _accepted(reply.accepted))
    if isinstance(reply, ControllerVersionReply):
        parts = [_unsigned(part, 32, "controller version part") for part in reply.version]
        if len(parts) != 4:
            raise LocalProtocolError(f"a controller version has 4 parts, got {reply.version!r}")
        return frame(PackageType.GET_URCONTROL_VERSION, _VERSION.pack(*parts))
    if isinstance(reply, SetupOutputsReply):
        types = join_names(reply.types, "type name")
        if protocol_version >= 2:
            recipe_id = _u8(0 if reply.recipe_id is None else reply.recipe_id, "output recipe id")
            return frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, recipe_id + types)
        return frame(PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS, types)
    if isinstance(reply, SetupInputsReply):
        types = join_names(reply.types, "type name")
        recipe_id = _u8(reply.recipe_id, "input recipe id")
        return frame(PackageType.CONTROL_PACKAGE_SETUP_INPUTS, recipe_id + types)
    if isinstance(reply, StartReply):
        return frame(PackageType.CONTROL_PACKAGE_START, _accepted(reply.accepted))
    if isinstance(reply, PauseReply):
        return frame(PackageType.CONTROL_PACKAGE_PAUSE, _accepted(reply.accepted))
    if isinstance(reply, OutputData):
        if protocol_version >= 2:
            recipe_id = _u8(0 if reply.recipe_id is None else reply.recipe_id, "output recipe id")
            return frame(PackageType.DATA_PACKAGE, recipe_id + bytes(reply.data))
        return frame(PackageType.DATA_PACKAGE, bytes(reply.data))
    if isinstance(reply, TextMessage):
        return encode_text_message(reply, protocol_version, from_controller=True)
    raise LocalProtocolError(f"not an RTDE reply: {reply!r}")


def _flag(payload: bytes | memoryview, what: str) -> bool:
    _exact(payload, 1, what)
    return payload[0] != 0


def decode_reply(package_type: int, payload: bytes | memoryview, protocol_version: int) -> Reply:
    """Decode what a client receives."""
    if package_type == PackageType.REQUEST_PROTOCOL_VERSION:
        return ProtocolVersionReply(_flag(payload, "REQUEST_PROTOCOL_VERSION reply"))
    if package_type == PackageType.GET_URCONTROL_VERSION:
        _exact(payload, 16, "GET_URCONTROL_VERSION reply")
        return ControllerVersionReply(ControllerVersion(*_VERSION.unpack_from(payload)))
    if package_type == PackageType.CONTROL_PACKAGE_SETUP_OUTPUTS:
        if protocol_version >= 2:
            if len(payload) < 1:
                raise RemoteProtocolError("SETUP_OUTPUTS reply is empty, expected a recipe id")
            return SetupOutputsReply(payload[0], split_names(payload[1:], "SETUP_OUTPUTS reply"))
        return SetupOutputsReply(None, split_names(payload, "SETUP_OUTPUTS reply"))
    if package_type == PackageType.CONTROL_PACKAGE_SETUP_INPUTS:
        if len(payload) < 1:
            raise RemoteProtocolError("SETUP_INPUTS reply is empty, expected a recipe id")
        return SetupInputsReply(payload[0], split_names(payload[1:], "SETUP_INPUTS reply"))
    if package_type == PackageType.CONTROL_PACKAGE_START:
        return StartReply(_flag(payload, "START reply"))
    if package_type == PackageType.CONTROL_PACKAGE_PAUSE:
        return PauseReply(_flag(payload, "PAUSE reply"))
    if package_type == PackageType.DATA_PACKAGE:
        if protocol_version >= 2:
            if len(payload) < 1:
                raise RemoteProtocolError("DATA_PACKAGE payload is empty, expected a recipe id")
            return OutputData(payload[0], bytes(payload[1:]))
        return OutputData(None, bytes(payload))
    if package_type == PackageType.TEXT_MESSAGE:
        return decode_text_message(payload, protocol_version, from_controller=True)
    raise RemoteProtocolError(
        f"unknown RTDE package type {package_type} ({_printable(package_type)})"
    )


def _printable(package_type: int) -> str:
    char = chr(package_type)
    return repr(char) if char.isprintable() else "not a letter"
