"""Physics attached to a simulated controller: its joint targets drive the rigid-body arm.

The motion layer keeps planning joint targets as in the kinematic simulator (``robot.q``);
each control step the physics servos the arm to them (plus the force-mode displacement) and
the controller reports what the physics measured: joint positions and speeds, TCP pose,
speed and wrench, joint torques and currents, momentum. Freedrive and teach mode let the arm
float under gravity compensation; the motion layer then follows the arm. A contact force on
any link beyond ``force_limit`` is a collision: a protective stop, as the controller does.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from urwire import kinematics
from urwire.enums import SafetyMode
from urwire.errors import InvalidValueError
from urwire.primary.messages import ErrorCodeMessage, RobotMessage, SafetyModeMessage
from urwire.sim.physics.arm_model import Payload
from urwire.sim.physics.force_control import ForceModeControl, JointOffset
from urwire.sim.physics.scenes import SceneBuilder
from urwire.sim.physics.world import PhysicsWorld

Floats = Sequence[float] | np.ndarray[Any, np.dtype[np.float64]]
_T = TypeVar("_T")

if TYPE_CHECKING:
    from urwire.sim.robot import SimulatedRobot

COLLISION_FORCE_LIMIT = 150.0  # N: the controller's default "Force" safety limit
COLLISION_CODE = 153  # C153: protective stop, collision detected
ZERO6 = (0.0,) * 6
_IMMUTABLE = (tuple, float, int)  # settings of these types cannot change unseen
# Motor torque per ampere of joint current (N m/A, joint output side), by joint size.
TORQUE_CONSTANTS = (12.0, 12.0, 9.0, 4.5, 4.5, 4.5)


class PhysicsBackend:
    def __init__(
        self,
        robot: SimulatedRobot,
        scene: str | Path | SceneBuilder | None = None,
        *,
        force_limit: float = COLLISION_FORCE_LIMIT,
        emit: Callable[[RobotMessage], None] | None = None,
    ) -> None:
        if force_limit <= 0:
            raise InvalidValueError(f"force_limit must be positive, got {force_limit}")
        self.robot = robot
        self.scene = scene
        self.force_limit = force_limit
        self.emit = emit
        self._settings_seen: tuple[object, ...] = ()
        self._settings_frozen = False  # _settings_seen holds immutable values only
        self.world = self._build(robot.q, robot.qd)
        self.force = ForceModeControl(robot.arm, robot.period)
        # Where force mode has moved the TCP (base frame), unknown to the motion layer.
        self.shift = np.zeros(6)
        self._joint_offset = JointOffset()
        self.contact_since: int | None = None  # the step at which the tool contact began
        self._push: tuple[float, ...] = (0.0,) * 6
        self._push_steps = 0
        self.collisions = 0
        # Readings of the current control step, computed when a client first asks for them.
        self._readings: dict[str, Any] = {}
        self._readings_step = -1
        robot.physics = self
        self._override_readings(robot)

    def _configuration(self) -> tuple[tuple[float, ...], Payload]:
        r = self.robot
        cog = tuple(float(v) for v in r.payload_cog)
        payload = Payload(float(r.payload_mass), (cog[0], cog[1], cog[2]), tuple(r.payload_inertia))
        return tuple(float(v) for v in r.tcp_offset), payload

    def _settings(self) -> tuple[object, ...]:
        r = self.robot
        return (r.tcp_offset, r.payload_mass, r.payload_cog, r.payload_inertia, r.gravity)

    def _settings_changed(self) -> bool:
        """Whether the TCP, payload or gravity differ from those the world was built with."""
        settings = self._settings()
        # The same immutable objects as last time (the common case) need no conversion.
        if self._settings_frozen and all(map(operator.is_, settings, self._settings_seen)):
            return False
        self._settings_seen = settings
        self._settings_frozen = all(type(v) in _IMMUTABLE for v in settings)
        key = (*self._configuration(), tuple(self.robot.gravity))
        return key != self._built_for

    def _build(self, q: Floats, qd: Floats) -> PhysicsWorld:
        tcp, payload = self._configuration()
        self._built_for = (tcp, payload, tuple(self.robot.gravity))
        self._settings_seen = ()
        self._settings_frozen = False
        self._built_arm = self.robot.arm
        self._tcp_seen: object = None
        self._tcp_is_site = False
        world = PhysicsWorld(
            self.robot.arm,
            q=q,
            tcp=tcp,
            payload=payload,
            scene=self.scene,
            period=self.robot.period,
            gravity=self.robot.gravity,
        )
        world.set_state(q, qd)
        return world

    # -- what tests and users do ---------------------------------------------------------

    def apply_wrench(self, wrench: Floats, duration: float) -> None:
        """Push on the tool: ``wrench`` (base frame, N and N m about the TCP) for ``duration`` s."""
        values = tuple(float(v) for v in wrench)
        if len(values) != 6 or not all(map(math.isfinite, values)):
            raise InvalidValueError(f"the wrench must be 6 finite numbers, got {wrench!r}")
        if not duration >= 0 or not math.isfinite(duration):
            raise InvalidValueError(f"duration must be finite and >= 0, got {duration!r}")
        self._push = values
        self._push_steps = math.ceil(duration / self.robot.period - 1e-9)

    def tool_contact_steps(self, direction: Floats | None) -> int:
        """``tool_contact()``: steps back to just before the tool's contact began (0: none).

        With a direction, only a contact whose force opposes it counts.
        """
        if self.contact_since is None:
            return 0
        if direction is not None:
            d = np.asarray(direction, dtype=float)[:3]
            if np.linalg.norm(d) > 0 and float(np.dot(self.world.tool_wrench[:3], d)) >= 0.0:
                return 0
        return self.robot.step_count - self.contact_since + 1

    # -- each control step -----------------------------------------------------------------

    def step(self, robot: SimulatedRobot) -> None:
        if self._settings_changed():
            self.world = self._build(self.world.q, self.world.qd)
        world = self.world
        push = None
        if self._push_steps > 0:
            push = self._push
            self._push_steps -= 1
        can_move = robot.can_move  # nothing below changes the modes before the collision check
        if can_move and (robot.freedrive or robot.teach_mode):
            self.shift[:] = 0.0
            self.force.reset()
            world.step(world.q, ZERO6, free=True, external=push)
            self._follow_arm(robot)
        else:
            self._force_mode(robot, can_move)
            target = np.asarray(robot.q, dtype=float)
            if self._shifted():
                target = target + self._joint_offset(world.q, world.jacobian, self.shift)
            world.step(target, robot.qd if can_move else ZERO6, external=push)
        robot.external_wrench = tuple(world.tool_wrench.tolist())
        if world.tool_contact:
            if self.contact_since is None:
                self.contact_since = robot.step_count
        else:
            self.contact_since = None
        if can_move and world.max_robot_force > self.force_limit:
            self._collision(robot, world.max_robot_force)

    def _shifted(self) -> bool:
        return any(self.shift.tolist())

    def _force_mode(self, robot: SimulatedRobot, can_move: bool) -> None:
        settings = robot.force_settings
        if not robot.force_mode or settings is None or not can_move:
            self.force.reset()
            if self._shifted() and not robot.motion.busy:
                # The arm stays where force mode took it: the motion layer adopts the position.
                offset = self._joint_offset(self.world.q, self.world.jacobian, self.shift)
                robot.q = [float(v) for v in np.asarray(robot.q) + offset]
                robot.motion.sync(robot.q)
                robot.q_target = list(robot.q)
                robot._tcp_cache = None
                self.shift[:] = 0.0
            return
        self.shift += self.force.tcp_step(
            settings, robot.force_damping, robot.force_gain_scaling, self.world.tool_wrench
        )

    def _follow_arm(self, robot: SimulatedRobot) -> None:
        robot.q = self.world.q.tolist()
        robot.qd = self.world.qd.tolist()
        robot.motion.sync(robot.q)
        robot.q_target, robot.qd_target = list(robot.q), list(robot.qd)
        robot._tcp_cache = None

    def _collision(self, robot: SimulatedRobot, force: float) -> None:
        self.collisions += 1
        robot.protective_stop()
        self.shift[:] = 0.0
        self.force.reset()
        self._follow_arm(robot)
        robot.qd = [0.0] * 6
        text = f"C{COLLISION_CODE}A0: Protective stop: collision detected ({force:.0f} N)"
        robot.log.append(text)
        if self.emit is not None:
            stamp = round(robot.timestamp * 1000)
            self.emit(
                SafetyModeMessage(
                    COLLISION_CODE,
                    0,
                    SafetyMode.PROTECTIVE_STOP,
                    3,
                    float(force),
                    timestamp=stamp,
                )
            )
            self.emit(
                ErrorCodeMessage(
                    COLLISION_CODE,
                    0,
                    3,  # violation
                    0,
                    0,
                    "Protective stop: collision detected",
                    timestamp=stamp,
                )
            )

    # -- readings --------------------------------------------------------------------------

    def _reading(self, name: str, measure: Callable[[], _T]) -> _T:
        """This control step's reading ``name``, measured once and shared by every client."""
        step = self.robot.step_count
        if step != self._readings_step:
            self._readings_step = step
            self._readings = {}
        value: _T | None = self._readings.get(name)
        if value is None:
            value = self._readings[name] = measure()
        return value

    def joint_torques(self) -> tuple[float, ...]:
        if not self.robot.powered():
            return ZERO6
        return self._reading("torques", lambda: tuple(self.world.torques.tolist()))

    def joint_currents(self) -> tuple[float, ...]:
        if not self.robot.powered():
            return ZERO6
        return self._reading("currents", self._currents_of_torques)

    def _currents_of_torques(self) -> tuple[float, ...]:
        t = self.joint_torques()
        k = TORQUE_CONSTANTS
        return (
            t[0] / k[0], t[1] / k[1], t[2] / k[2], t[3] / k[3], t[4] / k[4], t[5] / k[5]
        )  # fmt: skip

    def _site_is_tcp(self) -> bool:
        """Whether the model's TCP site is the configured TCP (a script may have set another
        since this step's physics ran) on the arm the model was built from."""
        r = self.robot
        tcp = r.tcp_offset
        if tcp is not self._tcp_seen or type(tcp) is not tuple:
            self._tcp_seen = tcp
            self._tcp_is_site = tuple(float(v) for v in tcp) == self._built_for[0]
        return self._tcp_is_site and r.arm is self._built_arm and not r.arm.calibrated

    def tcp_pose(self) -> tuple[float, ...]:
        return self._reading("pose", self._measure_tcp_pose)

    def _measure_tcp_pose(self) -> tuple[float, ...]:
        if self._site_is_tcp():
            return self.world.tcp_pose()
        r = self.robot
        return kinematics.forward_kinematics(r.arm, self.world.q, r.tcp_offset)

    def tcp_speed(self) -> tuple[float, ...]:
        return self._reading("speed", self.world.tcp_speed)

    def tcp_force(self) -> tuple[float, ...]:
        raw = self.world.tool_wrench.tolist()
        return tuple([w - z for w, z in zip(raw, self.robot.ft_zero, strict=True)])

    def raw_wrench(self) -> tuple[float, ...]:
        return tuple(self.world.tool_wrench.tolist())

    def _override_readings(self, robot: SimulatedRobot) -> None:
        robot.replace_fields(
            {
                "actual_q": lambda: self.world.joint_positions(),
                "actual_qd": lambda: self.world.joint_speeds(),
                "actual_TCP_pose": self.tcp_pose,
                "actual_TCP_speed": self.tcp_speed,
                "actual_TCP_force": self.tcp_force,
                "ft_raw_wrench": self.raw_wrench,
                "actual_current": self.joint_currents,
                "target_current": self.joint_currents,
                "joint_control_output": self.joint_currents,
                "actual_current_as_torque": self.joint_torques,
                "target_moment": self.joint_torques,
                "actual_momentum": self.world_momentum,
            }
        )

    def world_momentum(self) -> float:
        return self._reading("momentum", self.world.momentum)
