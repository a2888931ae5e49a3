"""The PA-10's joint servos: PD position control with velocity feed-forward, integrated
implicitly like the PD-controlled actuators of Drake's SAP solver, without their constrained
solve at every step.

SAP's PD actuator applies u = -Kp (q⁺ - q_d) - Kd (v⁺ - v_d) with q⁺ = q + h v⁺ at the end of
the step h, which makes every step a constrained solve.
Expanded, the same law is an explicit part and a viscous part on v⁺:

    u = [Kp (q_d - q) + Kd v_d]  -  (Kd + h Kp) v⁺

The discrete plant integrates joint damping implicitly, so giving each joint the damping
D = Kd + h Kp (add_world's joint_damping) and feeding the explicit part to the actuation input
is SAP's PD to rounding (tests/test_servo.py), and leaves the step unconstrained.

The torque limit is the servo's. Over the step the law applies u = u₀ - D (v⁺ - v), with
u₀ = Kp (q_d - q) + Kd v_d - D v known at its start; for a joint alone (M_ii (v⁺ - v) = h u)
that is u = u₀ / (1 + h D / M_ii). So the servo clamps u₀ at ±effort·(1 + h D / M_ii), and the
applied torque comes out at the effort limit while the joint saturates (exactly for a joint
decoupled from the others, nearly so for the arm's), and as SAP's otherwise. The plant's own
clamp of the actuation input, which would cut into the D v given back, is lifted.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer, Saturation

SERVO_BANDWIDTH_RAD_S = 200.0
"""The joint servos' natural frequency ω (rad/s), critically damped. Every joint gets the same
ω — gains Kp = ω²·M_ii, Kd = 2ω·M_ii from the mass matrix's diagonal at the start — so the
joints lag their commands alike and the arm stays on the self-motion manifold: a common lag
moves the elbow late, not the flange."""


class ServoGains(NamedTuple):
    """Per joint (7,): stiffness kp (N·m/rad), damping kd (N·m·s/rad) and the inertia M_ii
    (kg·m²) they were set from, for a plant stepping time_step_s."""

    kp: np.ndarray
    kd: np.ndarray
    inertia: np.ndarray
    time_step_s: float

    @property
    def joint_damping(self) -> np.ndarray:
        """D = Kd + h·Kp (N·m·s/rad): the part of the law the plant integrates implicitly."""
        return self.kd + self.time_step_s * self.kp

    def clamp_limits(self, effort) -> np.ndarray:
        """The bounds on u₀ that keep the torque applied over a step within ±effort (7,)."""
        return np.asarray(effort, dtype=float) * (1.0 + self.time_step_s * self.joint_damping / self.inertia)


def servo_gains(plant: MultibodyPlant, arm, q, time_step_s: float,
                bandwidth_rad_s: float = SERVO_BANDWIDTH_RAD_S) -> ServoGains:
    """Bandwidth ω on every joint of the model instance `arm`, critically damped, from the
    finalized plant's mass matrix with the arm at q (one position per joint of the arm; the
    rest of the plant at its defaults), for a simulation stepping time_step_s. The joint
    damping must be in the simulated plant before it is finalized, so the gains come from a
    plant of the same arm built first (e.g. drake_srs.station.make_pa10_plant)."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, arm, np.asarray(q, dtype=float))
    velocities = [plant.get_joint(j).velocity_start() for j in plant.GetJointIndices(arm)
                  if plant.get_joint(j).num_velocities() == 1]
    inertia = np.diag(plant.CalcMassMatrix(context))[velocities]
    return ServoGains(bandwidth_rad_s**2 * inertia, 2.0 * bandwidth_rad_s * inertia, inertia, float(time_step_s))


def add_joint_servo(builder: DiagramBuilder, plant: MultibodyPlant, arm, gains: ServoGains) -> Diagram:
    """Adds the servo (a Diagram of Drake's C++ primitives, named joint_servo) between its
    input `desired_state` (14,: q_d, v_d) and the arm's actuation, reading the arm's state.
    The plant must have been finalized with gains.joint_damping on the arm's joints (add_world);
    the servo clamps at the actuators' effort limits and lifts the plant's own clamp."""
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(arm)]
    first = plant.get_joint(plant.GetJointIndices(arm)[0]).velocity_start()
    if [a.joint().velocity_start() - first for a in actuators] != list(range(7)):
        raise ValueError("add_joint_servo needs one actuator per joint, in the order of the arm's velocities")
    damping = np.array([a.joint().default_damping_vector()[0] for a in actuators])
    if not np.allclose(damping, gains.joint_damping, rtol=1e-12, atol=0.0):
        raise ValueError("the plant's joint damping must be the servo's joint_damping (pass it to add_world)")
    limits = gains.clamp_limits([a.effort_limit() for a in actuators])
    for actuator in actuators:
        actuator.set_effort_limit(np.inf)

    kp, kd, d = np.diag(gains.kp), np.diag(gains.kd), np.diag(gains.joint_damping)
    servo_builder = DiagramBuilder()
    inputs = servo_builder.AddSystem(Multiplexer([14, 14]))
    inputs.set_name("desired_and_measured")
    predicted = servo_builder.AddSystem(MatrixGain(np.hstack([kp, kd, -kp, -d])))
    predicted.set_name("torque_at_step_start")
    clamp = servo_builder.AddSystem(Saturation(-limits, limits))
    clamp.set_name("effort_limit")
    implicit = servo_builder.AddSystem(MatrixGain(np.hstack([np.zeros((7, 7)), d])))
    implicit.set_name("damping_given_back")
    total = servo_builder.AddSystem(Adder(2, 7))
    total.set_name("actuation")
    servo_builder.ExportInput(inputs.get_input_port(0), "desired_state")
    state = servo_builder.ExportInput(inputs.get_input_port(1), "state")
    servo_builder.ConnectInput(state, implicit.get_input_port())
    servo_builder.Connect(inputs.get_output_port(), predicted.get_input_port())
    servo_builder.Connect(predicted.get_output_port(), clamp.get_input_port())
    servo_builder.Connect(clamp.get_output_port(), total.get_input_port(0))
    servo_builder.Connect(implicit.get_output_port(), total.get_input_port(1))
    servo_builder.ExportOutput(total.get_output_port(), "actuation")
    servo = builder.AddSystem(servo_builder.Build())
    servo.set_name("joint_servo")
    builder.Connect(plant.get_state_output_port(arm), servo.GetInputPort("state"))
    builder.Connect(servo.GetOutputPort("actuation"), plant.get_actuation_input_port(arm))
    return servo
