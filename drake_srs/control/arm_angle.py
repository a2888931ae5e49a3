"""The virtual spring-damper of section 4.1: the arm angle ψ moves the elbow out of an
obstacle's safety zone while the flange pose stays put (eqs 7-10).

Read as DESIGN.md ("What the paper leaves open") asks:

- Eq 9 is the law (eq 8 swaps K_p and K_i). The perturbation of the arm angle is
  φ* = s·K_p·C⁺/r + K_i·I/r  with  I = ∫ s·K(C_f)·C_f dt  while the elbow is in the zone,
  C⁺ = max(C_f, 0), r the redundancy circle's radius and s = ±1 the direction (below). Units:
  ψ, φ in rad; C_f, r, d_st, d_r, d0 in m; K_p is dimensionless, K_i in 1/s, I in m·s.
  The commanded φ follows φ* first order (response_time_constant_s, the damper): applied
  as it stands at each tick, eq 9 would be a fixed-point iteration in ψ that oscillates.
- The nonlinear gain K(C_f) of eq 10 sits inside the integral: the integral builds up gently
  as the elbow enters the zone and is *kept* when it leaves, so ψ does not snap back to its
  nominal value at the zone boundary (the smoothness the paper asks of K(C_f)). Multiplying
  the integral itself by K(C_f), read literally, would drop the held perturbation to zero
  exactly where the elbow leaves the zone and wind the integral up without bound there.
- The sign s of C_f: the elbow moves along the redundancy circle with ∂p_E/∂ψ = u × (p_E - c);
  ψ moves so that the elbow goes away from the obstacle along that tangent.
- No wind-up outside the zone: outside it (or with no obstacle) the integral is reset to
  exactly the perturbation held, I = φ·r/K_i, and only decays, first order with
  return_time_constant_s, at a rate weighted by K(-C_f) (full rate once the elbow is d0
  outside the zone, or with no obstacle). The elbow so settles on the zone's boundary
  while the obstacle stays, and returns smoothly to the nominal ψ once it has gone.
- ψ never jumps: the command moves by at most max_rate_rad_s·dt per tick, and is clamped
  into the feasible arm-angle interval holding the current ψ, `interval_margin_rad` inside
  its ends, so the arm never crosses an infeasible gap or a singular arm angle. The IK may
  still refuse a step (a joint whose range exceeds a turn reaching its limit on the current
  branch: feasible_arm_angles counts its other turn as feasible); the law then starts again
  from the last ψ carried out. The integral does not grow while the command is saturated
  (rate-limited, clamped or refused).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from drake_srs.kinematics import PA10, SrsArm, elbow_on_circle

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """angle mapped into [-π, π]."""
    return math.remainder(angle, TWO_PI)


@dataclass(frozen=True)
class AvoidanceParams:
    """Tuning of the arm-angle spring-damper (SI units, angles in rad).

    The defaults avoid an elbow approached at 0.2-0.5 m/s (the paper's Figs 7 and 8) at
    T_r = 1 ms without oscillation. Linearised, with the obstacle along the tangent, the
    intrusion obeys τ·C̈ + (1 + K_p)·Ċ + K_i·C = 0 (τ = response_time_constant_s): K_p = 2,
    K_i = 40 /s and τ = 20 ms make it overdamped (τ·K_i = 0.8 < (1 + K_p)²/4), poles at
    -15 and -135 /s, slow against the motion yet 20 ticks and more from the discrete limit.
    d0 = 0.02 m keeps the creep onto the zone's edge short (about 1 mm of intrusion left
    after 2 s). max_rate_rad_s = 1 rad/s moves an elbow on a 0.3 m circle at 0.3 m/s; it is
    the speed limit of the PA-10's S1 and S2, but joint speeds are not limited here (S1
    reaches 1.5 rad/s at that rate with the elbow out to the side).
    """

    d_st: float = 0.15
    """m: the stand-off distance, the safety zone's radius beyond the link."""
    d_r: float = PA10.arm_link_radius
    """m: the link radius of the upper arm and forearm (the paper's d_r)."""
    K_p: float = 2.0
    """Dimensionless: φ = K_p·C_f/r, the proportional term of eq 9."""
    K_i: float = 40.0
    """1/s: the integral term of eq 9, K_i/r·∫K(C_f)·C_f dt."""
    d0: float = 0.02
    """m: the intrusion at which the nonlinear gain K(C_f) of eq 10 reaches 1."""
    response_time_constant_s: float = 0.02
    """s: the virtual damper. In the zone φ follows eq 9's value first order with this time
    constant, which makes the law a stable ODE whatever T_r: eq 9 applied as it stands, with
    the elbow where the last command put it, is a fixed-point iteration that oscillates once
    K_p·cos(obstacle, tangent) > 1."""
    max_rate_rad_s: float = 1.0
    """rad/s: the fastest the commanded ψ may move."""
    max_acceleration_rad_s2: float = 40.0
    """rad/s²: the fastest the commanded ψ's rate may change. Camera noise makes C_f jump from
    frame to frame; limiting ψ's acceleration keeps the joints' accelerations within what
    their servos track, so the flange stays put (full rate is reached in 25 ms)."""
    return_time_constant_s: float = 0.5
    """s: the time constant of the first-order return to the nominal ψ."""
    interval_margin_rad: float = 0.02
    """rad: how far inside the ends of its feasible interval the command is kept."""
    interval_refresh_tolerance: float = 1e-3
    """The feasible interval is recomputed once an entry of X_WE (m for the position,
    dimensionless for the rotation) has moved this far from the pose it was computed at;
    interval_margin_rad covers the drift of its ends in between."""
    min_radius_m: float = 0.05
    """m: the smallest redundancy-circle radius divided by (the arm near full stretch)."""

    def __post_init__(self):
        positive = ("d_st", "K_i", "d0", "response_time_constant_s", "max_rate_rad_s", "return_time_constant_s",
                    "min_radius_m")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"AvoidanceParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("d_r", "K_p", "interval_margin_rad", "interval_refresh_tolerance"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"AvoidanceParams.{name} must be >= 0, got {getattr(self, name)}")


def intrusion(p_obstacle_W, p_elbow_W, d_st: float, d_r: float) -> float:
    """C_f of eq 7, signed: (d_st + d_r) - |p_o - p_e|, > 0 when the elbow is in the zone."""
    dx = p_obstacle_W[0] - p_elbow_W[0]
    dy = p_obstacle_W[1] - p_elbow_W[1]
    dz = p_obstacle_W[2] - p_elbow_W[2]
    return (d_st + d_r) - math.sqrt(dx * dx + dy * dy + dz * dz)


def nonlinear_gain(C_f: float, d0: float) -> float:
    """K(C_f) of eq 10: 0 outside the zone, rising linearly to 1 at an intrusion of d0."""
    return min(1.0, max(0.0, C_f / d0))


def avoidance_direction(p_obstacle_W, p_elbow_W, tangent, preferred: int = 1) -> int:
    """±1: the way ψ moves so that the elbow goes away from the obstacle along the circle's
    tangent ∂p_E/∂ψ, the sign of (p_elbow - p_obstacle)·tangent; `preferred` where the
    obstacle lies square to the tangent."""
    dot = sum((p_elbow_W[k] - p_obstacle_W[k]) * tangent[k] for k in range(3))
    if dot > 0.0:
        return 1
    if dot < 0.0:
        return -1
    return preferred


def clamp_into_interval(psi: float, psi_current: float, interval, margin: float) -> tuple[float, bool]:
    """psi moved into the feasible interval (lo, hi) that holds psi_current, `margin` inside
    its ends, reached from psi_current without leaving the interval; and whether it was
    clamped. An interval narrower than 2·margin pins psi to its middle; the whole circle
    leaves psi as it is. psi_current outside the interval is taken from the nearer end."""
    lo, hi = interval
    if hi - lo >= TWO_PI - 1e-12:
        return wrap_angle(psi), False
    current = lo + (psi_current - lo) % TWO_PI  # in [lo, lo + 2π)
    if current > hi and current - hi > lo + TWO_PI - current:
        current -= TWO_PI  # nearer the interval's low end
    target = current + wrap_angle(psi - psi_current)
    low, high = lo + margin, hi - margin
    if low > high:
        low = high = 0.5 * (lo + hi)
    clamped = min(max(target, low), high)
    return wrap_angle(clamped), clamped != target


class ArmAngleState(NamedTuple):
    """What the law carries from one tick to the next: I (m·s) the integral of eq 9, φ (rad)
    the perturbation of the last command from its nominal ψ, that command ψ (rad), and the
    last command the IK carried out (rad): where the arm is."""

    integral_m_s: float = 0.0
    phi_rad: float = 0.0
    psi_command_rad: float = 0.0
    psi_applied_rad: float = 0.0

    @classmethod
    def at_rest(cls, psi_rad: float) -> "ArmAngleState":
        """The state of an arm standing at its nominal arm angle psi_rad, unperturbed."""
        return cls(0.0, 0.0, psi_rad, psi_rad)

    def current_psi(self, last_command_applied: bool) -> float:
        """Where the arm is: the last command, or the last one carried out if it was refused."""
        return self.psi_command_rad if last_command_applied else self.psi_applied_rad


class ArmAngleInputs(NamedTuple):
    """One tick's inputs: the desired flange pose X_WE (4, 4), the nominal arm angle (rad),
    the obstacle p_WO (3,) and whether one was seen, the feasible interval (lo, hi) of X_WE
    that holds the current ψ (None where X_WE has none), and whether the IK carried out the
    last command (False where it held the one before)."""

    X_WE: np.ndarray
    psi_nominal_rad: float
    p_obstacle_W: np.ndarray
    obstacle_valid: bool
    feasible_interval: tuple[float, float] | None
    last_command_applied: bool = True


class ArmAngleResult(NamedTuple):
    """The state for the next tick, the commanded ψ (rad), the intrusion C_f (m; NaN with no
    obstacle) and whether the command was clamped into its feasible interval."""

    state: ArmAngleState
    psi_command_rad: float
    intrusion_m: float
    clamped: bool


def arm_angle_step(
    arm: SrsArm, config, state: ArmAngleState, inputs: ArmAngleInputs, params: AvoidanceParams, dt: float
) -> ArmAngleResult:
    """One tick of the spring-damper (see the module docstring): the new state, the commanded
    ψ = ψ_nominal + φ, C_f and the clamped flag.

    The law starts from where the arm is: the last command, or, where the IK refused it, the
    last one it carried out; the elbow is taken at that ψ on this tick's redundancy circle.
    A refused step counts as saturation, so the integral does not grow that way, and the
    command never strays more than one rate-limited step from the arm. A pose out of reach
    holds the state."""
    applied = inputs.last_command_applied
    psi_current = state.current_psi(applied)
    phi_current = state.phi_rad if applied else wrap_angle(psi_current - inputs.psi_nominal_rad)
    refused_way = 0.0 if applied else wrap_angle(state.psi_command_rad - state.psi_applied_rad)
    circle = elbow_on_circle(arm, inputs.X_WE, psi_current, config)
    if circle is None:
        return ArmAngleResult(ArmAngleState(state.integral_m_s, phi_current, psi_current, psi_current),
                              psi_current, math.nan, False)
    p_elbow, tangent, radius = circle
    radius = max(radius, params.min_radius_m)
    if inputs.obstacle_valid:
        c_f = intrusion(inputs.p_obstacle_W, p_elbow, params.d_st, params.d_r)
    else:
        c_f = math.nan
    d_integral = 0.0
    if c_f > 0.0:
        direction = avoidance_direction(inputs.p_obstacle_W, p_elbow, tangent, preferred=-1 if phi_current < 0 else 1)
        d_integral = direction * nonlinear_gain(c_f, params.d0) * c_f * dt
        phi_eq9 = (direction * params.K_p * c_f + params.K_i * (state.integral_m_s + d_integral)) / radius
        lag = 1.0 - math.exp(-dt / params.response_time_constant_s)
        phi_target = phi_current + lag * (phi_eq9 - phi_current)
    else:  # outside the zone, or no obstacle: the held perturbation decays
        leak = 1.0 if math.isnan(c_f) else nonlinear_gain(-c_f, params.d0)
        phi_target = phi_current * math.exp(-leak * dt / params.return_time_constant_s)
    psi_target = inputs.psi_nominal_rad + phi_target
    max_step = params.max_rate_rad_s * dt
    step = wrap_angle(psi_target - psi_current)
    last_step = wrap_angle(state.psi_command_rad - state.psi_applied_rad) if applied else 0.0
    max_change = params.max_acceleration_rad_s2 * dt * dt
    limited = min(max(step, -max_step, last_step - max_change), max_step, last_step + max_change)
    psi = psi_current + limited
    clamped = False
    if inputs.feasible_interval is not None:
        psi, clamped = clamp_into_interval(psi, psi_current, inputs.feasible_interval, params.interval_margin_rad)
    else:
        psi = wrap_angle(psi)
    phi = wrap_angle(psi - inputs.psi_nominal_rad)
    if c_f > 0.0:
        saturated = clamped or limited != step
        if (saturated and d_integral * wrap_angle(psi_target - psi) > 0.0) or d_integral * refused_way > 0.0:
            d_integral = 0.0  # anti-wind-up: the command cannot follow further that way
        integral = state.integral_m_s + d_integral
    else:
        integral = phi * radius / params.K_i  # exactly what is held: nothing winds up
    return ArmAngleResult(ArmAngleState(integral, phi, psi, psi_current), psi, c_f, clamped)
