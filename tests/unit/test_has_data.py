"""connection.has_data: a look at a socket's receive side without waiting, for any descriptor."""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator

import pytest

from urwire.connection import has_data

resource = pytest.importorskip("resource")  # POSIX: descriptors numbered past select()'s range


@pytest.fixture
def pair() -> Iterator[tuple[socket.socket, socket.socket]]:
    a, b = socket.socketpair()
    with a, b:
        yield a, b


def test_says_whether_bytes_wait(pair: tuple[socket.socket, socket.socket]) -> None:
    a, b = pair
    assert not has_data(a)
    b.sendall(b"x")
    assert has_data(a)
    assert a.recv(1) == b"x"
    assert not has_data(a)


def test_a_close_counts_as_something_to_read(pair: tuple[socket.socket, socket.socket]) -> None:
    a, b = pair
    b.close()
    assert has_data(a)
    assert a.recv(1) == b""


def test_descriptors_past_1024_work(pair: tuple[socket.socket, socket.socket]) -> None:
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    high = 1500
    if hard != resource.RLIM_INFINITY and hard <= high:
        pytest.skip(f"the descriptor limit ({hard}) does not reach {high}")
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, high + 1), hard))
    try:
        a, b = pair
        os.dup2(a.fileno(), high)
        with socket.socket(fileno=high) as far:
            assert not has_data(far)  # select() would raise ValueError here
            b.sendall(b"x")
            assert has_data(far)
    finally:
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))
