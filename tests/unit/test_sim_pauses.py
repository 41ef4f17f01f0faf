"""Compiles keep the collector's full passes and long lock holds off the clock, without leaking."""

from __future__ import annotations

import gc
import sys
from collections.abc import Iterator

import pytest

from urwire.sim import Simulator, pauses
from urwire.sim.program_runner import RunnerEnvironment
from urwire.sim.robot import SimulatedRobot
from urwire.sim.simulator import DEFAULT_PORTS
from urwire.sim.urscript.runner import URScriptRunner
from urwire.testing import large_program

# Every interface off: this simulator is on the default 127.0.0.1, where the docs' examples
# listen on the controller's fixed ports.
NO_PORTS = dict.fromkeys(f"{interface}_port" for interface in DEFAULT_PORTS)


@pytest.fixture
def own_collector() -> Iterator[None]:
    """The collector's settings as this test found them, whatever it does to them."""
    threshold, interval, on = gc.get_threshold(), sys.getswitchinterval(), pauses.enabled()
    try:
        yield
    finally:
        gc.unfreeze()
        gc.set_threshold(*threshold)
        sys.setswitchinterval(interval)
        pauses.set_enabled(on)
        pauses.freeze_compiled(False)


@pytest.mark.usefixtures("own_collector")
@pytest.mark.parametrize("simulator_process", [False, True])
def test_no_full_pass_runs_while_compiling_and_the_settings_come_back(
    simulator_process: bool,
) -> None:
    pauses.set_enabled(True)
    pauses.freeze_compiled(simulator_process)
    gc.unfreeze()
    threshold, interval = gc.get_threshold(), sys.getswitchinterval()
    full_passes: list[int] = []

    def watch(phase: str, info: dict[str, int]) -> None:
        if phase == "start" and info["generation"] == 2:
            full_passes.append(1)

    gc.callbacks.append(watch)
    try:
        with pauses.compiling():
            with pauses.compiling():  # a second simulator compiling at the same time
                kept = [[i] for i in range(200_000)]  # survivors, as a compile's closures are
            assert gc.get_threshold()[2] > threshold[2]  # still compiling: no full pass yet
        frozen = gc.get_freeze_count()
    finally:
        gc.callbacks.remove(watch)
    assert not full_passes
    assert gc.get_threshold() == threshold
    assert sys.getswitchinterval() == interval
    if simulator_process:
        assert frozen >= len(kept)  # what the compile built is out of the collector's way
    else:
        assert frozen == 0  # inside another program: its garbage is not kept frozen


@pytest.mark.usefixtures("own_collector")
def test_switched_off_it_changes_nothing() -> None:
    pauses.set_enabled(False)
    pauses.freeze_compiled(True)
    threshold, interval = gc.get_threshold(), sys.getswitchinterval()
    with pauses.compiling():
        assert gc.get_threshold() == threshold
        assert sys.getswitchinterval() == interval
    assert gc.get_freeze_count() == 0


@pytest.mark.usefixtures("own_collector")
def test_while_a_clock_runs_no_thread_holds_the_interpreter_for_long() -> None:
    pauses.set_enabled(True)
    interval = sys.getswitchinterval()
    with Simulator(clock="virtual", **NO_PORTS) as sim:
        assert sim.ports == {}  # it listens nowhere, so it cannot clash with anyone
        assert sys.getswitchinterval() <= pauses.CLOCK_SWITCH_INTERVAL
    assert sys.getswitchinterval() == interval


@pytest.mark.parametrize("how", ["stopped", "finished"])
def test_a_dropped_program_leaves_no_cycles_so_a_frozen_one_is_freed_too(how: str) -> None:
    robot = SimulatedRobot()
    runner = URScriptRunner(RunnerEnvironment(robot, lambda _message: None))
    runner.compile(large_program(20_000, name="upload", seconds=0.0), "upload")
    runner.start()
    if how == "stopped":
        runner.stop()
    else:
        for _ in range(100):
            if not runner.step():
                break
        else:
            pytest.fail("the program did not finish")
    gc.collect()
    gc.set_debug(gc.DEBUG_SAVEALL)  # what the collector would free stays in gc.garbage
    try:
        del runner
        gc.collect()
        # Other threads of the session may leave garbage too: look for this program's parts.
        left = {type(o).__name__ for o in gc.garbage} & {"URScriptRunner", "Interpreter", "cell"}
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
    assert not left, f"the program left reference cycles for the collector: {sorted(left)}"
