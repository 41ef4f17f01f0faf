"""Interpreter mode statement rate on the simulator: urwire's client against a raw socket.

A program sits in ``interpreter_mode()`` on a simulated UR5e (``urwire sim`` in a child process
on its own loopback address); each client sends the
same number of statements (``reached = <n>``, no motion) one at a time, waiting for each
``ack``; the table gives statements per second, the median of alternating rounds. The floor is
the least code doing the job: a socket that writes the line and reads one reply line.
``clear_interpreter()`` is sent every 500 statements, as UR's example does. ``--statements``
and ``--rounds`` set the counts.

    python bench/interpreter_mode.py
"""

from __future__ import annotations

import argparse
import socket
import statistics
import time

from _common import print_table, write_json
from urwire.dashboard import DashboardClient
from urwire.errors import InterpreterError
from urwire.interpreter import InterpreterClient
from urwire.primary.client import PrimaryClient
from urwire.testing import sim_process

PROGRAM = "def serve():\n  reached = 0\n  interpreter_mode()\nend\n"
CLEAR_EVERY = 500  # as UR's own example does


def wait_ready(interpreter: InterpreterClient, timeout: float = 30.0) -> None:
    """Until the program has compiled, started and entered interpreter mode."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            interpreter.execute("reached = 0")
            return
        except InterpreterError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.01)


def settle(interpreter: InterpreterClient) -> None:
    """Until everything sent has run, so each round starts with an empty queue."""
    last = interpreter.last_interpreted()
    interpreter.wait_executed(last, timeout=30)


def with_urwire(host: str, port: int, n: int) -> float:
    with InterpreterClient(host, port) as interpreter:
        start = time.perf_counter()
        for i in range(n):
            if i and i % CLEAR_EVERY == 0:
                interpreter.clear()
            interpreter.execute(f"reached = {i}")
        return time.perf_counter() - start


def with_socket(host: str, port: int, n: int) -> float:
    with socket.create_connection((host, port), timeout=5) as sock:
        reader = sock.makefile("rb")
        start = time.perf_counter()
        for i in range(n):
            if i and i % CLEAR_EVERY == 0:
                sock.sendall(b"clear_interpreter()\n")
                reader.readline()
            sock.sendall(f"reached = {i}\n".encode())
            if not reader.readline().startswith(b"ack:"):
                raise RuntimeError("a statement was not acknowledged")
        return time.perf_counter() - start


CLIENTS = {"urwire InterpreterClient.execute()": with_urwire, "raw socket (floor)": with_socket}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--statements", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    n = args.statements
    runs: dict[str, list[float]] = {name: [] for name in CLIENTS}
    with sim_process(args=["--timing", "fast"]) as sim:
        host, port = sim.host, sim.ports["interpreter"]
        with DashboardClient(host, sim.ports["dashboard"]) as dashboard:
            # A controller runs no program while the arm is off or braked.
            dashboard.power_on(wait=True, timeout=30)
            dashboard.brake_release(wait=True, timeout=30)
        with PrimaryClient(host, sim.ports["primary"]) as primary:
            primary.send_script(PROGRAM)
        with InterpreterClient(host, port) as interpreter:
            wait_ready(interpreter)
            for _ in range(args.rounds):  # the clients take turns, so load changes hit both alike
                for name, run in CLIENTS.items():
                    runs[name].append(run(host, port, n))
                    settle(interpreter)
    median = {name: statistics.median(times) for name, times in runs.items()}
    floor = median["raw socket (floor)"]
    rows = [[name, n / s, s / n * 1e6, s / floor] for name, s in median.items()]
    print_table(
        f"Interpreter mode: {n} statements each sent after the previous ack, median of "
        f"{args.rounds} alternating rounds (loopback)",
        ["client", "statements/s", "us/statement", "x floor"],
        rows,
    )
    write_json(
        "interpreter_mode",
        {
            "statements": n,
            "rounds": args.rounds,
            "results": {
                name: {
                    "statements_per_s": n / s,
                    "us_per_statement": s / n * 1e6,
                    "ratio_to_floor": s / floor,
                    "runs_s": runs[name],
                }
                for name, s in median.items()
            },
        },
    )


if __name__ == "__main__":
    main()
