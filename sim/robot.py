"""The simulated differential-drive robot: URDF in `sim/assets/`, loaded into a PyBullet client.

Two driven wheels (velocity motors with a torque limit) and one frictionless caster. The pose
reported is that of the URDF base frame (the axle midpoint), recovered from PyBullet's
centre-of-mass frame, which `getBasePositionAndOrientation` returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

from controller.tracking import DriveGeometry
from sim.bullet import p

URDF_NAME = "diff_drive.urdf"


@dataclass(frozen=True)
class RobotSpec:
    """Numbers of `diff_drive.urdf` and its motors; the URDF is the source of the geometry."""

    wheel_radius_m: float = 0.05
    track_width_m: float = 0.30
    footprint_radius_m: float = 0.19  # below the 0.25 m planning clearance minus a 0.06 m margin
    axle_height_m: float = 0.05
    max_wheel_speed_radps: float = 30.0  # 1.5 m/s at the rim
    max_wheel_torque_nm: float = 4.0  # per wheel motor
    wheel_friction: float = 1.0  # rubber on the floor (floor friction 1.0)
    wheel_rolling_friction: float = 0.0

    @property
    def drive(self) -> DriveGeometry:
        return DriveGeometry(self.wheel_radius_m, self.track_width_m, self.max_wheel_speed_radps)


def urdf_path() -> str:
    return str(resources.files("sim") / "assets" / URDF_NAME)


class Robot:
    """A loaded robot: set wheel speeds, read the base pose and body velocities."""

    def __init__(self, client: int, pose: tuple[float, float, float], spec: RobotSpec | None = None) -> None:
        self.client = client
        self.spec = spec or RobotSpec()
        x, y, th = pose
        flags = p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER
        self.body = p.loadURDF(
            urdf_path(),
            basePosition=[x, y, self.spec.axle_height_m],
            baseOrientation=p.getQuaternionFromEuler([0.0, 0.0, th]),
            flags=flags,
            physicsClientId=client,
        )
        names = {
            p.getJointInfo(self.body, k, physicsClientId=client)[1].decode(): k
            for k in range(p.getNumJoints(self.body, physicsClientId=client))
        }
        self.wheels = [names["wheel_left_joint"], names["wheel_right_joint"]]
        caster = names["caster_joint"]
        for k in self.wheels:
            p.changeDynamics(
                self.body,
                k,
                lateralFriction=self.spec.wheel_friction,
                rollingFriction=self.spec.wheel_rolling_friction,
                spinningFriction=0.0,
                physicsClientId=client,
            )
        p.changeDynamics(
            self.body,
            caster,
            lateralFriction=0.0,
            rollingFriction=0.0,
            spinningFriction=0.0,
            physicsClientId=client,
        )
        # URDF origin -> centre of mass offset in the base frame, to undo it when reading the pose.
        self._com_local = p.getDynamicsInfo(self.body, -1, physicsClientId=client)[3]
        self.set_wheel_speeds(0.0, 0.0)

    def set_wheel_speeds(self, left_radps: float, right_radps: float) -> None:
        """Velocity-motor targets for the two wheels (torque-limited)."""
        tau = self.spec.max_wheel_torque_nm
        p.setJointMotorControlArray(
            self.body,
            self.wheels,
            p.VELOCITY_CONTROL,
            targetVelocities=[left_radps, right_radps],
            forces=[tau, tau],
            physicsClientId=self.client,
        )

    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the base frame (axle midpoint) in the world [m, m, rad]."""
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        m = p.getMatrixFromQuaternion(orn)
        cx, cy, cz = self._com_local
        # world_com = origin + R @ com_local  ->  origin = world_com - R @ com_local
        x = pos[0] - (m[0] * cx + m[1] * cy + m[2] * cz)
        y = pos[1] - (m[3] * cx + m[4] * cy + m[5] * cz)
        return (x, y, math.atan2(m[3], m[0]))

    def velocity(self) -> tuple[float, float]:
        """(forward speed [m/s], yaw rate [rad/s]) of the base frame (not of the centre of mass)."""
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=self.client)
        _, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        m = p.getMatrixFromQuaternion(orn)
        cx, cy, cz = self._com_local
        rx = m[0] * cx + m[1] * cy + m[2] * cz  # COM offset in the world frame
        ry = m[3] * cx + m[4] * cy + m[5] * cz
        # v_origin = v_com - omega x r  (planar part)
        vx = lin[0] + ang[2] * ry
        vy = lin[1] - ang[2] * rx
        return (vx * m[0] + vy * m[3], ang[2])

    def wheel_speeds(self) -> tuple[float, float]:
        states = p.getJointStates(self.body, self.wheels, physicsClientId=self.client)
        return (states[0][1], states[1][1])
