import math

import numpy as np
import pytest

from planner.problem import DEFAULT_CLEARANCE_M
from sim.bullet import p
from sim.execute import ExecutionConfig, configure_engine
from sim.robot import Robot, RobotSpec


@pytest.fixture()
def floor_client():
    client = p.connect(p.DIRECT)
    configure_engine(client, ExecutionConfig())  # the run's settings (Bullet keeps some process-wide)
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
    floor = p.createMultiBody(0.0, plane, physicsClientId=client)
    p.changeDynamics(floor, -1, lateralFriction=1.0, physicsClientId=client)
    yield client
    p.disconnect(physicsClientId=client)


def settle(client, steps=120):
    for _ in range(steps):
        p.stepSimulation(physicsClientId=client)


@pytest.mark.parametrize("heading", [0.0, 0.4, math.pi / 2, 2.5])
def test_footprint_fits_inside_planning_clearance(floor_client, heading):
    robot = Robot(floor_client, (2.0, 3.0, heading))
    settle(floor_client)
    x, y, th = robot.pose()
    assert (x, y) == pytest.approx((2.0, 3.0), abs=1e-3)
    assert math.remainder(th - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-3)
    # a shelf face at the clearance minus 3 cm from the robot's centre, on each side: no overlap
    gap = DEFAULT_CLEARANCE_M - 0.03
    half = 0.5
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[half, half, 1.0], physicsClientId=floor_client
        )
        box = p.createMultiBody(
            0.0,
            shape,
            basePosition=[x + dx * (gap + half), y + dy * (gap + half), 1.0],
            physicsClientId=floor_client,
        )
        closest = p.getClosestPoints(robot.body, box, distance=0.2, physicsClientId=floor_client)
        assert min(c[8] for c in closest) > 0.005
        p.removeBody(box, physicsClientId=floor_client)
    assert RobotSpec().footprint_radius_m <= DEFAULT_CLEARANCE_M - 0.05
    mass = sum(
        p.getDynamicsInfo(robot.body, k, physicsClientId=floor_client)[0]
        for k in range(-1, p.getNumJoints(robot.body, physicsClientId=floor_client))
    )
    assert 10.0 < mass < 30.0


def test_wheels_roll_without_slip_and_turn_in_place(floor_client):
    spec = RobotSpec()
    robot = Robot(floor_client, (0.0, 0.0, 0.0), spec)
    settle(floor_client)
    robot.set_wheel_speeds(10.0, 10.0)  # 0.5 m/s
    settle(floor_client, 240)
    v, w = robot.velocity()
    assert v == pytest.approx(10.0 * spec.wheel_radius_m, rel=0.01) and abs(w) < 1e-3
    robot.set_wheel_speeds(-6.0, 6.0)  # in place: omega = 2 r w / b = 2 rad/s
    settle(floor_client, 60)
    x0, y0, th0 = robot.pose()
    settle(floor_client, 120)  # 0.5 s
    x1, y1, th1 = robot.pose()
    assert math.hypot(x1 - x0, y1 - y0) < 0.01  # the axle midpoint stays put (open loop)
    omega = 2 * spec.wheel_radius_m * 6.0 / spec.track_width_m
    assert math.remainder(th1 - th0, 2 * math.pi) == pytest.approx(0.5 * omega, rel=0.01)


def test_pose_is_the_urdf_origin_not_the_centre_of_mass(floor_client):
    robot = Robot(floor_client, (1.0, 1.0, math.pi / 2))
    settle(floor_client)
    com = p.getBasePositionAndOrientation(robot.body, physicsClientId=floor_client)[0]
    x, y, _ = robot.pose()
    # the COM sits 3 cm behind the axle: facing +y, that is 3 cm towards -y
    assert np.allclose([com[0] - x, com[1] - y], [0.0, -0.03], atol=1e-3)
