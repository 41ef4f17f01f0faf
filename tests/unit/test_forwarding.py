"""Forwarded: a read-only attribute that shows an attribute held inside the object."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from urwire.forwarding import Forwarded


class Holder:
    count = Forwarded[int]("_inner.state.count", "How many there are.")

    def __init__(self, count: int) -> None:
        self._inner = SimpleNamespace(state=SimpleNamespace(count=count))


def test_reads_the_inner_attribute_each_time() -> None:
    holder = Holder(3)
    assert holder.count == 3
    holder._inner.state.count = 4
    assert holder.count == 4


def test_on_the_class_it_is_the_descriptor_with_its_doc() -> None:
    descriptor = Holder.__dict__["count"]
    assert Holder.count is descriptor
    assert descriptor.__doc__ == "How many there are."
    assert repr(descriptor) == "<Forwarded count -> _inner.state.count>"


def test_it_cannot_be_set_or_deleted() -> None:
    holder = Holder(1)
    with pytest.raises(AttributeError, match="count is read-only"):
        holder.count = 2  # type: ignore[assignment]  # mypy also refuses it
    with pytest.raises(AttributeError, match="count is read-only"):
        del holder.count
    assert holder.count == 1


def test_a_missing_inner_attribute_is_an_attribute_error() -> None:
    holder = Holder(1)
    del holder._inner.state
    with pytest.raises(AttributeError):
        _ = holder.count
