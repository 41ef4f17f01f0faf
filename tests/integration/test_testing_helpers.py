"""urwire.testing's helpers for tests on the virtual clock: power_up, advance_while (and its
asyncio twin advance_while_async), driven."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator

import pytest

from urwire import errors
from urwire.enums import RobotMode
from urwire.primary import PrimaryClient
from urwire.primary.messages import KeyMessage
from urwire.rtde.aio import AsyncRTDEClient
from urwire.sim.simulator import Simulator
from urwire.testing import advance_while, advance_while_async, driven, loopback_address, power_up


@pytest.fixture
def vsim() -> Iterator[Simulator]:
    with Simulator(
        loopback_address(), clock="virtual", timing="fast", rtde_port=None, realtime_port=None
    ) as sim:
        yield sim


def test_power_up_steps_a_virtual_clock_through_every_phase(vsim: Simulator) -> None:
    timing = vsim.robot.timing
    start = vsim.time
    power_up(vsim)
    assert vsim.robot.robot_mode == RobotMode.RUNNING
    # POWER_OFF -> BOOTING -> POWER_ON -> IDLE -> RUNNING, each phase in robot time
    phases = timing.booting + timing.power_on + timing.brake_release
    assert vsim.time - start == pytest.approx(phases, abs=2 * vsim.period)


def test_power_up_times_out_in_robot_time(vsim: Simulator) -> None:
    start = vsim.time
    with pytest.raises(errors.TimeoutError, match="RUNNING"):
        power_up(vsim, timeout=0.05)  # shorter than booting + power on + brake release
    assert vsim.time - start == pytest.approx(0.05, abs=vsim.period)
    assert vsim.robot.robot_mode != RobotMode.RUNNING


def test_advance_while_returns_what_the_blocking_call_got(vsim: Simulator) -> None:
    power_up(vsim)
    with PrimaryClient(vsim.host, timeout=3) as primary:
        keys = primary.messages(timeout=5, kind=KeyMessage)
        primary.send_script("def waits():\n  sleep(0.5)\nend\n")
        started = advance_while(vsim, lambda: next(keys))
        stopped = advance_while(vsim, lambda: next(keys))
    assert (started.title, stopped.title) == ("PROGRAM_XXX_STARTED", "PROGRAM_XXX_STOPPED")
    wind_down = vsim.robot.timing.program_stop
    # exact in robot time: the sleep, one step to end, the wind-down
    elapsed = (stopped.timestamp - started.timestamp) / 1e6
    assert elapsed == pytest.approx(0.5 + wind_down, abs=2 * vsim.period)
    assert vsim.time >= stopped.timestamp / 1e6


def test_advance_while_raises_what_the_call_raised(vsim: Simulator) -> None:
    def fails() -> None:
        raise ValueError("from the call")

    with pytest.raises(ValueError, match="from the call"):
        advance_while(vsim, fails)


def test_advance_while_gives_up_after_its_robot_time(vsim: Simulator) -> None:
    power_up(vsim)
    with PrimaryClient(vsim.host, timeout=3) as primary:
        keys = primary.messages(timeout=3, kind=KeyMessage)
        primary.send_script("def long():\n  sleep(60)\nend\n")
        advance_while(vsim, lambda: next(keys))  # started
        start = vsim.time
        with pytest.raises(errors.TimeoutError, match="the end of the program"):
            advance_while(vsim, lambda: next(keys), timeout=2.0, what="the end of the program")
        assert vsim.time - start == pytest.approx(2.0, abs=vsim.period)


def test_a_driven_client_moves_robot_time_only_while_a_call_waits(vsim: Simulator) -> None:
    power_up(vsim)
    with driven(vsim, PrimaryClient(vsim.host, timeout=3)) as primary:
        assert repr(primary).startswith("<driven ")
        keys = primary.messages(timeout=5, kind=KeyMessage)  # an iterator: driven too
        primary.send_script("def waits():\n  sleep(0.5)\nend\n")
        started = next(keys)
        still = vsim.time
        threading.Event().wait(0.05)  # wall-clock: wall time passes between calls, robot time not
        assert vsim.time == still
        stopped = next(keys)
    assert (started.title, stopped.title) == ("PROGRAM_XXX_STARTED", "PROGRAM_XXX_STOPPED")
    elapsed = (stopped.timestamp - started.timestamp) / 1e6
    assert elapsed == pytest.approx(0.5 + vsim.robot.timing.program_stop, abs=2 * vsim.period)
    assert driven(vsim, primary) is primary  # driving twice would step from two threads


def test_a_driven_call_gives_up_after_its_robot_time(vsim: Simulator) -> None:
    power_up(vsim)
    with driven(vsim, PrimaryClient(vsim.host, timeout=3), timeout=0.5) as primary:
        keys = primary.messages(timeout=3, kind=KeyMessage)
        start = vsim.time
        with pytest.raises(errors.TimeoutError, match=r"the next item of messages\(\)"):
            next(keys)  # no program runs: no message comes
        assert vsim.time - start == pytest.approx(0.5, abs=vsim.period)


def test_advance_while_async_awaits_with_the_clock_moving() -> None:
    with Simulator(
        loopback_address(), clock="virtual", rtde_port=0, dashboard_port=None,
        primary_port=None, secondary_port=None, realtime_port=None,
    ) as sim:  # fmt: skip

        async def main() -> None:
            async with AsyncRTDEClient(sim.host, sim.ports["rtde"], timeout=3) as rtde:
                await rtde.setup_outputs(["timestamp"])
                await rtde.start()
                first = await advance_while_async(sim, rtde.receive())
                second = await advance_while_async(sim, rtde.receive())
                assert second.timestamp - first.timestamp == pytest.approx(0.002, abs=1e-9)
                with pytest.raises(ValueError, match="from the awaitable"):
                    await advance_while_async(sim, failing())
                start = sim.time
                never = asyncio.Event()
                with pytest.raises(errors.TimeoutError, match="an event nobody sets"):
                    await advance_while_async(
                        sim, never.wait(), timeout=0.1, what="an event nobody sets"
                    )
                assert sim.time - start == pytest.approx(0.1, abs=1e-9)  # 50 steps, no more

        async def failing() -> None:
            raise ValueError("from the awaitable")

        asyncio.run(asyncio.wait_for(main(), 30))


def test_xdist_workers_draw_addresses_from_separate_shares(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from urwire.testing import loopback_address, loopback_block

    seen: dict[str, set[int]] = {}
    for worker in ("gw0", "gw1", "gw2"):
        monkeypatch.setenv("PYTEST_XDIST_WORKER", worker)
        monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", "3")
        picks = {int(loopback_address(ports=()).rsplit(".", 1)[1]) for _ in range(100)}
        picks |= {int(h.rsplit(".", 1)[1]) for h in loopback_block(5, ports=())}
        assert all(10 <= last <= 249 for last in picks)
        seen[worker] = picks
    assert not seen["gw0"] & seen["gw1"] and not seen["gw1"] & seen["gw2"]
    assert not seen["gw0"] & seen["gw2"]
    monkeypatch.setenv("PYTEST_XDIST_WORKER", "gw0")
    assert len(loopback_block(100, ports=())) == 100  # larger than a share: the whole range


def test_sim_process_starts_again_elsewhere_when_its_address_was_taken_meanwhile(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import socket

    from urwire import testing
    from urwire.dashboard import DashboardClient

    taken = loopback_address()
    picks = iter([taken])  # the first pick, then the real ones
    monkeypatch.setattr(testing, "loopback_address", lambda: next(picks, "") or loopback_address())
    # Another process binds the picked address after the check, before the child does.
    with socket.create_server((taken, 30004)):
        with testing.sim_process() as sim:
            assert sim.host != taken
            with DashboardClient(sim.host, timeout=5) as dashboard:
                assert dashboard.robot_model() == "UR5"
        clash = pytest.raises(TimeoutError, match="Address already in use")
        with clash, testing.sim_process(taken):  # an address the caller chose is not replaced
            pass
