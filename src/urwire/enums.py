"""Enumerations shared by the interfaces: robot, safety, joint and program states, message kinds.

Integer enums carry the values used on the wire. Decoders turn a known value into its member
and keep an unknown one as a plain ``int`` (see :func:`enum_or_int`), so a newer controller
with extra values never makes a parser fail.
"""

from __future__ import annotations

from enum import Enum, IntEnum
from typing import TypeVar

_E = TypeVar("_E", bound=IntEnum)


def enum_or_int(enum_type: type[_E], value: int) -> _E | int:
    """Return the member of ``enum_type`` with this value, or ``value`` itself if none has it."""
    try:
        return enum_type(value)
    except ValueError:
        return int(value)


class RobotMode(IntEnum):
    """Robot mode (RTDE ``robot_mode``, primary RobotModeData)."""

    NO_CONTROLLER = -1
    DISCONNECTED = 0
    CONFIRM_SAFETY = 1
    BOOTING = 2
    POWER_OFF = 3
    POWER_ON = 4
    IDLE = 5
    BACKDRIVE = 6
    RUNNING = 7
    UPDATING_FIRMWARE = 8


class SafetyMode(IntEnum):
    """Safety mode (RTDE ``safety_mode``, primary MasterboardData and SAFETY_MODE messages)."""

    NORMAL = 1
    REDUCED = 2
    PROTECTIVE_STOP = 3
    RECOVERY = 4
    SAFEGUARD_STOP = 5
    SYSTEM_EMERGENCY_STOP = 6
    ROBOT_EMERGENCY_STOP = 7
    VIOLATION = 8
    FAULT = 9
    VALIDATE_JOINT_ID = 10
    UNDEFINED_SAFETY_MODE = 11
    AUTOMATIC_MODE_SAFEGUARD_STOP = 12
    SYSTEM_THREE_POSITION_ENABLING_STOP = 13
    TP_THREE_POSITION_ENABLING_STOP = 14
    IMMI_EMERGENCY_STOP = 15
    IMMI_SAFEGUARD_STOP = 16
    PROFISAFE_WAITING_FOR_PARAMETERS = 17
    PROFISAFE_AUTOMATIC_MODE_SAFEGUARD_STOP = 18
    PROFISAFE_SAFEGUARD_STOP = 19
    PROFISAFE_EMERGENCY_STOP = 20
    SAFETY_API_SAFEGUARD_STOP = 22


class SafetyStatus(IntEnum):
    """Safety status (RTDE ``safety_status``, CB3 3.10 / e-Series 5.4 and later)."""

    NORMAL = 1
    REDUCED = 2
    PROTECTIVE_STOP = 3
    RECOVERY = 4
    SAFEGUARD_STOP = 5
    SYSTEM_EMERGENCY_STOP = 6
    ROBOT_EMERGENCY_STOP = 7
    VIOLATION = 8
    FAULT = 9
    VALIDATE_JOINT_ID = 10
    UNDEFINED_SAFETY_MODE = 11
    AUTOMATIC_MODE_SAFEGUARD_STOP = 12
    SYSTEM_THREE_POSITION_ENABLING_STOP = 13


class RuntimeState(IntEnum):
    """Program runtime state (RTDE ``runtime_state``)."""

    STOPPING = 0
    STOPPED = 1
    PLAYING = 2
    PAUSING = 3
    PAUSED = 4
    RESUMING = 5


class JointMode(IntEnum):
    """Joint mode (RTDE ``joint_mode``, primary JointData); the tool mode uses the same values."""

    RESET = 235
    SHUTTING_DOWN = 236
    PART_D_CALIBRATION = 237
    BACKDRIVE = 238
    POWER_OFF = 239
    READY_FOR_POWER_OFF = 240
    NOT_RESPONDING = 245
    MOTOR_INITIALISATION = 246
    BOOTING = 247
    PART_D_CALIBRATION_ERROR = 248
    BOOTLOADER = 249
    CALIBRATION = 250
    VIOLATION = 251
    FAULT = 252
    RUNNING = 253
    IDLE = 255


class ReportLevel(IntEnum):
    """Severity of a primary ERROR_CODE message."""

    DEBUG = 0
    INFO = 1
    WARNING = 2
    VIOLATION = 3
    FAULT = 4
    CRITICAL_FAULT = 5
    DEVL_DEBUG = 128
    DEVL_INFO = 129
    DEVL_WARNING = 130
    DEVL_VIOLATION = 131
    DEVL_FAULT = 132
    DEVL_CRITICAL_FAULT = 133


class MessageSource(IntEnum):
    """Originator of a primary robot message (the signed ``source`` byte)."""

    ROBOT_INTERFACE = -2
    RT_MACHINE = -3
    SIMULATED_ROBOT = -4
    GUI = -5
    CONTROLLER = 7
    RTDE = 8
    SAFETY_PROCESSOR_UA = 20
    SAFETY_PROCESSOR_UB = 30
    SCB_FPGA = 40
    JOINT_0_FPGA = 100
    JOINT_1_FPGA = 101
    JOINT_2_FPGA = 102
    JOINT_3_FPGA = 103
    JOINT_4_FPGA = 104
    JOINT_5_FPGA = 105
    TOOL_FPGA = 106
    EUROMAP_FPGA = 107
    TEACH_PENDANT_A = 108
    JOINT_0_A = 110
    JOINT_1_A = 111
    JOINT_2_A = 112
    JOINT_3_A = 113
    JOINT_4_A = 114
    JOINT_5_A = 115
    TOOL_A = 116
    EUROMAP_A = 117
    TEACH_PENDANT_B = 118
    JOINT_0_B = 120
    JOINT_1_B = 121
    JOINT_2_B = 122
    JOINT_3_B = 123
    JOINT_4_B = 124
    JOINT_5_B = 125
    TOOL_B = 126
    EUROMAP_B = 127


class RobotType(IntEnum):
    """Robot model as reported in primary ConfigurationData (UR7e/UR12e report as UR5/UR10)."""

    UR5 = 1
    UR10 = 2
    UR3 = 3
    UR16 = 4
    UR18 = 5
    UR8LONG = 6
    UR20 = 7
    UR30 = 8
    UR15 = 9


class PrimaryMessageType(IntEnum):
    """Message type byte of the primary/secondary interfaces (30001/30002).

    ``DISCONNECT`` is -1 as a signed byte; the framing reads the byte unsigned, hence 255.
    """

    MODBUS_INFO_MESSAGE = 5
    ROBOT_STATE = 16
    ROBOT_MESSAGE = 20
    HMC_MESSAGE = 22
    SAFETY_SETUP_BROADCAST_MESSAGE = 23
    SAFETY_COMPLIANCE_TOLERANCES_MESSAGE = 24
    PROGRAM_STATE_MESSAGE = 25
    DISCONNECT = 255


class WordEnum(str, Enum):
    """A text enum that prints as its value: the word the controller sends."""

    def __str__(self) -> str:
        return str(self.value)


class ProgramState(WordEnum):
    """Program state as the dashboard server reports it (``programState``)."""

    STOPPED = "STOPPED"
    PLAYING = "PLAYING"
    PAUSED = "PAUSED"


class OperationalMode(WordEnum):
    """Operational mode as the dashboard server reports it (``get operational mode``)."""

    MANUAL = "MANUAL"
    AUTOMATIC = "AUTOMATIC"
    NONE = "NONE"
