"""One declaration makes a blocking and an awaited method with the same signature and docstring."""

from __future__ import annotations

import asyncio
import inspect
from typing import Any

import pytest

from urwire.twin import Awaiting, Blocking, Declared, Preset, presets, twin


class Shared:
    @twin
    def scale(self, value: float, *, factor: float = 2.0) -> tuple[str, float]:
        """Scale ``value``."""
        return ("scale", value * factor)


class Sync(Shared, Blocking):
    def _act(self, action: Any) -> Any:
        return ("done", action)


class Async(Shared, Awaiting):
    async def _act(self, action: Any) -> Any:
        await asyncio.sleep(0)
        return ("awaited", action)


def test_the_declaration_becomes_a_method_of_each_kind() -> None:
    assert Sync().scale(3.0) == ("done", ("scale", 6.0))
    assert asyncio.run(Async().scale(3.0, factor=3.0)) == ("awaited", ("scale", 9.0))
    assert not inspect.iscoroutinefunction(Sync.scale)
    assert inspect.iscoroutinefunction(Async.scale)


def test_both_keep_the_name_parameters_and_docstring() -> None:
    for cls in (Sync, Async):
        method = cls.scale
        assert method.__name__ == "scale"
        assert inspect.getdoc(method) == "Scale ``value``."
        assert list(inspect.signature(method).parameters) == ["self", "value", "factor"]
        assert inspect.signature(method).parameters["factor"].default == 2.0


def test_the_shared_base_keeps_the_declaration() -> None:
    assert isinstance(inspect.getattr_static(Shared, "scale"), Declared)
    assert Shared().scale(1.0) == ("scale", 2.0)  # no transport: the action itself


def _scaled(owner: object, factor: float, value: float, *, offset: float = 0.0) -> Any:
    yield ("scale", value * factor + offset)
    return "scaled"


class Presets:
    double = Preset(_scaled, 2.0, "Double ``value``.")
    triple = Preset(_scaled, 3.0, "Triple ``value``.")


class PresetSync(Presets, Blocking):
    def _act(self, action: Any) -> Any:
        return (next(action), action)


def test_a_preset_fixes_the_first_argument_and_takes_its_name_from_the_class() -> None:
    (request, _) = PresetSync().triple(2.0, offset=1.0)
    assert request == ("scale", 7.0)
    method = PresetSync.double
    assert method.__name__ == "double"
    assert method.__qualname__ == "Presets.double"
    assert inspect.getdoc(method) == "Double ``value``."
    assert list(inspect.signature(method).parameters) == ["owner", "value", "offset"]
    assert PresetSync.triple.__name__ == "triple"  # each preset keeps its own name


_scaling = presets(_scaled, {4.0: "Quadruple ``value``."})


class TablePresets(Blocking):
    quadruple = _scaling(4.0)

    def _act(self, action: Any) -> Any:
        return next(action)


def test_presets_take_their_docstrings_from_the_table() -> None:
    assert TablePresets().quadruple(1.0) == ("scale", 4.0)
    assert inspect.getdoc(TablePresets.quadruple) == "Quadruple ``value``."
    assert TablePresets.quadruple.__name__ == "quadruple"
    with pytest.raises(KeyError):
        _scaling(5.0)  # a value the table does not document has no preset
