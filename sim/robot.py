"""The simulated differential-drive robot, built from a robot profile and loaded into PyBullet.

Two driven wheels (velocity motors with a torque limit) and one frictionless caster. The URDF is
generated from the profile at load time (`sim.urdf`; the default profile gives
`sim/assets/diff_drive.urdf` byte for byte). The pose reported is that of the URDF base frame
(the axle midpoint), recovered from PyBullet's centre-of-mass frame, which
`getBasePositionAndOrientation` returns.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from controller.profile import RobotProfile, default_profile, load_profile
from controller.tracking import DriveGeometry
from sim.bullet import p
from sim.urdf import urdf_text

URDF_NAME = "diff_drive.urdf"


@dataclass(frozen=True)
class RobotSpec:
    """The simulated robot: a profile (geometry, mass, motors) and the wheels' contact friction."""

    profile: RobotProfile = field(default_factory=default_profile)
    wheel_friction: float = 1.0  # rubber on the floor (floor friction 1.0)
    wheel_rolling_friction: float = 0.0

    @classmethod
    def from_profile(cls, profile: str | RobotProfile | None = None) -> RobotSpec:
        """The spec of a profile given by name, file or value (None: the default)."""
        return cls(load_profile(profile))

    @property
    def wheel_radius_m(self) -> float:
        return self.profile.wheel_radius_m

    @property
    def track_width_m(self) -> float:
        return self.profile.track_width_m

    @property
    def footprint_radius_m(self) -> float:
        return self.profile.footprint_radius_m

    @property
    def axle_height_m(self) -> float:
        """The wheels stand on the floor: the base frame sits at wheel-radius height."""
        return self.profile.wheel_radius_m

    @property
    def max_wheel_speed_radps(self) -> float:
        return self.profile.max_wheel_speed_radps

    @property
    def max_wheel_torque_nm(self) -> float:
        return self.profile.max_wheel_torque_nm

    @property
    def drive(self) -> DriveGeometry:
        return self.profile.drive

    @property
    def urdf(self) -> str:
        """The URDF document of this robot."""
        return urdf_text(self.profile)


def urdf_path() -> str:
    """The default robot's URDF as shipped (what the default profile generates)."""
    return str(resources.files("sim") / "assets" / URDF_NAME)


def _load_urdf(client: int, text: str, name: str, **kwargs) -> int:
    """loadURDF of a URDF text (PyBullet reads a file: a temporary one, removed after loading)."""
    with tempfile.TemporaryDirectory(prefix="apso-urdf-") as tmp:
        file = Path(tmp) / f"{name}.urdf"
        file.write_text(text)
        return p.loadURDF(str(file), physicsClientId=client, **kwargs)


class Robot:
    """A loaded robot: set wheel speeds, read the base pose and body velocities."""

    def __init__(self, client: int, pose: tuple[float, float, float], spec: RobotSpec | None = None) -> None:
        self.client = client
        self.spec = spec or RobotSpec()
        x, y, th = pose
        flags = p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER
        self.body = _load_urdf(
            client,
            self.spec.urdf,
            self.spec.profile.name,
            basePosition=[x, y, self.spec.axle_height_m],
            baseOrientation=p.getQuaternionFromEuler([0.0, 0.0, th]),
            flags=flags,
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

    def extent_m(self) -> float:
        """How far any collision shape of the robot reaches from its base frame's vertical axis,
        in the plane [m]: the farthest corner of the links' bounding boxes (which Bullet pads
        by its collision margin), measured as loaded. A wheel spinning about its axle and the
        whole robot turning about the vertical keep within this radius."""
        x, y, _ = self.pose()
        reach = 0.0
        for link in range(-1, p.getNumJoints(self.body, physicsClientId=self.client)):
            lo, hi = p.getAABB(self.body, link, physicsClientId=self.client)
            for cx in (lo[0], hi[0]):
                for cy in (lo[1], hi[1]):
                    reach = max(reach, math.hypot(cx - x, cy - y))
        return reach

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
