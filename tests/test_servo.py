"""The joint servo alone (its torque law and clamp) and against Drake's own PD-controlled
actuators: on the same plant, the two give the same motion to rounding while no joint saturates."""

import numpy as np
import pytest
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, Multiplexer, Sine

from drake_srs.diagram import initial_configuration
from drake_srs.scene import add_world
from drake_srs.kinematics import PA10
from drake_srs.scenario import load_scenario
from drake_srs.station import make_pa10_plant
from drake_srs.systems.servo import SERVO_BANDWIDTH_RAD_S, add_joint_servo, servo_gains

SCENARIO = load_scenario("fig7_from_right")
T_R = SCENARIO.rates.robot_period_s
Q0 = initial_configuration(SCENARIO)
GAINS = servo_gains(*make_pa10_plant(), Q0, T_R)
EFFORT = np.array(PA10.effort_max)
SATURATED_AGREEMENT_RAD = 3e-3
"""How near the servo stays to Drake's PD actuators while joints saturate (their clamps differ;
2.0 mrad measured here, where S1 and S2 are asked twice their torque)."""


def test_gains_give_every_joint_the_same_bandwidth_critically_damped():
    plant, arm = make_pa10_plant()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, arm, Q0)
    inertia = np.diag(plant.CalcMassMatrix(context))
    assert np.allclose(GAINS.kp, SERVO_BANDWIDTH_RAD_S**2 * inertia, rtol=1e-14)
    assert np.allclose(GAINS.kd, 2 * SERVO_BANDWIDTH_RAD_S * inertia, rtol=1e-14)
    assert np.allclose(GAINS.joint_damping, GAINS.kd + T_R * GAINS.kp, rtol=1e-14)
    assert np.allclose(servo_gains(*make_pa10_plant(), Q0, T_R, 100.0).kp, GAINS.kp / 4, rtol=1e-14)


def servo_alone():
    builder = DiagramBuilder()
    world = add_world(builder, SCENARIO, joint_damping=GAINS.joint_damping)
    servo = add_joint_servo(builder, world.plant, world.arm, GAINS)
    diagram = builder.Build()
    return diagram, world, servo


@pytest.mark.parametrize("error_rad, velocity_rad_s", [(1e-4, 0.05), (0.05, 0.3), (-0.2, -0.5)])
def test_torque_is_the_clamped_law_at_step_start_plus_the_damping_given_back(error_rad, velocity_rad_s):
    diagram, world, servo = servo_alone()
    context = diagram.CreateDefaultContext()
    plant_context = world.plant.GetMyMutableContextFromRoot(context)
    v = np.full(7, velocity_rad_s)
    world.plant.SetPositions(plant_context, world.arm, Q0)
    world.plant.SetVelocities(plant_context, world.arm, v)
    q_desired, v_desired = Q0 + error_rad, np.full(7, 0.1)
    servo_context = servo.GetMyContextFromRoot(context)
    servo.GetInputPort("desired_state").FixValue(servo_context, np.concatenate([q_desired, v_desired]))
    u = servo.GetOutputPort("actuation").Eval(servo_context)
    d = GAINS.joint_damping
    at_start = GAINS.kp * (q_desired - Q0) + GAINS.kd * v_desired - d * v
    limits = EFFORT * (1 + T_R * d / GAINS.inertia)
    assert np.allclose(u, np.clip(at_start, -limits, limits) + d * v, rtol=1e-12, atol=1e-9)
    assert (abs(at_start) > limits).any() == (abs(error_rad) > 1e-3)  # the large errors saturate


def test_the_servo_owns_the_torque_limit_and_checks_the_plant_damping():
    _, world, _ = servo_alone()
    assert all(world.plant.get_joint_actuator(i).effort_limit() == np.inf
               for i in world.plant.GetJointActuatorIndices(world.arm))
    builder = DiagramBuilder()
    undamped = add_world(builder, SCENARIO)
    with pytest.raises(ValueError, match="joint damping"):
        add_joint_servo(builder, undamped.plant, undamped.arm, GAINS)


def simulate_tracking(with_servo: bool, amplitude_rad: float, duration_s: float = 0.5) -> np.ndarray:
    """q every 10 ms while the arm tracks Q0 + amplitude·sin(2t) on every joint, through the
    servo or through Drake's PD-controlled actuators with the same gains."""
    builder = DiagramBuilder()
    world = add_world(builder, SCENARIO, joint_damping=GAINS.joint_damping if with_servo else None)
    plant, arm = world.plant, world.arm
    plant.SetDefaultPositions(arm, Q0)
    sine = builder.AddSystem(Sine(np.full(7, amplitude_rad), np.full(7, 2.0), np.zeros(7), 7))
    offset = builder.AddSystem(ConstantVectorSource(Q0))
    q_desired = builder.AddSystem(Adder(2, 7))
    builder.Connect(sine.get_output_port(0), q_desired.get_input_port(0))
    builder.Connect(offset.get_output_port(), q_desired.get_input_port(1))
    desired = builder.AddSystem(Multiplexer([7, 7]))
    builder.Connect(q_desired.get_output_port(), desired.get_input_port(0))
    builder.Connect(sine.get_output_port(1), desired.get_input_port(1))
    if with_servo:
        target = add_joint_servo(builder, plant, arm, GAINS).GetInputPort("desired_state")
    else:
        for index, kp, kd in zip(plant.GetJointActuatorIndices(arm), GAINS.kp, GAINS.kd, strict=True):
            plant.get_joint_actuator(index).set_controller_gains(PdControllerGains(p=kp, d=kd))
        target = plant.get_desired_state_input_port(arm)
    builder.Connect(desired.get_output_port(), target)
    simulator = Simulator(builder.Build())
    samples = []
    for t in np.arange(0.01, duration_s + 1e-9, 0.01):
        simulator.AdvanceTo(t)
        samples.append(plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()), arm))
    return np.array(samples)


def test_the_servo_moves_the_arm_as_drakes_pd_actuators_do():
    servo, drake_pd = simulate_tracking(True, 0.02), simulate_tracking(False, 0.02)
    assert np.abs(servo - Q0).max() > 0.015  # it moved
    assert np.allclose(servo, drake_pd, rtol=0.0, atol=1e-12)


def test_a_saturating_servo_stays_near_drakes_clamped_pd():
    """At 0.3 rad and 2 rad/s the feed-forward alone asks more than S2's 200 N·m: both clamp."""
    servo, drake_pd = simulate_tracking(True, 0.3), simulate_tracking(False, 0.3)
    unclamped_feed_forward = GAINS.kd * 0.3 * 2.0
    assert (unclamped_feed_forward > EFFORT).any()
    assert np.abs(servo - drake_pd).max() < SATURATED_AGREEMENT_RAD
