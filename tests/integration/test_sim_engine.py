"""The simulator engine: virtual time, test hooks, typed faults, restarts, one scheduler."""

from __future__ import annotations

import itertools
import threading
import warnings
from collections.abc import Iterator

import pytest

from urwire import errors
from urwire.enums import RobotMode, RuntimeState, SafetyMode
from urwire.primary import PrimaryClient
from urwire.rtde.client import RTDEClient
from urwire.sim import faults
from urwire.sim.simulator import DEFAULT_PORTS, ClockError, Simulator
from urwire.testing import loopback_address, loopback_block

# Every other interface off (rtde_port is each test's choice).
ONLY_RTDE = {f"{interface}_port": None for interface in DEFAULT_PORTS if interface != "rtde"}

MOVES = """def moves():
  movej([0.4, -1.3, 1.1, -1.2, -1.5, 0.2], a=1.2, v=0.8)
  write_output_integer_register(5, 1)
  movel(p[0.3, -0.2, 0.4, 0, 3.14, 0], a=0.5, v=0.2)
  write_output_integer_register(5, 2)
end
"""


@pytest.fixture
def vsim() -> Iterator[Simulator]:
    with Simulator(loopback_address(), clock="virtual", rtde_port=0, **ONLY_RTDE) as sim:
        yield sim


def running(sim: Simulator) -> None:
    """Power on and release the brakes in virtual time."""
    with sim.robot.lock:
        sim.robot.power_on()
        sim.robot.brake_release()
    sim.wait_until(lambda: sim.robot.robot_mode == RobotMode.RUNNING, 1.0, what="RUNNING")


def test_the_virtual_clock_stands_still_until_told(vsim: Simulator) -> None:
    start = vsim.time
    threading.Event().wait(0.05)  # wall-clock: wall time passes, robot time must not
    assert vsim.time == start
    assert vsim.advance(1.0) == 500
    assert vsim.time == pytest.approx(start + 1.0)
    vsim.step(3)
    assert vsim.robot.step_count == round(start / vsim.period) + 503


def test_a_client_sees_one_package_per_step_advanced(vsim: Simulator) -> None:
    with RTDEClient(vsim.host, vsim.rtde_port, timeout=5) as rtde:
        rtde.setup_outputs(["timestamp", "actual_q"], frequency=500)
        rtde.start()
        vsim.advance(0.1)
        stamps = [rtde.receive().timestamp for _ in range(50)]
        assert stamps == pytest.approx([stamps[0] + 0.002 * i for i in range(50)])
        with pytest.raises(errors.TimeoutError):
            rtde.receive(timeout=0.2)  # nothing more until the clock advances


def test_a_fifty_kilobyte_upload_delays_no_package_on_the_virtual_clock(vsim: Simulator) -> None:
    lines = [f"  write_output_integer_register(1, {i})" for i in range(1800)]
    program = "def big():\n" + "\n".join(lines) + "\nend\n"
    assert len(program) > 50_000
    with Simulator(loopback_address(), clock="virtual", rtde_port=0, primary_port=0) as sim:
        running(sim)
        with (
            RTDEClient(sim.host, sim.rtde_port, timeout=5) as rtde,
            PrimaryClient(sim.host, sim.ports["primary"], timeout=5) as primary,
        ):
            rtde.setup_outputs(["timestamp", "output_int_register_1"], frequency=500)
            rtde.start()
            sim.advance(0.02)
            primary.send_script(program)
            sim.wait_until(lambda: sim.scripts.running_program == "big", 2.0, what="upload")
            sim.advance(0.2)
            stamps = []
            while True:
                try:
                    stamps.append(rtde.receive(timeout=0.3).timestamp)
                except errors.TimeoutError:
                    break
    assert len(stamps) > 100
    spacing = {round((b - a) / 0.002) for a, b in itertools.pairwise(stamps)}
    assert spacing == {1}  # every step produced its package: none late, none missing


def run_moves(sim: Simulator) -> list[tuple[float, ...]]:
    running(sim)
    assert sim.scripts.start_program(MOVES, "moves")
    trace: list[tuple[float, ...]] = []
    for _ in range(400):
        sim.step(5)
        trace.append((*sim.robot.q, *sim.robot.value("actual_TCP_pose")))
    return trace


def test_virtual_time_is_deterministic_to_the_bit() -> None:
    traces = []
    for _ in range(2):
        sim = Simulator(clock="virtual", rtde_port=None, **ONLY_RTDE)
        traces.append(run_moves(sim))
    assert traces[0] == traces[1]
    assert traces[0][0] != traces[0][-1]  # it moved


def test_wait_until_steps_the_virtual_clock_through_a_program(vsim: Simulator) -> None:
    running(vsim)
    vsim.scripts.start_program(MOVES, "moves")
    start = vsim.time
    vsim.wait_until(lambda: vsim.robot.output_ints[5] == 2, 30.0, what="both moves")
    assert vsim.time > start + 0.5  # the moves take simulated seconds, not wall seconds
    vsim.wait_until(lambda: vsim.robot.runtime_state == RuntimeState.STOPPED, 1.0)


def test_wait_until_names_what_it_waited_for(vsim: Simulator) -> None:
    before = vsim.time
    with pytest.raises(errors.TimeoutError, match="the door to open"):
        vsim.wait_until(lambda: False, 0.5, what="the door to open")
    assert vsim.time == pytest.approx(before + 0.5)


def test_wait_until_on_the_wall_clock_polls() -> None:
    with Simulator(loopback_address(), rtde_port=0, **ONLY_RTDE) as sim:
        start = sim.robot.step_count
        sim.wait_until(lambda: sim.robot.step_count >= start + 10, 5.0, what="ten steps")
        with pytest.raises(errors.TimeoutError, match="never"):
            sim.wait_until(lambda: False, 0.05, what="never")


def test_stepping_the_wall_clock_is_refused() -> None:
    sim = Simulator(rtde_port=None, **ONLY_RTDE)
    with pytest.raises(ClockError, match="clock='virtual'"):
        sim.advance(1.0)
    with pytest.raises(ClockError):
        sim.step()


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "1"])
def test_advance_rejects_bad_durations(vsim: Simulator, bad: object) -> None:
    with pytest.raises(errors.InvalidValueError):
        vsim.advance(bad)  # type: ignore[arg-type]


def test_an_unknown_clock_mode_is_refused() -> None:
    with pytest.raises(errors.InvalidValueError, match="'wall' or 'virtual'"):
        Simulator(clock="fast")  # type: ignore[arg-type]


def test_realtime_is_deprecated_but_works() -> None:
    with pytest.warns(DeprecationWarning, match="clock="):
        sim = Simulator(rtde_port=None, realtime=True, **ONLY_RTDE)
    assert sim.clock == "wall"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        fast = Simulator(loopback_address(), rtde_port=0, realtime=False, **ONLY_RTDE)
    with fast:
        start = fast.robot.step_count
        fast.wait_until(lambda: fast.robot.step_count > start + 1000, 10.0)


def test_inputs_set_by_the_test_reach_rtde_clients(vsim: Simulator) -> None:
    with RTDEClient(vsim.host, vsim.rtde_port, timeout=5) as rtde:
        rtde.setup_outputs(
            ["actual_digital_input_bits", "standard_analog_input1", "tool_analog_input0"]
        )
        rtde.start()
        vsim.set_digital_input(3, True)
        vsim.set_digital_input(17, True)
        vsim.set_analog_input(1, 0.0125)
        vsim.set_analog_input(0, 2.5, tool=True)
        vsim.step()
        package = rtde.receive()
    assert package.actual_digital_input_bits == (1 << 3) | (1 << 17)
    assert package.standard_analog_input1 == 0.0125
    assert package.tool_analog_input0 == 2.5
    vsim.set_digital_input(3, False)
    assert vsim.robot.digital_in == 1 << 17


@pytest.mark.parametrize(
    ("call", "args"),
    [
        ("set_digital_input", (18, True)),
        ("set_digital_input", (-1, True)),
        ("set_digital_input", (0, "yes")),
        ("set_analog_input", (2, 1.0)),
        ("set_analog_input", (0, float("inf"))),
        ("set_analog_input", (0, "1")),
    ],
)
def test_test_hooks_reject_bad_input(vsim: Simulator, call: str, args: tuple[object, ...]) -> None:
    with pytest.raises(errors.InvalidValueError):
        getattr(vsim, call)(*args)


def test_injected_safety_faults_stop_the_arm(vsim: Simulator) -> None:
    running(vsim)
    vsim.inject(faults.ProtectiveStop())
    assert vsim.robot.safety_mode == SafetyMode.PROTECTIVE_STOP
    vsim.inject(faults.EmergencyStop())
    assert vsim.robot.safety_mode == SafetyMode.ROBOT_EMERGENCY_STOP
    assert vsim.robot.robot_mode == RobotMode.POWER_OFF


def test_injected_stream_faults(vsim: Simulator) -> None:
    with RTDEClient(vsim.host, vsim.rtde_port, timeout=5) as rtde:
        rtde.setup_outputs(["timestamp"])
        rtde.start()
        vsim.inject(faults.StallStream())
        vsim.step(5)
        with pytest.raises(errors.TimeoutError):
            rtde.receive(timeout=0.2)
        vsim.inject(faults.StallStream(stalled=False))
        vsim.inject(faults.SkipPackages(every=2))
        vsim.inject(faults.SplitPackages())
        vsim.step(10)
        stamps = [rtde.receive().timestamp for _ in range(5)]
        assert {round((b - a) / 0.002) for a, b in itertools.pairwise(stamps)} == {2}
        vsim.inject(faults.DropConnections())
        with pytest.raises(errors.ConnectionLostError):
            for _ in range(10):
                rtde.receive(timeout=1)
    vsim.inject(faults.RejectProtocolV2())
    vsim.inject(faults.MessageMidHandshake("busy"))
    with RTDEClient(vsim.host, vsim.rtde_port, timeout=5) as rtde:
        assert rtde.protocol_version == 1
        assert [m.message for m in rtde.messages] == ["busy"]


def test_inject_refuses_what_is_not_a_fault(vsim: Simulator) -> None:
    with pytest.raises(errors.InvalidValueError, match="not a fault"):
        vsim.inject("protective stop")  # type: ignore[arg-type]


def test_a_stopped_simulator_starts_again() -> None:
    sim = Simulator(loopback_address(), rtde_port=0, **ONLY_RTDE)
    with sim, RTDEClient(sim.host, sim.rtde_port, timeout=5) as rtde:
        rtde.setup_outputs(["timestamp"])
    assert not sim.running
    with sim, RTDEClient(sim.host, sim.rtde_port, timeout=5) as rtde:
        rtde.setup_outputs(["timestamp"])
        rtde.start()
        assert rtde.receive().timestamp > 40.0


def urwire_threads() -> list[str]:
    return sorted(t.name for t in threading.enumerate() if t.name.startswith("urwire-sim"))


def test_every_simulator_of_a_process_shares_one_clock_and_one_io_thread() -> None:
    before = urwire_threads()
    with Simulator.fleet(3, loopback_block(3)[0], rtde_port=0, **ONLY_RTDE) as fleet:
        with Simulator(loopback_address(), rtde_port=0, **ONLY_RTDE):
            assert urwire_threads() == ["urwire-sim-clock", "urwire-sim-io"]
        steps = [sim.robot.step_count for sim in fleet]
        fleet[0].wait_until(
            lambda: all(s.robot.step_count > n + 5 for s, n in zip(fleet, steps, strict=True))
        )
    assert urwire_threads() == before


def test_receive_many_drains_what_arrived_and_to_arrays_makes_columns(vsim: Simulator) -> None:
    from urwire.rtde.arrays import to_arrays

    with RTDEClient(vsim.host, vsim.rtde_port, timeout=5) as rtde:
        rtde.setup_outputs(["timestamp", "actual_q", "robot_mode", "actual_digital_input_bits"])
        rtde.start()
        vsim.set_digital_input(16, True)
        vsim.advance(0.2)
        packages: list[object] = []
        while len(packages) < 100:
            packages += rtde.receive_many()
        with pytest.raises(errors.TimeoutError):
            rtde.receive_many(timeout=0.1)
    columns = to_arrays(packages)  # type: ignore[arg-type]
    assert columns["timestamp"].shape == (100,)
    assert list(columns["timestamp"]) == [p.timestamp for p in packages]  # type: ignore[attr-defined]
    assert columns["actual_q"].shape == (100, 6)
    assert columns["actual_q"][0].tolist() == list(packages[0].actual_q)  # type: ignore[attr-defined]
    assert columns["robot_mode"].dtype.name == "int32"
    assert columns["actual_digital_input_bits"].dtype.name == "uint64"
    assert set(columns["actual_digital_input_bits"].tolist()) == {1 << 16}


def test_receive_many_honours_its_limit_on_both_clients(vsim: Simulator) -> None:
    import asyncio

    from urwire.rtde.aio import AsyncRTDEClient
    from urwire.rtde.arrays import to_arrays

    with RTDEClient(vsim.host, vsim.rtde_port, timeout=5) as rtde:
        rtde.setup_outputs(["timestamp"])
        rtde.start()
        vsim.step(10)
        first = rtde.receive_many(max_packages=4)
        assert len(first) == 4
        with pytest.raises(errors.InvalidValueError):
            rtde.receive_many(max_packages=0)

    async def follow() -> list[float]:
        async with AsyncRTDEClient(vsim.host, vsim.rtde_port, timeout=5) as aio:
            await aio.setup_outputs(["timestamp"])
            await aio.start()
            await asyncio.to_thread(vsim.step, 10)
            stamps: list[float] = []
            while len(stamps) < 10:
                stamps += [p.timestamp for p in await aio.receive_many(max_packages=3)]
            return stamps

    stamps = asyncio.run(follow())
    assert stamps == pytest.approx([stamps[0] + 0.002 * i for i in range(10)])
    with pytest.raises(errors.InvalidValueError, match="at least one"):
        to_arrays([])
