"""Blocking and asyncio dashboard clients against a small scripted line server on loopback."""

from __future__ import annotations

import asyncio
import contextlib
import select
import socket
import threading
import time
from collections.abc import Callable, Iterator, Sequence

import pytest

from urwire import errors
from urwire.dashboard import AsyncDashboardClient, DashboardClient
from urwire.dashboard.commands import GREETING, ProgramStateReply
from urwire.enums import ProgramState, RobotMode, SafetyMode

CLOSE = object()
"""In a handler's reply list: close the connection after sending the lines before it."""

CLOSE_UNREAD = object()
"""In a handler's reply list: after the lines before it, close once the client's next command has
arrived, without reading it, as a server whose close of an idle connection crosses the command
(the client's system then sees a reset, not an orderly end)."""

Reply = str | Sequence[object] | None
Handler = Callable[[str, int], Reply]
"""handler(line, connection number starting at 1) -> reply line(s); None closes without reply."""


class ScriptedServer:
    """A dashboard-like server on 127.0.0.1: greeting, ``PolyscopeVersion``, then a handler."""

    def __init__(
        self,
        handler: Handler,
        *,
        greeting: str = GREETING,
        version: str = "URSoftware 5.24.0.1234 (Oct 04 2025)",
    ) -> None:
        self.handler = handler
        self.greeting = greeting
        self.version = version
        self.received: list[str] = []
        self.connections = 0
        self.closed = threading.Event()
        self._stop = threading.Event()
        self._listener = socket.create_server(("127.0.0.1", 0))
        self._listener.settimeout(0.05)
        self.port: int = self._listener.getsockname()[1]
        self._threads: list[threading.Thread] = []
        self._current: socket.socket | None = None
        self._accepter = threading.Thread(target=self._accept, daemon=True)
        self._accepter.start()

    def push(self, line: str) -> None:
        """Send an unsolicited line on the newest connection."""
        assert self._current is not None
        self._current.sendall(f"{line}\n".encode())

    def hang_up(self) -> None:
        """Close the newest connection from this side (its serving thread ends)."""
        assert self._current is not None
        self._current.shutdown(socket.SHUT_RDWR)

    def stop(self) -> None:
        self._stop.set()
        self._accepter.join(timeout=5)
        for thread in self._threads:
            thread.join(timeout=5)
        self._listener.close()

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._listener.accept()
            except (TimeoutError, OSError):
                continue
            self.connections += 1
            self._current = conn
            thread = threading.Thread(target=self._serve, args=(conn, self.connections))
            thread.start()
            self._threads.append(thread)

    def _serve(self, conn: socket.socket, number: int) -> None:
        conn.settimeout(0.05)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # push() must not be held back
        try:
            with conn:
                self._converse(conn, number)
        finally:
            self.closed.set()  # only once the socket is closed: a test waits on it to go on

    def _converse(self, conn: socket.socket, number: int) -> None:
        conn.sendall((self.greeting + "\n").encode())
        buffer = b""
        while not self._stop.is_set():
            try:
                data = conn.recv(4096)
            except TimeoutError:
                continue
            except OSError:
                return
            if not data:
                return
            buffer += data
            while b"\n" in buffer:
                raw, buffer = buffer.split(b"\n", 1)
                line = raw.decode().rstrip()
                self.received.append(line)
                if not self._answer(conn, line, number):
                    return

    def _answer(self, conn: socket.socket, line: str, number: int) -> bool:
        reply: Reply = self.version if line == "PolyscopeVersion" else self.handler(line, number)
        if reply is None:
            return False
        items: Sequence[object] = [reply] if isinstance(reply, str) else reply
        lines = []
        keep_open = True
        unread = False
        for item in items:
            if item is CLOSE or item is CLOSE_UNREAD:
                keep_open, unread = False, item is CLOSE_UNREAD
                break
            lines.append(f"{item}\n")
        if lines:
            conn.sendall("".join(lines).encode())  # one send: strays arrive with the reply
        if unread:
            assert select.select([conn], [], [], 5)[0], "the client sent no next command"
        return keep_open


@pytest.fixture
def serve() -> Iterator[Callable[..., ScriptedServer]]:
    servers: list[ScriptedServer] = []

    def start(handler: Handler, **kwargs: str) -> ScriptedServer:
        server = ScriptedServer(handler, **kwargs)
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.stop()


def table(replies: dict[str, Reply]) -> Handler:
    def handler(line: str, _: int) -> Reply:
        return replies.get(line, f"could not understand: '{line}'")

    return handler


# -- blocking client -------------------------------------------------------------------------------


def test_connect_reads_greeting_and_version(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({"robotmode": "Robotmode: RUNNING"}))
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.connected
        assert dashboard.controller_version == (5, 24, 0, 1234)
        assert dashboard.version_info is not None
        assert dashboard.version_info.build_date == "Oct 04 2025"
        assert dashboard.robot_mode() is RobotMode.RUNNING
    assert server.received == ["PolyscopeVersion", "robotmode"]
    assert not dashboard.connected


def test_wrong_greeting_is_rejected(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({}), greeting="SSH-2.0-OpenSSH_9.6")
    dashboard = DashboardClient("127.0.0.1", server.port, timeout=2)
    with pytest.raises(errors.RemoteProtocolError, match="not a dashboard server"):
        dashboard.connect()
    assert not dashboard.connected
    with pytest.raises(errors.NotConnectedError):
        dashboard.robot_mode()


def test_typed_results(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(
        table(
            {
                "safetymode": "Safetymode: PROTECTIVE_STOP",
                "programState": "PLAYING pick.urp",
                "get loaded program": "No program loaded",
                "is in remote control": "true",
                "get serial number": "20194499999",
                "load /programs/pick.urp": "Loading program: /programs/pick.urp",
                "popup hello world": "showing popup",
                "clear operational mode": "No longer controlling the operational mode. "
                "Current operational mode: 'MANUAL'.",
            }
        )
    )
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.safety_mode() is SafetyMode.PROTECTIVE_STOP
        assert dashboard.program_state() == ProgramStateReply(ProgramState.PLAYING, "pick.urp")
        assert dashboard.loaded_program() is None
        assert dashboard.is_in_remote_control() is True
        assert dashboard.serial_number() == "20194499999"
        assert dashboard.load("/programs/pick.urp") == "/programs/pick.urp"
        dashboard.popup("hello world")
        assert dashboard.clear_operational_mode() is not None
        assert dashboard.send("fly") == "could not understand: 'fly'"


def test_failure_reply_raises_dashboard_error(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(
        table({"load /x.urp": "File not found: /x.urp", "play": "Failed to execute: play"})
    )
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        with pytest.raises(errors.DashboardError) as info:
            dashboard.load("/x.urp")
        assert info.value.command == "load /x.urp"
        assert info.value.reply == "File not found: /x.urp"
        with pytest.raises(errors.DashboardError, match="play"):
            dashboard.play()
        with pytest.raises(errors.DashboardError, match="could not understand"):
            dashboard.save_log()


def test_version_gating_happens_before_sending(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({}), version="URSoftware 5.4.0.80000 (Jan 01 2019)")
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        with pytest.raises(errors.VersionError) as info:
            dashboard.serial_number()
        message = str(info.value)
        assert "get serial number" in message and "5.6.0" in message and "5.4.0.80000" in message
        with pytest.raises(errors.VersionError, match="getUserRole"):
            dashboard.get_user_role()
    assert server.received == ["PolyscopeVersion"]


def test_cb3_gating(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(
        table({"getUserRole": "OPERATOR"}), version="URSoftware 3.15.7.106331 (Jul 19 2021)"
    )
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.get_user_role() == "OPERATOR"
        with pytest.raises(errors.VersionError, match="not available on CB3"):
            dashboard.safety_status()
        with pytest.raises(errors.VersionError, match="is in remote control"):
            dashboard.is_in_remote_control()
    assert "safetystatus" not in server.received


def test_bad_argument_is_refused_before_sending(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({}))
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        with pytest.raises(errors.InvalidValueError):
            dashboard.popup("two\nlines")
        with pytest.raises(errors.InvalidValueError):
            dashboard.set_operational_mode("sideways")
        with pytest.raises(errors.InvalidValueError):
            dashboard.send("robotmode\nrobotmode")
    assert server.received == ["PolyscopeVersion"]


def test_stray_lines_do_not_shift_replies(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(
        table(
            {
                "robotmode": ["Robotmode: IDLE", "an extra line", "", GREETING],
                "safetymode": "Safetymode: NORMAL",
                "get robot model": "UR5",
            }
        )
    )
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.robot_mode() is RobotMode.IDLE
        assert dashboard.safety_mode() is SafetyMode.NORMAL
        assert dashboard.robot_model() == "UR5"
        assert [d.line for d in dashboard.discarded] == ["an extra line", GREETING]


def test_line_pushed_between_commands_is_dropped(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({"robotmode": "Robotmode: IDLE", "get robot model": "UR5"}))
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.robot_mode() is RobotMode.IDLE
        server.push("Robotmode: POWER_OFF")  # received before the next command is sent
        assert dashboard.robot_model() == "UR5"
        assert [d.line for d in dashboard.discarded] == ["Robotmode: POWER_OFF"]


def test_async_line_pushed_between_commands_is_dropped(
    serve: Callable[..., ScriptedServer],
) -> None:
    server = serve(table({"robotmode": "Robotmode: IDLE", "get robot model": "UR5"}))

    async def scenario() -> None:
        async with AsyncDashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
            assert await dashboard.robot_mode() is RobotMode.IDLE
            server.push("UR3")  # already received when the next command is queued
            assert await dashboard.robot_model() == "UR5"
            assert [d.line for d in dashboard.discarded] == ["UR3"]

    run(scenario)


def test_late_reply_after_timeout_is_not_the_next_answer(
    serve: Callable[..., ScriptedServer],
) -> None:
    release = threading.Event()
    calls: list[str] = []

    def handler(line: str, _: int) -> Reply:
        calls.append(line)
        if line == "robotmode" and calls.count("robotmode") == 1:
            release.wait(5)
            return "Robotmode: POWER_OFF"
        return {"robotmode": "Robotmode: IDLE", "get robot model": "UR10"}.get(line, "?")

    server = serve(handler)
    with DashboardClient("127.0.0.1", server.port, timeout=0.2) as dashboard:
        with pytest.raises(errors.TimeoutError, match="robotmode"):
            dashboard.robot_mode()
        release.set()
        assert dashboard.robot_mode() is RobotMode.IDLE
        assert dashboard.robot_model() == "UR10"
        assert any(d.line == "Robotmode: POWER_OFF" for d in dashboard.discarded)
        assert dashboard.connected
    assert server.connections == 1


def test_late_reply_of_another_command(serve: Callable[..., ScriptedServer]) -> None:
    release = threading.Event()

    def handler(line: str, _: int) -> Reply:
        if line == "get robot model":
            release.wait(5)
            return "UR5"
        return "Safetymode: NORMAL" if line == "safetymode" else "?"

    server = serve(handler)
    with DashboardClient("127.0.0.1", server.port, timeout=0.2) as dashboard:
        with pytest.raises(errors.TimeoutError, match="get robot model"):
            dashboard.robot_model()
        release.set()
        assert dashboard.safety_mode() is SafetyMode.NORMAL
        assert [d.line for d in dashboard.discarded] == ["UR5"]


def test_reconnects_after_the_server_closed_an_idle_connection(
    serve: Callable[..., ScriptedServer],
) -> None:
    def handler(line: str, number: int) -> Reply:
        if line == "robotmode" and number == 1:
            return ["Robotmode: IDLE", CLOSE]
        return {"robotmode": "Robotmode: RUNNING", "power on": "Powering on"}.get(line, "?")

    server = serve(handler)
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.robot_mode() is RobotMode.IDLE
        assert server.closed.wait(5)
        dashboard.power_on()  # nothing was sent on the dead connection: safe to reconnect
        assert dashboard.robot_mode() is RobotMode.RUNNING
    assert server.connections == 2
    assert server.received.count("power on") == 1


def _closing_as_power_on_arrives(line: str, number: int) -> Reply:
    if line == "robotmode" and number == 1:
        return ["Robotmode: IDLE", CLOSE_UNREAD]
    return {"power on": "Powering on"}.get(line, "?")


def test_a_command_the_server_reset_unread_is_sent_again_on_a_new_connection(
    serve: Callable[..., ScriptedServer],
) -> None:
    server = serve(_closing_as_power_on_arrives)
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.robot_mode() is RobotMode.IDLE
        dashboard.power_on()  # sent on the connection the server was closing: reset, unread
    assert server.connections == 2
    assert server.received.count("power on") == 1  # read only on the new connection


def test_query_is_retried_once_after_connection_loss(serve: Callable[..., ScriptedServer]) -> None:
    def handler(line: str, number: int) -> Reply:
        if number == 1:
            return None  # close without answering
        return "Robotmode: IDLE"

    server = serve(handler)
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.robot_mode() is RobotMode.IDLE
    assert server.connections == 2


def test_state_change_is_not_retried(serve: Callable[..., ScriptedServer]) -> None:
    def handler(line: str, number: int) -> Reply:
        if line == "play" and number == 1:
            return None
        return "Robotmode: IDLE"

    server = serve(handler)
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        with pytest.raises(errors.ConnectionLostError, match="not retried"):
            dashboard.play()
        assert server.received.count("play") == 1
        assert dashboard.robot_mode() is RobotMode.IDLE  # a new connection
    assert server.connections == 2


def test_query_gives_up_after_one_retry(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(lambda line, number: None)
    dashboard = DashboardClient("127.0.0.1", server.port, timeout=2)
    dashboard.connect()
    with pytest.raises(errors.ConnectionLostError, match="robotmode"):
        dashboard.robot_mode()
    dashboard.close()
    assert server.received.count("robotmode") == 2


def test_power_on_wait_polls_until_idle(serve: Callable[..., ScriptedServer]) -> None:
    modes = iter(["POWER_OFF", "POWER_ON", "POWER_ON"])

    def handler(line: str, _: int) -> Reply:
        if line == "power on":
            return "Powering on"
        if line == "robotmode":
            return f"Robotmode: {next(modes, 'IDLE')}"
        return "?"

    server = serve(handler)
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        dashboard.power_on(wait=True, timeout=5)
    assert server.received == ["PolyscopeVersion", "power on", *["robotmode"] * 4]


def _powered_by_a_popup() -> Handler:
    """The robot reaches IDLE only after some other caller has shown a popup."""
    shown = threading.Event()

    def handler(line: str, _: int) -> Reply:
        if line == "power on":
            return "Powering on"
        if line.startswith("popup"):
            shown.set()
            return "showing popup"
        if line == "robotmode":
            return f"Robotmode: {'IDLE' if shown.is_set() else 'POWER_OFF'}"
        return "?"

    return handler


def test_other_threads_send_while_a_wait_polls(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(_powered_by_a_popup())
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        failures: list[BaseException] = []

        def power_on() -> None:
            try:
                dashboard.power_on(wait=True, timeout=5)
            except BaseException as exc:
                failures.append(exc)

        waiter = threading.Thread(target=power_on)
        waiter.start()
        while server.received.count("robotmode") < 2 and waiter.is_alive():
            threading.Event().wait(0.01)  # wall-clock: the client's wall-clock poll is under test
        dashboard.popup("go")  # not blocked by the waiting thread: the lock is free between polls
        waiter.join(timeout=10)
        assert not waiter.is_alive()
        assert failures == []


def test_async_tasks_send_while_a_wait_polls(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(_powered_by_a_popup())

    async def scenario() -> None:
        async with AsyncDashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
            waiting = asyncio.ensure_future(dashboard.power_on(wait=True, timeout=5))
            while server.received.count("robotmode") < 2 and not waiting.done():
                await asyncio.sleep(0.01)  # wall-clock: the client's poll is under test
            await dashboard.popup("go")
            await asyncio.wait_for(waiting, 10)

    run(scenario)


def test_wait_times_out_naming_the_state(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({"brake release": "Brake releasing", "robotmode": "Robotmode: IDLE"}))
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        with pytest.raises(errors.TimeoutError, match="robot mode RUNNING") as info:
            dashboard.brake_release(wait=True, timeout=0.2)
        assert "IDLE" in str(info.value)
    assert server.received.count("robotmode") >= 1


def test_load_wait_polls_program_state(serve: Callable[..., ScriptedServer]) -> None:
    states = iter(["STOPPED <unnamed>", "STOPPED other.urp"])

    def handler(line: str, _: int) -> Reply:
        if line.startswith("load "):
            return f"Loading program: {line[5:]}"
        if line == "programState":
            return next(states, "STOPPED pick.urp")
        return "?"

    server = serve(handler)
    with DashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
        assert dashboard.load("/programs/pick.urp", wait=True, timeout=5) == "/programs/pick.urp"
    assert server.received.count("programState") == 3


def test_quit_closes_the_client(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({"quit": ["Disconnected", CLOSE]}))
    dashboard = DashboardClient("127.0.0.1", server.port, timeout=2)
    dashboard.connect()
    dashboard.quit()
    assert not dashboard.connected
    with pytest.raises(errors.NotConnectedError):
        dashboard.robot_mode()


def test_connection_refused() -> None:
    with socket.create_server(("127.0.0.1", 0)) as probe:
        port = probe.getsockname()[1]
    with pytest.raises(errors.ConnectionLostError, match="cannot connect"):
        DashboardClient("127.0.0.1", port, timeout=1).connect()


def test_not_connected_and_bad_timeout() -> None:
    with pytest.raises(errors.NotConnectedError, match="connect"):
        DashboardClient("127.0.0.1", 1).robot_mode()
    with pytest.raises(errors.InvalidValueError):
        DashboardClient("127.0.0.1", timeout=0)


# -- asyncio client --------------------------------------------------------------------------------


def run(coroutine_factory: Callable[[], object]) -> None:
    asyncio.run(asyncio.wait_for(coroutine_factory(), 10))  # type: ignore[arg-type]


def test_async_a_command_the_server_reset_unread_is_sent_again(
    serve: Callable[..., ScriptedServer],
) -> None:
    server = serve(_closing_as_power_on_arrives)

    async def scenario() -> None:
        async with AsyncDashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
            assert await dashboard.robot_mode() is RobotMode.IDLE
            await dashboard.power_on()

    run(scenario)
    assert server.connections == 2
    assert server.received.count("power on") == 1


def test_async_commands_and_gating(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(
        table(
            {
                "robotmode": ["Robotmode: IDLE", "an extra line"],
                "safetymode": "Safetymode: NORMAL",
                "load /x.urp": "File not found: /x.urp",
            }
        ),
        version="URSoftware 5.4.0.80000 (Jan 01 2019)",
    )

    async def scenario() -> None:
        async with AsyncDashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
            assert dashboard.controller_version == (5, 4, 0, 80000)
            assert await dashboard.robot_mode() is RobotMode.IDLE
            assert await dashboard.safety_mode() is SafetyMode.NORMAL
            with pytest.raises(errors.DashboardError, match="File not found"):
                await dashboard.load("/x.urp")
            with pytest.raises(errors.VersionError, match=r"5\.6\.0"):
                await dashboard.serial_number()
            assert [d.line for d in dashboard.discarded] == ["an extra line"]

    run(scenario)
    assert "get serial number" not in server.received


def test_async_wrong_greeting(serve: Callable[..., ScriptedServer]) -> None:
    server = serve(table({}), greeting="hello")

    async def scenario() -> None:
        dashboard = AsyncDashboardClient("127.0.0.1", server.port, timeout=2)
        with pytest.raises(errors.RemoteProtocolError, match="greeted"):
            await dashboard.connect()
        assert not dashboard.connected

    run(scenario)


def test_async_reconnects_after_a_close_that_came_while_the_loop_was_blocked(
    serve: Callable[..., ScriptedServer],
) -> None:
    server = serve(table({"robotmode": "Robotmode: IDLE", "power on": "Powering on"}))

    async def scenario() -> None:
        async with AsyncDashboardClient("127.0.0.1", server.port, timeout=2) as dashboard:
            assert await dashboard.robot_mode() is RobotMode.IDLE
            server.push("a stray line")
            server.hang_up()
            # Blocking the event loop: the line and the close wait in the socket, the close
            # behind the line, as the blocking client finds them.
            assert server.closed.wait(5)
            time.sleep(0.05)  # wall-clock: a socket server, no simulator; the close arrives
            await dashboard.power_on()  # nothing was sent on the dead connection: reconnect
            assert await dashboard.robot_mode() is RobotMode.IDLE
            assert [d.line for d in dashboard.discarded] == ["a stray line"]

    run(scenario)
    assert server.connections == 2
    assert server.received.count("power on") == 1


def test_async_late_reply_and_reconnect(serve: Callable[..., ScriptedServer]) -> None:
    release = threading.Event()
    calls: list[str] = []

    def handler(line: str, number: int) -> Reply:
        calls.append(line)
        if line == "robotmode" and calls.count("robotmode") == 1:
            release.wait(5)
            return "Robotmode: POWER_OFF"
        if line == "programState" and number == 1:
            return None  # connection lost: the query is retried on a new connection
        if line == "stop" and number == 2:
            return None  # connection lost: a state change is not retried
        return {
            "robotmode": "Robotmode: IDLE",
            "programState": "STOPPED a.urp",
        }.get(line, "?")

    server = serve(handler)

    async def scenario() -> None:
        async with AsyncDashboardClient("127.0.0.1", server.port, timeout=0.2) as dashboard:
            with pytest.raises(errors.TimeoutError, match="robotmode"):
                await dashboard.robot_mode()
            release.set()
            assert await dashboard.robot_mode() is RobotMode.IDLE
            state = await dashboard.program_state()
            assert state == ProgramStateReply(ProgramState.STOPPED, "a.urp")
            with pytest.raises(errors.ConnectionLostError, match="stop"):
                await dashboard.stop()

    run(scenario)
    assert server.connections == 2
    assert calls.count("stop") == 1


def test_async_wait_polls(serve: Callable[..., ScriptedServer]) -> None:
    modes = iter(["PROTECTIVE_STOP", "PROTECTIVE_STOP"])

    def handler(line: str, _: int) -> Reply:
        if line == "unlock protective stop":
            return "Protective stop releasing"
        if line == "safetymode":
            return f"Safetymode: {next(modes, 'NORMAL')}"
        if line == "quit":
            return ["Disconnected", CLOSE]
        return "?"

    server = serve(handler)

    async def scenario() -> None:
        dashboard = AsyncDashboardClient("127.0.0.1", server.port, timeout=2)
        await dashboard.connect()
        await dashboard.unlock_protective_stop(wait=True, timeout=5)
        await dashboard.quit()
        assert not dashboard.connected
        with pytest.raises(errors.NotConnectedError):
            await dashboard.safety_mode()
        with contextlib.suppress(errors.Error):
            await dashboard.close()

    run(scenario)
    assert server.received.count("safetymode") == 3
