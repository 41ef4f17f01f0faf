"""RecordOptions: a recorder's settings are checked once, where they are kept."""

from __future__ import annotations

import pytest

from urwire.errors import InvalidValueError
from urwire.record.recorder import RecordOptions


def options(**changes: object) -> RecordOptions:
    settings: dict[str, object] = {
        "gap_column": False,
        "duration": None,
        "samples": None,
        "flush_interval": 0.5,
        "receive_timeout": None,
        "on_progress": None,
        "progress_interval": 0.25,
    }
    settings.update(changes)
    return RecordOptions(**settings)  # type: ignore[arg-type]


def test_defaults_and_limits_are_kept() -> None:
    kept = options(duration=2.5, samples=10)
    assert (kept.duration, kept.samples, kept.flush_interval) == (2.5, 10, 0.5)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"duration": 0.0}, "the duration must be positive, got 0.0"),
        ({"duration": float("nan")}, "the duration must be positive, got nan"),
        ({"samples": 0}, "the sample count must be at least 1, got 0"),
        ({"flush_interval": 0.0}, "the flush interval must be positive: 0.0"),
    ],
)
def test_bad_settings_are_refused_with_the_value(changes: dict[str, object], message: str) -> None:
    with pytest.raises(InvalidValueError, match=message):
        options(**changes)
