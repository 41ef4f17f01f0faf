"""The primary/secondary clients (blocking and asyncio) against the simulator's primary server."""

from __future__ import annotations

import asyncio
import socket
import struct
import threading
from collections.abc import AsyncIterator, Awaitable, Callable, Iterator
from typing import TypeVar

import pytest

from urwire import errors
from urwire.enums import ReportLevel, RobotMode
from urwire.primary import (
    ErrorCodeMessage,
    KeyMessage,
    Message,
    RobotMessage,
    RobotState,
    RuntimeExceptionMessage,
    TextMessage,
    VersionMessage,
)
from urwire.primary.aio import AsyncPrimaryClient
from urwire.primary.client import PrimaryClient
from urwire.primary.session import (
    PROGRAM_STARTED,
    PROGRAM_STOPPED,
    ClientSession,
    ProgramError,
    ProgramWatch,
    prepare_program,
    wrap_program,
)
from urwire.sim.simulator import Simulator
from urwire.testing import advance_while_async, loopback_address, power_up
from urwire.version import ControllerVersion

pytestmark = pytest.mark.timeout(30)

TIMEOUT = 3.0
INITIAL_Q = (0.1, -1.2, 1.3, -0.4, 0.5, 0.6)

T = TypeVar("T")


def run(coroutine: Callable[[], Awaitable[T]]) -> T:
    async def bounded() -> T:
        return await asyncio.wait_for(coroutine(), 20)

    return asyncio.run(bounded())


def robot_mode(state: RobotState) -> int | None:
    data = state.robot_mode_data
    return None if data is None else int(data.robot_mode)


def mode_is(mode: RobotMode) -> Callable[[RobotState], bool]:
    return lambda state: robot_mode(state) == mode


def digital_outputs(state: RobotState) -> int:
    board = state.masterboard_data
    return -1 if board is None else board.digital_output_bits


@pytest.fixture
def sim() -> Iterator[Simulator]:
    simulator = Simulator(
        loopback_address(),
        initial_q=INITIAL_Q,
        rtde_port=None,
        dashboard_port=None,
        primary_port=0,
        secondary_port=0,
        realtime_port=None,
    )
    with simulator:
        assert "primary" in simulator.ports and "secondary" in simulator.ports
        yield simulator


@pytest.fixture
def client(sim: Simulator) -> Iterator[PrimaryClient]:
    with PrimaryClient(sim.host, sim.ports["primary"], timeout=TIMEOUT) as primary:
        yield primary


@pytest.fixture
def silent_server() -> Iterator[tuple[str, int]]:
    """A port that accepts connections (in the kernel's backlog) and never sends anything."""
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(4)
        yield "127.0.0.1", listener.getsockname()[1]


@pytest.fixture
def closed_port() -> tuple[str, int]:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return "127.0.0.1", probe.getsockname()[1]


def serve_once(payload: bytes) -> tuple[str, int, threading.Thread, socket.socket]:
    """A one-connection server that sends ``payload`` and then holds the connection open."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    listener.settimeout(TIMEOUT)

    def serve() -> None:
        try:
            conn, _ = listener.accept()
        except OSError:
            return
        with conn:
            conn.sendall(payload)
            conn.settimeout(TIMEOUT)
            try:
                while conn.recv(4096):
                    pass
            except OSError:
                pass

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    return "127.0.0.1", listener.getsockname()[1], thread, listener


VERSION = VersionMessage("URControl", 5, 24, 0, 7, "01-01-2025, 00:00:00").encode()


# -- script text (sans-IO) -----------------------------------------------------------------------


def test_wrap_program_indents_statements_into_a_def() -> None:
    text = wrap_program(["textmsg(1)", "if True:", "  sync()", "end"], "my_prog")
    assert text == "def my_prog():\n  textmsg(1)\n  if True:\n    sync()\n  end\nend\n"


@pytest.mark.parametrize("name", ["1abc", "a-b", "", "x" * 32])
def test_wrap_program_refuses_bad_names(name: str) -> None:
    with pytest.raises(errors.InvalidValueError):
        wrap_program("sync()", name)


def test_prepare_program_keeps_a_def_and_wraps_statements() -> None:
    assert prepare_program("# c\ndef go():\n  sync()\nend") == (
        "go",
        "# c\ndef go():\n  sync()\nend\n",
    )
    name, text = prepare_program('textmsg("a")')
    assert name.startswith("urwire_")
    assert text == f'def {name}():\n  textmsg("a")\nend\n'
    assert prepare_program("sync()", name="mine")[0] == "mine"
    with pytest.raises(errors.InvalidValueError, match="no feedback"):
        prepare_program("sec side():\n  sync()\nend\n")
    with pytest.raises(errors.InvalidValueError, match="'go'"):
        prepare_program("def go():\nend\n", name="other")
    with pytest.raises(errors.InvalidValueError):
        prepare_program("  \n")


def test_program_watch_follows_started_then_stopped() -> None:
    watch = ProgramWatch("prog")
    assert not watch.feed(KeyMessage(0, 0, PROGRAM_STOPPED, "prog"))  # an earlier run ending
    assert not watch.feed(KeyMessage(0, 0, PROGRAM_STARTED, "other"))
    assert PROGRAM_STARTED in watch.waiting_for
    assert not watch.feed(KeyMessage(0, 0, PROGRAM_STARTED, "prog"))
    assert PROGRAM_STOPPED in watch.waiting_for
    assert not watch.feed(ErrorCodeMessage(1, 0, ReportLevel.WARNING, text="just a warning"))
    assert watch.feed(KeyMessage(0, 0, PROGRAM_STOPPED, "prog"))


def test_program_watch_raises_at_faults_and_exceptions() -> None:
    with pytest.raises(ProgramError) as info:
        ProgramWatch("p").feed(ErrorCodeMessage(153, 2, ReportLevel.FAULT, text="joint fault"))
    assert info.value.code == 153 and info.value.line is None
    assert "C153" in str(info.value) and "joint fault" in str(info.value)
    with pytest.raises(ProgramError) as info:
        ProgramWatch("p").feed(RuntimeExceptionMessage(4, 7, "bad thing"))
    assert (info.value.line, info.value.column, info.value.text) == (4, 7, "bad thing")
    assert isinstance(info.value, errors.ScriptError)


def test_session_skips_a_message_that_does_not_decode() -> None:
    session = ClientSession("test")
    session.new_connection()
    broken = struct.pack(">iB", 5 + 10, 20) + b"\0" * 8 + bytes([0xFE, 3])  # VERSION, no body
    received = session.receive_data(broken + VERSION)
    assert session.decode_errors == 1
    assert [type(m) for m in received] == [VersionMessage]
    assert session.version == ControllerVersion(5, 24, 0, 7)


# -- connecting ----------------------------------------------------------------------------------


def test_connect_reads_the_version_message(sim: Simulator, client: PrimaryClient) -> None:
    assert client.connected
    assert client.version == sim.robot.version == ControllerVersion(5, 24, 0, 1234)
    assert client.version_message.project_name == "URControl"
    assert client.recent_messages[0] == client.version_message


def test_default_ports() -> None:
    assert PrimaryClient("127.0.0.1").port == 30001
    assert PrimaryClient("127.0.0.1", secondary=True).port == 30002
    assert PrimaryClient("127.0.0.1", 4000, secondary=True).port == 4000


def test_silent_server_times_out_naming_the_version_message(
    silent_server: tuple[str, int],
) -> None:
    client = PrimaryClient(*silent_server, timeout=0.3)
    with pytest.raises(errors.TimeoutError, match="VERSION"):
        client.connect()
    assert not client.connected
    with pytest.raises(errors.NotConnectedError):
        client.state()


def test_refused_connection(closed_port: tuple[str, int]) -> None:
    with pytest.raises(errors.ConnectionLostError, match="cannot connect"):
        PrimaryClient(*closed_port, timeout=1).connect()


def test_state_times_out_when_none_arrives() -> None:
    host, port, thread, listener = serve_once(VERSION)
    with listener, PrimaryClient(host, port, timeout=TIMEOUT) as client:
        assert client.version == ControllerVersion(5, 24, 0, 7)
        with pytest.raises(errors.TimeoutError, match="robot state"):
            client.state(timeout=0.3)
    thread.join(TIMEOUT)


def test_broken_framing_ends_the_connection() -> None:
    host, port, thread, listener = serve_once(VERSION + struct.pack(">iB", 2, 16))
    client = PrimaryClient(host, port, timeout=TIMEOUT)
    with listener, pytest.raises(errors.ConnectionLostError) as info:
        client.connect()  # may already see the broken header
        client.state(timeout=2)
    assert isinstance(info.value.__cause__, errors.RemoteProtocolError)
    assert "5-byte header" in str(info.value)
    client.close()
    thread.join(TIMEOUT)


# -- robot state ---------------------------------------------------------------------------------


def test_state_is_decoded(sim: Simulator, client: PrimaryClient) -> None:
    state = client.state()
    assert robot_mode(state) == RobotMode.POWER_OFF == sim.robot.robot_mode
    assert state.joint_data is not None
    assert state.joint_data.q_actual == pytest.approx(INITIAL_Q)
    assert state.joint_data.q_actual == pytest.approx(tuple(sim.robot.q))
    assert state.configuration_data is not None and state.cartesian_info is not None
    assert client.latest_state is not None


def test_power_on_and_brake_release_change_the_robot_mode(
    sim: Simulator, client: PrimaryClient
) -> None:
    client.power_on()
    state = client.wait_for_state(mode_is(RobotMode.IDLE))
    assert state.robot_mode_data is not None and state.robot_mode_data.is_robot_power_on
    client.brake_release()
    client.wait_for_state(mode_is(RobotMode.RUNNING))
    assert sim.robot.robot_mode == RobotMode.RUNNING
    client.power_off()
    client.wait_for_state(mode_is(RobotMode.POWER_OFF))


def test_wait_for_state_times_out(client: PrimaryClient) -> None:
    with pytest.raises(errors.TimeoutError, match="satisfying"):
        client.wait_for_state(mode_is(RobotMode.RUNNING), timeout=0.3)


# -- programs ------------------------------------------------------------------------------------


def test_run_script_waits_for_started_and_stopped(client: PrimaryClient, sim: Simulator) -> None:
    power_up(sim.robot)
    keys = client.messages(kind=(KeyMessage, TextMessage))
    client.run_script('def greet():\n  textmsg("hello")\n  sleep(0.2)\nend\n')
    seen = [next(keys), next(keys), next(keys)]
    assert [
        (type(m).__name__, getattr(m, "title", ""), getattr(m, "text", None)) for m in seen
    ] == [
        ("KeyMessage", PROGRAM_STARTED, "greet"),
        ("TextMessage", "", "hello"),
        ("KeyMessage", PROGRAM_STOPPED, "greet"),
    ]


def test_run_script_wraps_statements(sim: Simulator, client: PrimaryClient) -> None:
    power_up(sim.robot)
    client.run_script("set_standard_digital_out(2, True)", name="set_two")
    assert sim.robot.digital_out & 0b100
    client.wait_for_state(lambda s: digital_outputs(s) & 0b100 != 0)
    stopped = [m for m in client.recent_messages if isinstance(m, KeyMessage)][-1]
    assert (stopped.title, stopped.text) == (PROGRAM_STOPPED, "set_two")


def test_bad_program_raises_script_error_with_line_and_column(client: PrimaryClient) -> None:
    with pytest.raises(errors.ScriptError) as info:
        client.run_script('def bad():\n  textmsg("x"\nend\n')
    error = info.value
    assert isinstance(error, ProgramError)
    assert (error.program, error.line, error.column) == ("bad", 2, 10)
    assert "syntax_error" in error.text


def test_runtime_error_raises_script_error(client: PrimaryClient, sim: Simulator) -> None:
    power_up(sim.robot)
    program = "def oops():\n  sync()\n  set_standard_digital_out(9, True)\nend\n"
    with pytest.raises(ProgramError) as info:
        client.run_script(program)
    assert (info.value.line, info.value.column) == (3, 3)
    assert "out of range" in info.value.text and "9" in info.value.text


def test_read_only_interface_raises_c210(sim: Simulator, client: PrimaryClient) -> None:
    sim.robot.remote_control = False
    with pytest.raises(ProgramError) as info:
        client.run_script("sync()")
    assert info.value.code == 210


def test_timeout_names_the_message_still_awaited(client: PrimaryClient, sim: Simulator) -> None:
    power_up(sim.robot)
    with pytest.raises(errors.TimeoutError, match=f"{PROGRAM_STOPPED} of program 'long'"):
        client.run_script("def long():\n  sleep(30)\nend\n", timeout=0.5)
    stops = client.messages(kind=KeyMessage)
    client.stop_program()
    message = next(stops)
    assert (message.title, message.text) == (PROGRAM_STOPPED, "long")


def test_messages_iterator_times_out(client: PrimaryClient) -> None:
    with pytest.raises(errors.TimeoutError, match="a message"):
        next(client.messages(timeout=0.3, kind=KeyMessage))


def test_messages_sees_robot_states(client: PrimaryClient) -> None:
    kinds: list[type[Message]] = []
    for message in client.messages():
        kinds.append(type(message))
        if RobotState in kinds:
            break
    assert RobotState in kinds


# -- secondary -----------------------------------------------------------------------------------


def test_secondary_port(sim: Simulator) -> None:
    power_up(sim.robot)
    with PrimaryClient(
        sim.host, sim.ports["secondary"], timeout=TIMEOUT, secondary=True
    ) as secondary:
        assert secondary.version == sim.robot.version
        assert secondary.state().joint_data is not None
        secondary.send_script("sec outputs():\n  set_standard_digital_out(3, True)\nend")
        secondary.wait_for_state(lambda s: digital_outputs(s) & 0b1000 != 0)
        secondary.run_script("set_standard_digital_out(3, False)")
        secondary.wait_for_state(lambda s: digital_outputs(s) & 0b1000 == 0)


# -- losing and closing the connection -----------------------------------------------------------


def test_dropped_connection_raises_connection_lost(sim: Simulator, client: PrimaryClient) -> None:
    client.state()
    stream = client.messages(kind=RobotMessage)
    sim.drop_connections()
    with pytest.raises(errors.ConnectionLostError):
        client.wait_for_state(lambda _: False)
    assert not client.connected
    with pytest.raises(errors.ConnectionLostError):
        client.state()
    with pytest.raises(errors.ConnectionLostError):
        next(stream)
    with pytest.raises(errors.ConnectionLostError):
        client.send_script("sync()")
    client.reconnect()
    assert client.connected
    assert client.state().joint_data is not None


def test_close_joins_the_reader_and_ends_iterators(client: PrimaryClient) -> None:
    reader = client._reader
    assert reader is not None and reader.is_alive()
    stream = client.messages(kind=KeyMessage)
    client.close()
    assert not reader.is_alive()
    assert list(stream) == []
    with pytest.raises(errors.NotConnectedError):
        client.state()
    client.close()


# -- asyncio -------------------------------------------------------------------------------------


def test_async_client_version_state_and_modes(sim: Simulator) -> None:
    async def scenario() -> None:
        async with AsyncPrimaryClient(sim.host, sim.ports["primary"], timeout=TIMEOUT) as client:
            assert client.version == sim.robot.version
            state = await client.state()
            assert state.joint_data is not None
            assert state.joint_data.q_actual == pytest.approx(INITIAL_Q)
            await client.power_on()
            await client.wait_for_state(mode_is(RobotMode.IDLE))
            await client.brake_release()
            await client.wait_for_state(mode_is(RobotMode.RUNNING))

    run(scenario)


def test_async_client_programs(sim: Simulator) -> None:
    power_up(sim.robot)

    async def scenario() -> None:
        async with AsyncPrimaryClient(sim.host, sim.ports["primary"], timeout=TIMEOUT) as client:
            keys = client.messages(kind=KeyMessage)
            await client.run_script("def hop():\n  sleep(0.1)\nend\n")
            assert [(m.title, m.text) async for m in _take(keys, 2)] == [
                (PROGRAM_STARTED, "hop"),
                (PROGRAM_STOPPED, "hop"),
            ]
            with pytest.raises(ProgramError) as info:
                await client.run_script('def bad():\n  textmsg("x"\nend\n')
            assert (info.value.line, info.value.column) == (2, 10)
            with pytest.raises(errors.TimeoutError, match="of program 'long'"):
                await client.run_script("def long():\n  sleep(30)\nend\n", 0.3)
            await client.stop_program()
            with pytest.warns(DeprecationWarning, match="use run_script"):
                await client.send_script_blocking("def old():\n  sleep(0.05)\nend\n")

    run(scenario)


def test_the_blocking_client_keeps_send_script_blocking(
    client: PrimaryClient, sim: Simulator
) -> None:
    power_up(sim.robot)
    keys = client.messages(kind=KeyMessage)
    client.send_script_blocking("def kept():\n  sleep(0.05)\nend\n")
    assert [(m.title, m.text) for m in (next(keys), next(keys))] == [
        (PROGRAM_STARTED, "kept"),
        (PROGRAM_STOPPED, "kept"),
    ]


def test_async_client_silent_server(silent_server: tuple[str, int]) -> None:
    async def scenario() -> None:
        client = AsyncPrimaryClient(*silent_server, timeout=0.3)
        with pytest.raises(errors.TimeoutError, match="VERSION"):
            await client.connect()
        assert not client.connected

    run(scenario)


@pytest.fixture
def virtual_sim() -> Iterator[Simulator]:
    simulator = Simulator(
        loopback_address(),
        clock="virtual",
        rtde_port=None,
        dashboard_port=None,
        primary_port=0,
        secondary_port=None,
        realtime_port=None,
    )
    with simulator:
        yield simulator


def state_time(state: RobotState) -> float:
    assert state.robot_mode_data is not None
    return state.robot_mode_data.timestamp / 1e6


def test_async_state_after_a_blocked_loop_is_the_newest(virtual_sim: Simulator) -> None:
    sim = virtual_sim

    async def scenario() -> None:
        async with AsyncPrimaryClient(sim.host, sim.ports["primary"], timeout=TIMEOUT) as client:
            await advance_while_async(sim, client.state())
            sim.advance(2.0)  # synchronous: the event loop reads nothing meanwhile
            state = await client.state()
            assert sim.time - 0.1 < state_time(state) <= sim.time  # states come at 10 Hz
            sim.advance(2.0)
            found = await client.wait_for_state(lambda state: True)
            assert sim.time - 0.1 < state_time(found) <= sim.time

    run(scenario)


def test_async_messages_after_a_blocked_loop_start_from_then(virtual_sim: Simulator) -> None:
    sim = virtual_sim

    async def scenario() -> None:
        async with AsyncPrimaryClient(sim.host, sim.ports["primary"], timeout=TIMEOUT) as client:
            await advance_while_async(sim, client.state())
            sim.advance(2.0)  # about 20 states wait in the socket
            created_at = sim.time
            states = client.messages(kind=RobotState)
            first = await advance_while_async(sim, anext(states))
            assert created_at < state_time(first) <= created_at + 0.1
            assert states.dropped == 0

    run(scenario)


def test_async_client_connection_lost(sim: Simulator) -> None:
    async def scenario() -> None:
        async with AsyncPrimaryClient(sim.host, sim.ports["secondary"], timeout=TIMEOUT) as client:
            await client.state()
            stream = client.messages()
            sim.drop_connections()
            with pytest.raises(errors.ConnectionLostError):
                async for _ in stream:
                    pass
            with pytest.raises(errors.ConnectionLostError):
                await client.state()
            await client.reconnect()
            assert (await client.state()).joint_data is not None

    run(scenario)


async def _take(stream: AsyncIterator[T], count: int) -> AsyncIterator[T]:
    """The first ``count`` items of an async iterator."""
    for _ in range(count):
        yield await stream.__anext__()
