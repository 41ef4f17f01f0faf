"""The rigid-body world: the arm in its scene, servoed to joint targets, stepped by MuJoCo.

One :meth:`PhysicsWorld.step` covers one control step in ``substeps`` MuJoCo steps. The joint
drives are computed-torque servos: the model's own bias forces (gravity, Coriolis) plus a
stiff PD on the target; in ``free`` mode (freedrive, teach) only the bias and damping act, so
external forces move the arm. Readings are the arm's state after the last sub-step, the tool
wrench the contacts as they are at the end of the control step. MuJoCo's positions (sites, the
Jacobian, centre-of-mass velocities) are those it computed at the start of the last sub-step, so
a reading first brings them up to date (:meth:`PhysicsWorld.sync`, once per step).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

import mujoco
import numpy as np

from urwire.kinematics import RobotModel
from urwire.kinematics.rotations import mat_to_rotvec
from urwire.sim.physics.arm_model import JOINT_NAMES, LINK_NAMES, Payload, add_arm
from urwire.sim.physics.scenes import SceneBuilder, scene_spec

TIMESTEP = 0.001  # s: two MuJoCo steps per 2 ms control step
SERVO_HZ = 25.0  # natural frequency of the joint position servos
FREE_DAMPING = 25.0  # 1/s: joint damping in freedrive, relative to the joint's inertia

Vector = np.ndarray[Any, np.dtype[np.float64]]
Floats = Sequence[float] | Vector


class PhysicsWorld:
    def __init__(
        self,
        arm: RobotModel,
        *,
        q: Floats,
        tcp: Floats = (0.0,) * 6,
        payload: Payload | None = None,
        scene: str | Path | SceneBuilder | None = None,
        period: float = 0.002,
        gravity: Floats = (0.0, 0.0, -9.82),
    ) -> None:
        spec = scene_spec(scene)
        spec.option.timestep = TIMESTEP
        # Elliptic friction cones: MuJoCo's default pyramidal cone turns sliding into a normal
        # push (its edge constraints mix the two), so a tool dragged along a surface hops.
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.gravity = [float(v) for v in gravity]
        add_arm(spec, arm, tuple(float(v) for v in tcp), payload)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.substeps = max(1, round(period / TIMESTEP))
        joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        # The arm's six hinges are added one after the other: their state is contiguous.
        q0, v0 = int(m.jnt_qposadr[joint_ids[0]]), int(m.jnt_dofadr[joint_ids[0]])
        self._qadr = slice(q0, q0 + 6)
        self._dadr = slice(v0, v0 + 6)
        names = [*LINK_NAMES, "payload"]
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
        robot_bodies = {i for i in ids if i >= 0}
        tool_bodies = {i for i in ids[5:] if i >= 0}
        # Per geom: the arm body it belongs to (-1: the scene's), and whether it is the tool's.
        self._geom_link = [b if b in robot_bodies else -1 for b in m.geom_bodyid.tolist()]
        self._geom_on_tool = [b in tool_bodies for b in m.geom_bodyid.tolist()]
        self._base_body = ids[0]
        self._tool_body = ids[5]
        self._tcp_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self.set_state(q, (0.0,) * 6)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, self.data, full)
        inertia = np.diag(full)[self._dadr].copy()
        omega = 2.0 * math.pi * SERVO_HZ
        self.kp = inertia * omega * omega
        self.kd = 2.0 * inertia * omega
        self.free_damping = inertia * FREE_DAMPING
        self.torques: Vector = np.zeros(6)
        self.tool_wrench: Vector = np.zeros(6)  # on the tool, at the TCP, base frame
        self.tool_contact = False
        self.max_robot_force = 0.0  # the largest total contact force on one arm link
        self._force = np.zeros(6)
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._jac = np.zeros((6, 6))
        self._jacobian_fresh = False
        # Views into MuJoCo's state (each attribute access of MjData makes a new array).
        d = self.data
        self.q: Final[Vector] = d.qpos[self._qadr]  # joint positions, live as the world steps
        self.qd: Final[Vector] = d.qvel[self._dadr]  # joint speeds, likewise
        self._bias, self._applied = d.qfrc_bias[self._dadr], d.qfrc_applied
        self._site_xpos, self._site_xmat = d.site_xpos[self._tcp_site], d.site_xmat[self._tcp_site]
        self._linvel = d.subtree_linvel[self._base_body]
        self._arm_mass = float(m.body_subtreemass[self._base_body])
        self._tau, self._error, self._rate_error = np.zeros(6), np.zeros(6), np.zeros(6)
        self._synced = True  # MuJoCo's positions and velocities are those of qpos and qvel

    # -- state ---------------------------------------------------------------------------

    def set_state(self, q: Floats, qd: Floats) -> None:
        self._jacobian_fresh = False
        self.data.qpos[self._qadr] = np.asarray(q, dtype=float)
        self.data.qvel[self._dadr] = np.asarray(qd, dtype=float)
        mujoco.mj_forward(self.model, self.data)
        self._synced = True

    def sync(self) -> None:
        """Bring MuJoCo's positions, Jacobians and velocities to the arm's current state.

        After a step they are those of the last sub-step's start, one sub-step behind the
        state; the next step computes them anew, so this changes no motion.
        """
        if self._synced:
            return
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)  # the Jacobians' axes and centres of mass
        mujoco.mj_comVel(m, d)
        self._jacobian_fresh = False
        self._synced = True

    def joint_positions(self) -> tuple[float, ...]:
        return tuple(self.q.tolist())

    def joint_speeds(self) -> tuple[float, ...]:
        return tuple(self.qd.tolist())

    def jacobian(self) -> Vector:
        """The TCP's geometric Jacobian (rows vx vy vz wx wy wz, base frame) at the arm's state."""
        self.sync()
        if self._jacobian_fresh:
            return self._jac
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._tcp_site)
        self._jac[:3] = self._jacp[:, self._dadr]
        self._jac[3:] = self._jacr[:, self._dadr]
        self._jacobian_fresh = True
        return self._jac

    def tcp_pose(self) -> tuple[float, ...]:
        """The TCP site's pose (base frame, rotation vector) at the arm's state."""
        self.sync()
        x, y, z = self._site_xpos.tolist()
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._site_xmat.tolist()
        rx, ry, rz = mat_to_rotvec((r00, r01, r02, r10, r11, r12, r20, r21, r22))
        return (x, y, z, rx, ry, rz)

    def tcp_speed(self) -> tuple[float, ...]:
        """The TCP's twist (base frame: linear, then angular) at the arm's state."""
        return tuple(np.dot(self.jacobian(), self.qd).tolist())

    def tcp_position(self) -> Vector:
        self.sync()
        return np.array(self._site_xpos, dtype=float)

    def momentum(self) -> float:
        """The norm of the arm's linear momentum (kg m/s)."""
        self.sync()
        mujoco.mj_subtreeVel(self.model, self.data)
        x, y, z = self._linvel.tolist()
        return math.sqrt(x * x + y * y + z * z) * self._arm_mass

    # -- stepping --------------------------------------------------------------------------

    def step(
        self,
        q_target: Floats,
        qd_target: Floats,
        *,
        free: bool = False,
        external: Floats | None = None,
    ) -> None:
        """One control step: servo to the target (or float, when ``free``) for every sub-step.

        ``external`` is a wrench (base frame, torque about the TCP) pushed on the tool.
        """
        m, d = self.model, self.data
        qt = np.asarray(q_target, dtype=float)
        qdt = np.asarray(qd_target, dtype=float)
        push = None if external is None or not any(external) else np.asarray(external, float)
        self._jacobian_fresh = False
        self._synced = False
        qpos, qvel, bias, applied = self.q, self.qd, self._bias, self._applied
        tau, error, rate_error = self._tau, self._error, self._rate_error
        dofs = self._dadr
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for _ in range(self.substeps):
            step1(m, d)
            # In place, in the order of: bias + kp (qt - q) + kd (qdt - qd), or bias - c qd.
            if free:
                np.multiply(self.free_damping, qvel, out=tau)
                np.subtract(bias, tau, out=tau)
            else:
                np.subtract(qt, qpos, out=error)
                error *= self.kp
                np.subtract(qdt, qvel, out=rate_error)
                rate_error *= self.kd
                np.add(bias, error, out=tau)
                tau += rate_error
            applied[dofs] = tau  # the other entries stay 0: a push on the tool acts on these
            if push is not None:
                point = self._site_xpos
                mujoco.mj_applyFT(m, d, push[:3], push[3:], point, self._tool_body, applied)
            step2(m, d)
        self.torques = tau.copy()
        # Contacts are read once per control step, as the controller samples its sensors.
        wrench, contact, peak = self._contacts()
        self.tool_wrench = wrench
        if push is not None:
            self.tool_wrench = self.tool_wrench + push
        self.tool_contact = contact
        self.max_robot_force = peak

    def _contacts(self) -> tuple[Vector, bool, float]:
        """The scene's wrench on the tool (at the TCP), tool contact, the largest link force."""
        m, d = self.model, self.data
        n = d.ncon
        if n == 0:
            return np.zeros(6), False, 0.0
        contacts = d.contact
        links, on_tool = self._geom_link, self._geom_on_tool
        local = self._force
        contact_force = mujoco.mj_contactForce
        totals: dict[int, list[float]] = {}
        touching = False
        w0 = w1 = w2 = w3 = w4 = w5 = 0.0
        tx, ty, tz = self._site_xpos.tolist()
        # One copy of each column: indexing MuJoCo's contact struct per contact is slow.
        frames = contacts.frame[:n].tolist()
        positions = contacts.pos[:n].tolist()
        for i, (g1, g2) in enumerate(contacts.geom[:n].tolist()):
            b1, b2 = links[g1], links[g2]
            on1 = b1 >= 0
            if on1 == (b2 >= 0):
                continue
            contact_force(m, d, i, local)
            # The normal and tangents are the frame's rows; the force is geom1's on geom2.
            f0, f1, f2, _, _, _ = local.tolist()
            r = frames[i]
            sign = -1.0 if on1 else 1.0
            fx = sign * (r[0] * f0 + r[3] * f1 + r[6] * f2)
            fy = sign * (r[1] * f0 + r[4] * f1 + r[7] * f2)
            fz = sign * (r[2] * f0 + r[5] * f1 + r[8] * f2)
            body = b1 if on1 else b2
            total = totals.get(body)
            if total is None:
                totals[body] = [fx, fy, fz]
            else:
                total[0] += fx
                total[1] += fy
                total[2] += fz
            if on_tool[g1 if on1 else g2]:
                touching = True
                px, py, pz = positions[i]
                rx, ry, rz = px - tx, py - ty, pz - tz
                w0 += fx
                w1 += fy
                w2 += fz
                w3 += ry * fz - rz * fy
                w4 += rz * fx - rx * fz
                w5 += rx * fy - ry * fx
        largest = 0.0
        for x, y, z in totals.values():
            largest = max(largest, math.sqrt(x * x + y * y + z * z))
        return np.array((w0, w1, w2, w3, w4, w5)), touching, largest
