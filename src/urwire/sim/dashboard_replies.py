"""The reply texts of the simulator's dashboard server, exactly as a controller writes them.

The client side parses the same texts with the patterns of :mod:`urwire.dashboard.commands`;
where a reply is a pattern's literal text around one value, the text is made from that pattern
(:func:`fill`), so the table is the one place that spells it. The unit tests check that every
text here is read back to the value it was made from.
"""

from __future__ import annotations

import datetime
import re
from collections.abc import Callable
from typing import Any

from urwire.dashboard import commands as cmd
from urwire.dashboard.commands import DashboardCommand, PolyscopeVersion, UserRole
from urwire.enums import OperationalMode, ProgramState, RobotMode, SafetyMode, SafetyStatus
from urwire.errors import InvalidValueError
from urwire.version import ControllerVersion

# A pattern with one blank (a capture group or ".*") between literal, possibly escaped, text.
_LITERAL = r"(?:[^\\()\[\].*+?|^$]|\\.)*"
_ONE_BLANK = re.compile(rf"({_LITERAL})(?:\((?!\?)[^()]*\)|\.\*)({_LITERAL})")
_ESCAPE = re.compile(r"\\(.)")


def fill(pattern: str, value: str) -> str:
    """The text ``pattern`` (from the command table) matches with ``value`` in its one blank."""
    found = _ONE_BLANK.fullmatch(pattern)
    if found is None:
        raise InvalidValueError(f"the reply pattern {pattern!r} is not literal text around a value")
    head, tail = (_ESCAPE.sub(r"\1", part) for part in found.groups())
    return f"{head}{value}{tail}"


def _filler(command: DashboardCommand[Any], which: str, index: int) -> Callable[[str], str]:
    """A formatter for the ``index``-th success or failure pattern of ``command``."""
    pattern = getattr(command, which)[index].pattern
    fill(pattern, "x")  # a table pattern that cannot be filled fails at import, not at reply

    def formatter(value: str) -> str:
        return fill(pattern, value)

    formatter.__doc__ = f"``{fill(pattern, '<value>')}``: {command.text} ({which} reply)."
    return formatter


_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")


def success_reply(command: DashboardCommand[Any]) -> str:
    """The fixed success text of a command that has one (``play`` -> ``Starting program``)."""
    if command.success_text is None:
        raise InvalidValueError(f"dashboard command {command.text!r} has no fixed success reply")
    return command.success_text


def format_unknown_command(line: str) -> str:
    """``could not understand: '<line>'`` (the text is unverified on real controllers)."""
    return fill(cmd.ROBOTMODE.failure[-2].pattern, line)


def format_failed_to_execute(command_text: str) -> str:
    """``Failed to execute: play``: refusal of play / stop / pause."""
    return fill(cmd.ROBOTMODE.failure[-1].pattern, command_text)


def format_robotmode(mode: RobotMode) -> str:
    return fill(cmd.ROBOTMODE.success[0].pattern, RobotMode(mode).name)


def format_safetymode(mode: SafetyMode) -> str:
    return fill(cmd.SAFETYMODE.success[0].pattern, SafetyMode(mode).name)


def format_safetystatus(status: SafetyStatus) -> str:
    return fill(cmd.SAFETYSTATUS.success[0].pattern, SafetyStatus(status).name)


def format_program_state(state: ProgramState, program: str | None) -> str:
    """``STOPPED x.urp``; without a program the controller reports ``<unnamed>``."""
    return f"{ProgramState(state).value} {program if program else '<unnamed>'}"


def format_version(version: ControllerVersion | str) -> str:
    """The four-part version text of ``version``: ``5.24.0.1234``."""
    v = ControllerVersion.parse(version)
    return f"{v.major}.{v.minor}.{v.bugfix}.{v.build}"


def format_build_date(date: datetime.date) -> str:
    """A build date as the controller writes it: ``Oct 04 2025``."""
    return f"{_MONTHS[date.month - 1]} {date.day:02d} {date.year}"


def format_polyscope_version(
    version: PolyscopeVersion | ControllerVersion | str,
    build_date: str | datetime.date | None = None,
) -> str:
    """``URSoftware 5.24.0.1234 (Oct 04 2025)``."""
    if isinstance(version, PolyscopeVersion):
        build_date = build_date or version.build_date
        version = version.version
    text = f"URSoftware {format_version(version)}"
    if isinstance(build_date, datetime.date):
        build_date = format_build_date(build_date)
    return f"{text} ({build_date})" if build_date else text


def format_running(running: bool) -> str:
    return f"Program running: {'true' if running else 'false'}"


def format_loaded_program(path: str | None) -> str:
    patterns = cmd.LOADED_PROGRAM.success
    return fill(patterns[0].pattern, path) if path else patterns[1].pattern


format_load_success = _filler(cmd.LOAD, "success", 0)
format_load_not_found = _filler(cmd.LOAD, "failure", 0)
format_load_error = _filler(cmd.LOAD, "failure", 1)
format_installation_success = _filler(cmd.LOAD_INSTALLATION, "success", 0)
format_installation_not_found = _filler(cmd.LOAD_INSTALLATION, "failure", 0)
format_installation_error = _filler(cmd.LOAD_INSTALLATION, "failure", 1)
format_flight_report = _filler(cmd.GENERATE_FLIGHT_REPORT, "success", 0)
format_support_file = _filler(cmd.GENERATE_SUPPORT_FILE, "success", 0)


def format_program_saved(saved: bool, program: str) -> str:
    return f"{'true' if saved else 'false'} {program}"


def format_bool(value: bool) -> str:
    """``true`` / ``false``, as ``is in remote control`` answers."""
    return "true" if value else "false"


def format_serial_number(serial: str) -> str:
    if not serial.isdigit():
        raise InvalidValueError(f"a serial number is digits only, not {serial!r}")
    return serial


def format_robot_model(model: str) -> str:
    return model


def format_operational_mode(mode: OperationalMode) -> str:
    return OperationalMode(mode).value


def format_operational_mode_set(mode: OperationalMode | str) -> str:
    """``Operational mode 'manual' is set`` (the case of the mode as sent)."""
    return f"Operational mode '{cmd.SET_OPERATIONAL_MODE.argument_text(str(mode))}' is set"


def format_operational_mode_cleared(current: OperationalMode) -> str:
    return (
        "No longer controlling the operational mode. "
        f"Current operational mode: '{OperationalMode(current).value}'."
    )


def format_user_role(role: UserRole) -> str:
    return UserRole(role).value


def format_user_role_set(role: UserRole | str) -> str:
    return fill(cmd.SET_USER_ROLE.success[0].pattern, cmd.SET_USER_ROLE.argument_text(str(role)))


def format_no_log_message() -> str:
    return cmd.ADD_TO_LOG.failure[0].pattern


def format_unlock_too_soon() -> str:
    """Refusal of ``unlock protective stop`` within 5 s of the stop (exact text unverified)."""
    return (
        "Cannot unlock protective stop until 5s after occurrence. "
        "Always inspect cause of protective stop before unlocking"
    )
