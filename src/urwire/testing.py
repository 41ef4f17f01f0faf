"""Helpers for testing robot code against the simulator: loopback addresses, a subprocess sim,
and calls that advance the virtual clock while they wait."""

from __future__ import annotations

import asyncio
import contextlib
import inspect
import itertools
import os
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Awaitable, Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar, cast

from urwire.enums import RobotMode
from urwire.errors import TimeoutError

if TYPE_CHECKING:  # the simulator (and NumPy) load only where one is used
    from urwire.sim.robot import SimulatedRobot
    from urwire.sim.simulator import Simulator

T = TypeVar("T")

_LISTEN_RE = re.compile(r"^listening: (\w+) ([\d.]+):(\d+)$")
_ADDRESS_TAKEN = "Address already in use"  # how `urwire sim` reports a port bound by another
_PICK_ATTEMPTS = 3  # addresses sim_process() picks before it gives up on a clash
_counter = itertools.count(int(os.environ.get("URWIRE_TEST_ADDRESS_SEED", "0")) % 200)


def _free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError:
            return False
    return True


def _address_range(n: int) -> tuple[int, int]:
    """The first last-octet and how many addresses this process draws from (10 to 249).

    Under pytest-xdist each worker gets an equal share, unless ``n`` addresses must be
    consecutive and do not fit in one.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    try:
        index = int(worker.removeprefix("gw"))
        workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "0"))
    except ValueError:
        return 10, 240
    share = 240 // workers if workers > 0 else 240
    if not 0 <= index < workers or share < n:
        return 10, 240
    return 10 + index * share, share


def loopback_address(
    ports: Sequence[int] = (30004, 29999, 30001, 30002, 30003, 30020),
) -> str:
    """A 127.0.0.x address (x from 10 to 249) whose controller ports are free.

    ur_rtde always uses the controller's fixed ports, so each simulator gets its own address.
    The process id spreads parallel test runs over different addresses; each pytest-xdist
    worker draws from its own share of the range, so two workers never pick the same one.
    """
    first, count = _address_range(1)
    base = (os.getpid() * 7) % count
    for _ in range(count):
        last = first + (base + next(_counter)) % count
        host = f"127.0.0.{last}"
        if all(_free(host, port) for port in ports):
            return host
    raise RuntimeError("no free 127.0.0.x address with the controller ports available")


def loopback_block(
    n: int, ports: Sequence[int] = (30004, 29999, 30001, 30002, 30003, 30020)
) -> list[str]:
    """``n`` consecutive 127.0.0.x addresses (x from 10 to 249) whose controller ports are free.

    For fleets of simulators (``urwire sim --robots N``, ``Simulator.fleet``) that each serve
    the controller's fixed ports.
    """
    if not 1 <= n <= 240:
        raise ValueError(f"a block of 1 to 240 addresses, not {n}")
    start, count = _address_range(n)
    slots = count + 1 - n
    base = (os.getpid() * 7) % slots
    for _ in range(slots):
        first = start + (base + next(_counter)) % slots
        hosts = [f"127.0.0.{first + i}" for i in range(n)]
        if all(_free(host, port) for host in hosts for port in ports):
            return hosts
    raise RuntimeError(f"no {n} consecutive free 127.0.0.x addresses with the controller ports")


@dataclass
class SimProcess:
    """``urwire sim`` running in a child process (needed for clients that hold the GIL)."""

    host: str
    process: subprocess.Popen[str]
    ports: dict[str, int] = field(default_factory=dict)
    output: list[str] = field(default_factory=list)
    hosts: list[str] = field(default_factory=list)  # every robot's address (--robots)
    _ready: threading.Event = field(
        default_factory=threading.Event, init=False, repr=False, compare=False
    )

    def wait_for_output(self, text: str, timeout: float = 10.0) -> list[str]:
        """The output lines that contain ``text``, once at least one has been printed.

        The child's output arrives on a reader thread, a little after the child prints it;
        raises :class:`TimeoutError` (with the output so far) if no such line comes in time.
        """
        deadline = time.monotonic() + timeout
        while True:
            found = [line for line in list(self.output) if text in line]
            if found:
                return found
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"no output line with {text!r} within {timeout} s; output:\n"
                    + "\n".join(self.output)
                )
            time.sleep(0.02)

    def stop(self, timeout: float = 10.0) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout)
        if self.process.stdout is not None:
            self.process.stdout.close()


@contextlib.contextmanager
def sim_process(
    host: str | None = None,
    args: Sequence[str] = (),
    startup_timeout: float = 30.0,
    *,
    robots: int = 1,
) -> Iterator[SimProcess]:
    """Run ``python -m urwire sim`` on a loopback address until it listens; stop it after.

    With ``robots > 1`` it serves a fleet on consecutive addresses from ``host`` (default: a
    free block); ``SimProcess.hosts`` lists them. An address picked here was free when checked,
    but the child binds it a second or so later: if another process (a parallel test session)
    took it meanwhile, the child is started again on a newly picked address, three times at
    most. An address given as ``host`` is used as it is.
    """
    for attempt in range(1, _PICK_ATTEMPTS + 1):
        address = host
        if address is None:
            address = loopback_address() if robots == 1 else loopback_block(robots)[0]
        sim, reader = _launch(address, args, robots)
        try:
            retry = host is None and attempt < _PICK_ATTEMPTS
            if _until_ready(sim, reader, startup_timeout, retry=retry):
                break
        except BaseException:
            _end(sim, reader)
            raise
        _end(sim, reader)
    try:
        yield sim
    finally:
        _end(sim, reader)


def _launch(host: str, args: Sequence[str], robots: int) -> tuple[SimProcess, threading.Thread]:
    """Start ``urwire sim`` on ``host``; a thread collects its output into the result."""
    command = [sys.executable, "-m", "urwire", "sim", "--host", host, *args]
    if robots != 1:
        command += ["--robots", str(robots)]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1
    )
    sim = SimProcess(host, process)

    def read_output() -> None:
        assert process.stdout is not None
        for line in process.stdout:
            line = line.rstrip("\n")
            sim.output.append(line)
            match = _LISTEN_RE.match(line)
            if match:
                if match.group(2) == host:
                    sim.ports[match.group(1)] = int(match.group(3))
                if match.group(2) not in sim.hosts:
                    sim.hosts.append(match.group(2))
            if line.startswith("ready"):
                sim._ready.set()

    reader = threading.Thread(target=read_output, daemon=True)
    reader.start()
    return sim, reader


def _until_ready(sim: SimProcess, reader: threading.Thread, timeout: float, *, retry: bool) -> bool:
    """True once the child is ready; False if it could not bind and ``retry`` allows another."""
    deadline = time.monotonic() + timeout
    while not sim._ready.wait(0.05):
        exited = sim.process.poll() is not None
        if exited and retry:
            reader.join(timeout=5)  # the child's output ends with it: all of it is read
            if any(_ADDRESS_TAKEN in line for line in sim.output):
                return False
        if exited or time.monotonic() > deadline:
            raise TimeoutError(
                f"urwire sim on {sim.host} did not become ready within {timeout} s; "
                "output:\n" + "\n".join(sim.output)
            )
    return True


def _end(sim: SimProcess, reader: threading.Thread) -> None:
    sim.stop()
    reader.join(timeout=5)


def power_up(
    target: SimulatedRobot | Simulator, *, step: bool = False, timeout: float = 30.0
) -> None:
    """Power a simulated arm on and release its brakes; return once it is RUNNING.

    Programs start only on a RUNNING arm, as on the controller. ``target`` is a
    :class:`~urwire.sim.Simulator` or its ``robot``. A simulator on the virtual clock is
    stepped here (``timeout`` is then robot time); on the wall clock this waits for its clock.
    ``step``: no clock steps this robot (a bare :class:`~urwire.sim.robot.SimulatedRobot`),
    so step it here.
    """
    from urwire.sim.simulator import Simulator

    if isinstance(target, Simulator):
        sim = target
        with sim.robot.lock:
            sim.robot.power_on()
            sim.robot.brake_release()
        if sim.clock == "virtual":
            robot = sim.robot
            sim.wait_until(lambda: robot.robot_mode == RobotMode.RUNNING, timeout, what="RUNNING")
            return
        target = sim.robot
    robot = target
    with robot.lock:
        robot.power_on()
        robot.brake_release()
    deadline = time.monotonic() + timeout
    while True:
        with robot.lock:
            if robot.robot_mode == RobotMode.RUNNING:
                return
            if step:
                robot.step()
        if time.monotonic() > deadline:
            raise TimeoutError(f"the simulated arm is not RUNNING after {timeout} s")
        if not step:
            time.sleep(0.005)


def advance_while(
    sim: Simulator, call: Callable[[], T], timeout: float = 10.0, *, what: str | None = None
) -> T:
    """Return what the blocking ``call()`` returns, advancing the virtual clock meanwhile.

    For a client call that waits for the robot (a message the next program step sends, a
    state the arm reaches) against ``Simulator(clock="virtual")``: ``call`` runs in a worker
    thread while this thread steps the robot one control step at a time, letting the worker
    run between steps, until ``call`` returns or raises (its exception is raised here).
    ``timeout`` is robot time; when it runs out, :class:`urwire.TimeoutError` names ``what``
    and the call is left to end by its own timeout (or when its client is closed).
    The clock may run a few steps past the moment the call was answered: read the robot's
    time from what the call returned, not from ``sim.time``. A call that polls on the wall
    clock (a dashboard ``wait=True``) lets robot time run far ahead between its polls: send
    the command, then ``sim.wait_until`` the state instead.
    """
    done = threading.Event()
    outcome: list[Any] = []

    def work() -> None:
        try:
            outcome.append((True, call()))
        except BaseException as exc:  # handed to the caller
            outcome.append((False, exc))
        finally:
            done.set()

    worker = threading.Thread(target=work, name="urwire-advance-while", daemon=True)
    worker.start()

    def answered() -> bool:
        # Give up the GIL so the worker reads what this step sent before the next one runs.
        time.sleep(0)
        return done.is_set()

    try:
        sim.wait_until(answered, timeout, what=what or "the call to return")
    except TimeoutError:
        worker.join(0.05)  # it may have been answered at the last step
        if not done.is_set():
            raise
    worker.join()
    ok, value = outcome[0]
    if not ok:
        raise value
    return cast(T, value)


async def advance_while_async(
    sim: Simulator, awaitable: Awaitable[T], timeout: float = 10.0, *, what: str | None = None
) -> T:
    """Await ``awaitable`` (an asyncio client's call) while a worker thread advances the clock.

    The asyncio counterpart of :func:`advance_while`, for ``Simulator(clock="virtual")``: the
    awaitable runs in this event loop while a worker thread steps the robot one control step
    at a time, letting the loop run between steps, until it is done (its exception is raised
    here). ``timeout`` is robot time; when it runs out, the awaitable is cancelled and
    :class:`urwire.TimeoutError` names ``what``.
    """
    task = asyncio.ensure_future(awaitable)

    def answered() -> bool:
        time.sleep(0)  # give up the GIL so the event loop reads what this step sent
        return task.done()

    loop = asyncio.get_running_loop()
    stepping = loop.run_in_executor(
        None, lambda: sim.wait_until(answered, timeout, what=what or "the awaited call")
    )
    try:
        await asyncio.wait((task, stepping), return_when=asyncio.FIRST_COMPLETED)
        if not task.done():
            await stepping  # it gave up: its TimeoutError is raised here
        return await task
    finally:
        if not task.done():
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
        await asyncio.gather(stepping, return_exceptions=True)


def driven(sim: Simulator, target: T, timeout: float = 30.0) -> T:
    """``target`` (a blocking client, or a handle one returned) with its calls advancing the clock.

    For tests on ``Simulator(clock="virtual")``: each method call and property read of the
    returned object runs through :func:`advance_while`, so a test writes
    ``control = driven(sim, control)`` and then ``control.move_j(q)`` as it would on the wall
    clock. What a call (or property) returns is driven too when it is an iterator
    (``control.cycles(500)``: robot time moves only while the test waits for its next item) or
    a context manager (``control.freedrive()``, ``robot.control``). Other things are not:
    drive a handle as well (``driven(sim, control.move_j(q, wait=False)).progress``).
    ``timeout`` is the robot time each call may take. ``with driven(sim, client):`` connects
    and closes the client with the clock advancing.
    """
    if isinstance(target, _Driven):
        return target
    return cast(T, _Driven(sim, target, timeout))


class _Driven:
    """What :func:`driven` returns: ``target``'s calls, each under :func:`advance_while`."""

    def __init__(self, sim: Simulator, target: object, timeout: float) -> None:
        self._sim = sim
        self._target = target
        self._timeout = timeout

    def _drive(self, call: Callable[[], T], what: str) -> T:
        return advance_while(self._sim, call, self._timeout, what=what)

    def __getattr__(self, name: str) -> Any:
        target = self._target
        static = inspect.getattr_static(target, name, None)
        if isinstance(static, property):  # a read that may wait for the robot
            return self._wrap(self._drive(lambda: getattr(target, name), name), name)
        value = getattr(target, name)
        if not callable(value) or inspect.isclass(value):
            return value

        def call(*args: Any, **kwargs: Any) -> Any:
            return self._wrap(self._drive(lambda: value(*args, **kwargs), f"{name}()"), name)

        return call

    def _wrap(self, result: Any, name: str) -> Any:
        kind = type(result)
        if isinstance(result, Iterator):
            return _DrivenIterator(self, result, name)
        if hasattr(kind, "__enter__") and hasattr(kind, "__exit__"):
            return _Driven(self._sim, result, self._timeout)
        return result

    def __enter__(self) -> Any:
        entered = self._drive(self._target.__enter__, "__enter__()")  # type: ignore[attr-defined]
        return self if entered is self._target else entered

    def __exit__(self, *exc_info: object) -> Any:
        target: Any = self._target
        return self._drive(lambda: target.__exit__(*exc_info), "__exit__()")

    def __repr__(self) -> str:
        return f"<driven {self._target!r}>"


class _DrivenIterator(Iterator[Any]):
    def __init__(self, owner: _Driven, items: Iterator[Any], name: str) -> None:
        self._owner = owner
        self._items = items
        self._name = name

    def __next__(self) -> Any:
        sentinel = object()
        item = self._owner._drive(
            lambda: next(self._items, sentinel), f"the next item of {self._name}()"
        )
        if item is sentinel:
            raise StopIteration
        return item


def large_program(size: int = 50_000, *, name: str = "upload", seconds: float = 1.0) -> str:
    """A valid URScript program of about ``size`` characters, as large as ur_rtde's control script.

    Many small functions (branches, loops, registers, math) the program calls once each, then
    it sleeps ``seconds`` and ends: for tests and benchmarks of uploading and compiling.
    """
    functions: list[str] = []
    calls: list[str] = []
    total = 0
    index = 0
    while total < size:
        text = (
            f"  def step_{index}(value, scale=1.5):\n"
            f"    local x = value * scale + {index}\n"
            "    if x > 100:\n"
            "      x = x - 100\n"
            "    elif x < 0:\n"
            "      x = -x\n"
            "    end\n"
            "    while x > 10:\n"
            "      x = x / 2\n"
            "    end\n"
            f"    write_output_float_register({index % 24}, x)\n"
            "    counter = counter + 1\n"
            "    return floor(x)\n"
            "  end\n"
        )
        functions.append(text)
        calls.append(f"  step_{index}({index % 7})\n")
        total += len(text) + len(calls[-1])
        index += 1
    head = f"def {name}():\n  global counter = 0\n"
    tail = f"  sleep({seconds})\nend\n"
    return head + "".join(functions) + "".join(calls) + tail
