"""Socket builtins: ``socket_open``/``socket_close``, the ``socket_send_*`` and
``socket_read_*`` functions, ``socket_get_var``/``socket_set_var``.

The program is the TCP client, as on the controller; each socket has a name (default
``"socket_0"``) and several can be open at once. Connects and reads wait in the calling
URScript thread only: they poll their socket once per control step (see
:mod:`urwire.sim.urscript.script_sockets`). A read whose data is already there returns without
consuming a step. A timeout ends once both that much robot time and that much wall-clock time
have passed: the peer lives in wall-clock time, and a simulator catching up on a late step must
not time it out early. A read timeout of 0 or less waits until the read completes (or the peer
closes the connection). A read that times out returns the
"nothing read" value and leaves whatever part of a message had arrived in the buffer for the
next read, so a late message is never lost or split.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from urwire.sim.urscript.builtins.registry import (
    BuiltinError,
    _bool,
    _builtin,
    _finite,
    _int,
    _str,
)
from urwire.sim.urscript.builtins.strings import MAX_STRING, format_value
from urwire.sim.urscript.context import ScriptContext
from urwire.sim.urscript.script_sockets import (
    DEFAULT_SOCKET,
    OutboundRefusedError,
    ScriptSocket,
    SocketState,
)
from urwire.sim.urscript.values import type_name

if TYPE_CHECKING:
    from urwire.sim.urscript.builtins.registry import Steps

CONNECT_TIMEOUT = 2.0  # seconds socket_open waits, as on the controller
GET_VAR_TIMEOUT = 2.0  # seconds socket_get_var waits for its reply
MAX_VALUES = 30  # values one socket_read_* call may read
READS_PER_STEP = 10  # reads of one socket that return within one control step (URCL syncs as often)
_INT32 = struct.Struct(">i")

# A parser looks at the received bytes: None while the message is incomplete, else how many
# bytes it consumed and the value to return.
Parser = Callable[[bytearray], "tuple[int, Any] | None"]


def _name(value: Any) -> str:
    name = _str(value, "socket_name")
    return name or DEFAULT_SOCKET


def _count(value: Any) -> int:
    number = _int(value, "number")
    if not 1 <= number <= MAX_VALUES:
        raise BuiltinError(f"number must be 1 to {MAX_VALUES}, not {number}")
    return number


@dataclass(frozen=True, slots=True)  # one per timed wait, read at every step of it
class _Timeout:
    """A wait of ``steps`` control steps and at least ``seconds`` of wall-clock time."""

    steps: int
    seconds: float
    since: float = field(default_factory=time.monotonic)

    def expired(self, waited: int) -> bool:
        return waited >= self.steps and time.monotonic() - self.since >= self.seconds


def _timeout(ctx: ScriptContext, seconds: float) -> _Timeout:
    return _Timeout(ctx.steps(seconds), seconds)


def _wait_steps(ctx: ScriptContext, timeout: Any) -> _Timeout | None:
    """How long a read may wait: ``None`` (until done) for a timeout of 0 or less."""
    seconds = _finite(timeout, "timeout")
    return None if seconds <= 0.0 else _timeout(ctx, seconds)


def _read(
    ctx: ScriptContext, name: str, parse: Parser, limit: _Timeout | None, failed: Any
) -> Steps:
    """Wait until ``parse`` finds a whole message; ``failed`` on timeout or a closed socket.

    A read whose data is there returns at once, up to :data:`READS_PER_STEP` reads of one
    socket in a control step; a failed read still takes a step, so a loop reading a peer that
    floods it or has gone away lets the other threads run instead of spinning.
    """
    entry = ctx.sockets.get(name)
    if entry is not None and not entry.count_read(ctx.robot.step_count, READS_PER_STEP):
        yield
    waited = 0
    while True:
        entry = ctx.sockets.get(name)
        if entry is None or entry.state is not SocketState.OPEN:
            yield
            return failed
        entry.fill()
        found = parse(entry.received)
        if found is not None:
            used, value = found
            del entry.received[:used]
            return value
        if not entry.readable or (limit is not None and limit.expired(waited)):
            if waited == 0:
                yield
            return failed
        yield
        waited += 1


def _send(ctx: ScriptContext, name: str, data: bytes) -> bool:
    entry = ctx.sockets.get(name)
    return entry is not None and entry.send(data)


# -- opening and closing ---------------------------------------------------------------------


@_builtin("socket_open", "address", "port", ("socket_name", DEFAULT_SOCKET), blocking=True)
def socket_open(ctx: ScriptContext, address: Any, port: Any, socket_name: Any) -> Steps:
    """Connect to ``address:port``; True once connected (a step at the soonest), False after 2 s
    or when refused."""
    host = _str(address, "address").strip()
    number = _int(port, "port")
    name = _name(socket_name)
    try:
        entry: ScriptSocket = ctx.sockets.open(host, number, name)
    except OutboundRefusedError as exc:
        raise BuiltinError(str(exc)) from None
    ctx.watch_sockets()
    limit = _timeout(ctx, CONNECT_TIMEOUT)
    # A connect takes at least one control step, as on the controller: a peer that accepts
    # several of the program's sockets in turn (URCL) sees them a step apart, not at once.
    yield
    waited = 1
    while True:
        state = entry.poll_connect()
        if state is SocketState.OPEN:
            return True
        if state is SocketState.CLOSED:
            ctx.sockets.close(name)
            return False
        if limit.expired(waited):
            ctx.sockets.close(name)
            return False
        yield
        waited += 1
        if ctx.sockets.get(name) is not entry:  # closed or reopened by another thread
            return False


@_builtin("socket_close", ("socket_name", DEFAULT_SOCKET))
def socket_close(ctx: ScriptContext, socket_name: Any) -> None:
    ctx.sockets.close(_name(socket_name))


# -- sending ---------------------------------------------------------------------------------


def _text(value: Any) -> bytes:
    return format_value(value).encode("utf-8")


@_builtin("socket_send_string", "str", ("socket_name", DEFAULT_SOCKET))
def socket_send_string(ctx: ScriptContext, text: Any, socket_name: Any) -> bool:
    return _send(ctx, _name(socket_name), _text(text))


@_builtin("socket_send_line", "str", ("socket_name", DEFAULT_SOCKET))
def socket_send_line(ctx: ScriptContext, text: Any, socket_name: Any) -> bool:
    return _send(ctx, _name(socket_name), _text(text) + b"\n")


def _byte(value: Any, arg: str) -> int:
    number = _int(value, arg)
    if not 0 <= number <= 255:
        raise BuiltinError(f"{arg} must be a byte (0-255), not {number}")
    return number


@_builtin("socket_send_byte", "value", ("socket_name", DEFAULT_SOCKET))
def socket_send_byte(ctx: ScriptContext, value: Any, socket_name: Any) -> bool:
    return _send(ctx, _name(socket_name), bytes((_byte(value, "value"),)))


@_builtin("socket_send_bytes", "value", ("socket_name", DEFAULT_SOCKET))
def socket_send_bytes(ctx: ScriptContext, value: Any, socket_name: Any) -> bool:
    if not isinstance(value, list):
        raise BuiltinError(f"value must be a list of bytes, not {type_name(value)}")
    data = bytes(_byte(v, "value") for v in value)
    return _send(ctx, _name(socket_name), data)


def _int32(value: Any, arg: str) -> int:
    if isinstance(value, bool):
        return int(value)
    number = _finite(value, arg)
    result = math.trunc(number)
    if not -(2**31) <= result < 2**31:
        raise BuiltinError(f"{arg} {value} does not fit a 32-bit integer")
    return result


@_builtin("socket_send_int", "value", ("socket_name", DEFAULT_SOCKET))
def socket_send_int(ctx: ScriptContext, value: Any, socket_name: Any) -> bool:
    """Send a 32-bit integer in network byte order (big-endian)."""
    return _send(ctx, _name(socket_name), _INT32.pack(_int32(value, "value")))


@_builtin("socket_set_var", "name", "value", ("socket_name", DEFAULT_SOCKET))
def socket_set_var(ctx: ScriptContext, name: Any, value: Any, socket_name: Any) -> None:
    """Send ``SET <name> <value>\\n``."""
    variable = _str(name, "name")
    _send(ctx, _name(socket_name), f"SET {variable} {_int32(value, 'value')}\n".encode())


# -- reading ---------------------------------------------------------------------------------


def _count_reader(name: str, parser_for: Callable[[int], Parser], missing: float, doc: str) -> None:
    """Register ``name(number, socket_name, timeout)``: ``number`` values read with the parser
    made for that count; ``[0, missing, ...]`` when none arrive in time."""

    def read(ctx: ScriptContext, number: Any, socket_name: Any, timeout: Any) -> Steps:
        count = _count(number)
        failed = [0] + [missing] * count
        socket = _name(socket_name)
        return _read(ctx, socket, parser_for(count), _wait_steps(ctx, timeout), failed)

    read.__name__ = read.__qualname__ = name
    read.__doc__ = doc
    _builtin(name, "number", ("socket_name", DEFAULT_SOCKET), ("timeout", 2), blocking=True)(read)


def _binary_integers(number: int) -> Parser:
    size = 4 * number

    def parse(buffer: bytearray) -> tuple[int, Any] | None:
        if len(buffer) < size:
            return None
        values = list(struct.unpack_from(f">{number}i", buffer))
        return size, [number, *values]

    return parse


_count_reader(
    "socket_read_binary_integer",
    _binary_integers,
    -1,
    "``[n, v1..vn]`` of 32-bit big-endian integers; ``[0, -1, ...]`` on timeout.",
)


def _byte_list(number: int) -> Parser:
    def parse(buffer: bytearray) -> tuple[int, Any] | None:
        if len(buffer) < number:
            return None
        return number, [number, *buffer[:number]]

    return parse


_count_reader(
    "socket_read_byte_list",
    _byte_list,
    -1,
    "``[n, b1..bn]``; ``[0, -1, ...]`` on timeout.",
)


def _ascii_floats(number: int) -> Parser:
    nan = math.nan

    def parse(buffer: bytearray) -> tuple[int, Any] | None:
        start = buffer.find(b"(")
        if start < 0:
            return None
        end = buffer.find(b")", start)
        if end < 0:
            return None
        body = buffer[start + 1 : end].decode("ascii", "replace")
        fields = [f for f in body.replace(",", " ").split() if f]
        try:
            values = [float(f) for f in fields[:number]]
        except ValueError:
            return end + 1, [0] + [nan] * number
        found = len(values)
        return end + 1, [found, *values] + [nan] * (number - found)

    return parse


_count_reader(
    "socket_read_ascii_float",
    _ascii_floats,
    math.nan,
    "Read ``(f1, f2, ...)``: ``[n, f1..fn]``; ``[0, nan, ...]`` on timeout or a bad message.",
)


def _decode(data: bytes | bytearray) -> str:
    return bytes(data).decode("utf-8", "replace")


def _unescape(text: str) -> str:
    return text.replace("\\n", "\n").replace("\\r", "\r").replace("\\t", "\t")


def _string(prefix: bytes, suffix: bytes) -> Parser:
    def parse(buffer: bytearray) -> tuple[int, Any] | None:
        start = 0
        if prefix:
            found = buffer.find(prefix)
            if found < 0:
                return None
            start = found + len(prefix)
        if suffix:
            end = buffer.find(suffix, start)
            if end < 0:
                return None
            return end + len(suffix), _decode(buffer[start:end])[:MAX_STRING]
        if len(buffer) <= start:
            return None
        end = min(len(buffer), start + MAX_STRING)
        return end, _decode(buffer[start:end])

    return parse


@_builtin(
    "socket_read_string", ("socket_name", DEFAULT_SOCKET), ("prefix", ""), ("suffix", ""),
    ("interpret_escape", False), ("timeout", 2),
    blocking=True,
)  # fmt: skip
def socket_read_string(
    ctx: ScriptContext,
    socket_name: Any,
    prefix: Any,
    suffix: Any,
    interpret_escape: Any,
    timeout: Any,
) -> Steps:
    """What was received (between ``prefix`` and ``suffix`` when given); "" on timeout."""
    head = _str(prefix, "prefix").lstrip(" ")
    tail = _str(suffix, "suffix").lstrip(" ")
    if _bool(interpret_escape, "interpret_escape"):
        head, tail = _unescape(head), _unescape(tail)
    parse = _string(head.encode("utf-8"), tail.encode("utf-8"))
    return _read(ctx, _name(socket_name), parse, _wait_steps(ctx, timeout), "")


def _line(buffer: bytearray) -> tuple[int, Any] | None:
    end = buffer.find(b"\n")
    if end < 0:
        return None
    text = buffer[:end]
    if text.endswith(b"\r"):
        text = text[:-1]
    return end + 1, _decode(text)[:MAX_STRING]


@_builtin("socket_read_line", ("socket_name", DEFAULT_SOCKET), ("timeout", 2), blocking=True)
def socket_read_line(ctx: ScriptContext, socket_name: Any, timeout: Any) -> Steps:
    """One line without its ``\\n`` or ``\\r\\n``; "" on timeout."""
    return _read(ctx, _name(socket_name), _line, _wait_steps(ctx, timeout), "")


@_builtin("socket_get_var", "name", ("socket_name", DEFAULT_SOCKET), blocking=True)
def socket_get_var(ctx: ScriptContext, name: Any, socket_name: Any) -> Steps:
    """Send ``GET <name>\\n``; the integer of the reply ``<name> <int>\\n`` (0 if none)."""
    variable = _str(name, "name")
    target = _name(socket_name)
    if not _send(ctx, target, f"GET {variable}\n".encode()):
        return 0
    reply = yield from _read(ctx, target, _line, _timeout(ctx, GET_VAR_TIMEOUT), None)
    if not isinstance(reply, str):
        return 0
    parts = reply.split()
    if len(parts) != 2 or parts[0] != variable:
        return 0
    try:
        return int(parts[1])
    except ValueError:
        return 0
