"""The whole-arm arm-angle law (issue 11, deliverable 2): ψ chosen for the clearance of every
link to every seen obstacle point, with a stand-off that grows with the approach speed, ψ's
rate bounded by the joints' speed limits, and a flag where no arm angle is safe.

While the flange holds its pose, the arm angle ψ is the arm's only freedom, and only the
elbow moves with it: on the redundancy circle, p_E(ψ) = c + cos(ψ - ψ_c)·(p_E(ψ_c) - c) +
sin(ψ - ψ_c)·t (t = ∂p_E/∂ψ at ψ_c). The shoulder centre, the wrist centre and the flange's
axis are fixed by the pose, so every link's capsule (arm.capsules: the upper arm S3 from the
shoulder towards the elbow, the elbow sphere E1, the forearm E2 from the elbow towards the
wrist, the wrist sphere W1, the hand W2 along the flange's axis, and the base links, which ψ
does not move) is placed in closed form from them at any ψ. The law is split by rate:

Once per camera frame (plan_arm_angle: arrays, ≤ 3 ms):

1. Grid. Arm angles ψ_i = i·δψ (grid_step_rad; a fixed grid, so a held pose gives the same
   cells frame after frame) within window_rad of the current ψ_c, kept where they lie inside
   the feasible interval holding ψ_c (interval_margin_rad inside its ends; the arm never
   crosses an infeasible gap) and solve_ik_batch solves them. The cells joined to ψ_c's
   nearest cell without a gap are the reachable ones.
2. Joint-speed bound. Between neighbouring cells every joint changes by Δq_j, so ψ may move
   at most ψ̇_max = min_j b_j·δψ/|Δq_j| there (and at most max_rate_rad_s), b_j =
   rate_fraction·v_max_j - |q̇_task,j| the joint's speed left once the flange's own motion
   (q̇_task, at a fixed ψ: the caller's task_rates) has taken its share; a cell takes the
   smaller bound of its two edges. The time to reach cell i from ψ_c is t_i = Σ δψ/ψ̇_max
   over the edges on the way, plus ψ̇_max/a for the acceleration (a =
   max_acceleration_rad_s2; an upper bound of the trapezoid's overhead).
3. Clearance and speed-and-separation. For every cell, capsule k and obstacle point m
   (centre p_m, radius ρ_m, velocity v_m): the clearance c = |p_m - x| - r_k - ρ_m (x the
   capsule's segment point nearest p_m) and the approach speed v_app = max(0, -v_m·n),
   n = (p_m - x)/|p_m - x|, never below min_approach_speed_m_s. Like speed-and-separation
   monitoring (ISO/TS 15066: S = v_h·(T_r + T_s) + ... + C), the clearance each cell must
   keep is d_req = d_st + v_app·(latency + t_i + T_stop): the obstacle keeps coming while
   the last frame ages (latency_s, given by the caller: the frame's age plus the time until
   the next frame can take effect), while ψ travels to the cell (t_i), and while the arm comes
   to rest should it have to stop (stopping_time_s). The cell's margin is
   m_i = min over k, m of (c - d_req). On the way to a cell the arm must not touch: a cell
   passed at t_j keeps p_j = min(c - d_min - v_app·(latency + t_j)) ≥ 0 (d_min =
   contact_margin_m; where ψ_c itself is closer, no less than ψ_c's p: the arm may always get
   away, never closer); cell i is reachable safely when every cell from ψ_c's neighbour up
   to i does (P_i = that cumulative minimum, so ψ never sweeps a link through an obstacle to
   reach the far side of it). Static structure (ObstaclePoints.movable False: the report's
   balls of no tracked obstacle, a table or a wall) stands still where cells are compared and
   passed (steps 4 and 6, and p_j): its points come at their measured speed alone, and cells
   keep stop_distance_m from them in place of d_st. A table 10 cm under the forearm then does
   not pin ψ where the forearm is farthest from it while a hand comes, nor bar the way; the
   margin m_i, and with it the protective stop and the threatened link, counts every point.
4. Choice. A cell is comfortable when it is reachable safely and every link ψ moves (the
   upper arm, the elbow, the forearm) keeps h = comfort_margin_m beyond its required
   clearance there, the travel time counted, or is within futile_margin_m of the most any
   cell gives it (as if the arm were there now: ψ cannot help a link whose nearest ball is,
   say, at the wrist end of the forearm, as near at every ψ). Among the comfortable cells ψ
   spends its freedom on the worst case: each is judged as if every point that may move (a
   tracked obstacle's, not a table's) might set off at anticipated_speed_m_s (ISO 13855's
   2 m/s for a hand; the measured speed where faster), the arm there now, and the target is, of
   the cells whose links ψ moves fall least short of h so judged (within futile_margin_m; a
   link no cell helps does not count), the one nearest the nominal ψ (then ψ_c). A still
   hand within reach thus has the elbow turned away before it sets off, when the causal law
   could otherwise start only once it has seen it move, and the task never stops for it.
   With everything beyond that reach the target is the nominal (followed exactly, tick by
   tick). Where no cell is comfortable, ψ escapes: the target is
   the cell of the largest min(m'_i, P_i - P_c), m'_i its margin as if the arm were there now
   (t_i = 0 in d_req: an obstacle faster than the elbow makes every far cell fail in time,
   yet fleeing is still best), less what the way there passes closer than d_min (or than
   now). Both comparisons add the escape reserve T_esc (escape_reserve_s) to T_stop in
   d_req: a cell is comfortable only while ψ could still leave it in time, so ψ sets off
   while a fast obstacle is far, and among escapes the cells it is not heading for (a
   smaller v_app) gain. The links ψ does
   not move are left out of both (a threatened wrist or hand has the same margin at every
   cell: counted, every cell would rank alike and ψ would stay at the nominal while the elbow
   is hit), and the choice is the same during a protective stop (a hand held near a table
   stops the task, not the elbow's avoidance). Hysteresis: the last frame's target stays
   while its value and its anticipated shortfall are within hysteresis_m of the best's and
   it is at most hysteresis_rad farther from the nominal than the best (cell-to-cell noise
   in the seen points does not make ψ dither). Escaping, ψ keeps going the way the last
   target lay: the best cell that way stays the target while it is within
   escape_hysteresis_m of the best of all (an escape that turns back on a noisy velocity
   estimate throws away what it gained, and at a few tenths of a rad/s it has no time to).
5. Protective stop. protective_stop is raised when no reachable cell keeps the stopping
   clearance (m_i + d_st - d_stop ≥ 0 with P_i ≥ 0: d_req with the stop distance d_stop in
   place of the stand-off): the wrist, the hand or the base threatened (no ψ moves
   them), an obstacle on every side of the elbow, a threat too fast for ψ's rate, or no
   feasible arm angle at all (then ψ is held: the safe hold). threatened_link names the
   link of the least margin at the target (at ψ_c for the safe hold). The caller pauses the
   task (time scaling) while it is raised; ψ keeps steering to the target meanwhile. Pause or
   go on: a paused task holds the wrist and the hand where what comes at them arrives (a box
   coming at 1 m/s to where the wrist was on its line hit it there). Where the task's own
   course (poses_ahead: its desired poses over go_on_horizon_s at full speed, GO_ON_STEP_S
   apart) keeps every link, the arm at ψ_c, at least go_on_gain_m clearer of the points moved
   on at their velocity than pausing would, the stop is not raised and the task goes on
   (going_on), as the oracle's arm keeps its schedule. Step 6's brake always stops it.
6. At rest before contact (rest_before_contact). Where a point gains on a link ψ moves
   (the upper arm, the elbow, the forearm) faster than ψ's escape opens the gap, g = v_app -
   ψ̇_max·max(∂c/∂ψ toward either neighbouring cell) > 0, and would reach d_min before the next
   plan can act, 0 < (c - d_min) ≤ g·(latency + ψ̇_max/a), the escape has lost: ψ brakes to rest
   (brake) and the task stops, so the obstacle meets an arm at rest (ISO 10218's
   speed-and-separation monitoring: stopped before contact) rather than one still moving. The
   last frame's escape would have gained ψ̇·latency, a centimetre; a point that stops gaining
   releases the brake at the next frame. A slow hand is outrun, never waited for (braking
   on the conservative clearance alone froze the arm before a 0.12 m/s hand it could have
   left behind). A point already within d_min (most are the occluded space behind a hand,
   swept into the arm: Flacco's shadow, which ψ should leave) brakes only when the arm is
   caught: it gains on the link and the target ψ chose leaves the links ψ moves within d_min
   too, so no escape gets them out; braked so, within d_min, ψ stays at rest while that point
   gains (a target that clears for a frame as the hand slows to its hold does not set the arm
   off into it). With ψ_c within d_min, the caught brake, and a brake that only the least
   approach speed set (its point not measured closing that fast), hold only while the
   clearance at ψ_c keeps falling: once it has not fallen by caught_fall_m for caught_hold_s
   (now_s, the plan's time), what overlaps the arm is standing still — a shadow cast over it
   from the start, or a hand at its hold — and the "gain" is the tracker's noise or the speed
   assumed of a still point, so ψ escapes as it would without step 6 until the clearance
   falls again (a box's shadow on the wrist from the first frame held an arm at rest for a
   second, until the box itself came; a still point just outside the forearm's wrist end,
   which ψ cannot take away, held one braked inside a slow box's shadow until the box came).
   A brake set by a measured approach speed holds (released, arms whose measured clearance had
   saturated inside a hand that still came set off into it). Except where no cell of the
   window takes the links ψ moves out of d_min either (and ψ is not braked): then ψ holds where
   it is, and the plan reports ψ_c as its target. Inside a conservative region that every cell
   overlaps, the clearance no longer tells which way the object itself lies (an escape swept an
   upper arm along a hand held 2 cm from it, into it).

Every robot tick (track_step: Python floats, a few µs): ψ follows the target with rate
|ψ̇| ≤ the cell's joint-speed bound (hard: |Δq_j| ≤ v_max_j·T_r between commands, up to
rate_fraction's margin for the change of ∂q/∂ψ within a cell and of the pose between
frames), and |ψ̈| ≤ a except where the speed bound itself forces a faster slow-down; it
brakes in time to stop on the target (the largest speed from which steps shrinking by a·T_r
end there). A target that a new plan moves in closer than ψ can stop is passed and come back
to at the bound: stopping dead on it is a jerk, which the servos turn into flange error. ψ
stays inside the plan's reachable range, which goes on halfway into interval_margin_rad
where the feasible interval cuts the cells, so a ψ still moving when the pose brings that
cut in brakes there instead of jumping back onto the last cell. With follow_nominal the
tick's own nominal ψ is the target, clamped into the cells' range.

Approximations, stated: the obstacle's velocity is taken constant over the horizon and
measured at each cell's nearest point as if the link were still there; the flange's share of
the joints' speed is measured at ψ_c and counted on every cell (ArmAnglePlanner differences
the last two plans' poses, a plan late: rate_fraction leaves room); cells are δψ apart, so a
clearance between cells is interpolated by neither side (δψ = 1.5° moves an elbow on a 0.3 m
circle 8 mm).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from drake_srs.control.arm_angle import TWO_PI
from drake_srs.control.robot_cycle import nearest_interval
from drake_srs.kinematics import LINK_NAMES, Config, SrsArm, redundancy_circle, solve_ik, solve_ik_batch


LINK_ROLES = {"base": "base", "S1": "shoulder", "S2": "shoulder", "S3": "upper arm", "E1": "elbow",
              "E2": "forearm", "W1": "wrist", "W2": "hand"}
"""What each link (LINK_NAMES) is, as a user names it."""


@dataclass(frozen=True)
class WholeArmParams:
    """Tuning of the whole-arm law (SI units, angles in rad); see the module docstring."""

    d_st: float = 0.15
    """m: the stand-off every link keeps from every obstacle point beyond the speed term."""
    contact_margin_m: float = 0.0
    """m: d_min, the least clearance ψ may pass through on its way to a target."""
    stopping_time_s: float = 0.1
    """s: T_stop, the time the protective stop takes to bring the arm to rest."""
    stop_distance_m: float = 0.05
    """m: d_stop, the clearance (beyond the speed term) below which, at every reachable ψ, the
    task stops: between it and d_st ψ steers but the task goes on (a table 10 cm under the
    hand is no reason to stop)."""
    min_approach_speed_m_s: float = 0.3
    """m/s: the least approach speed assumed of any obstacle point (0: the estimate alone). A
    hand at rest can set off faster than the tracker sees it move (its estimate lags a few
    frames), so every point counts as coming at this speed at least (static structure only
    where the protective stop is decided): more room kept, more protective stops."""
    comfort_margin_m: float = 0.02
    """m: h, the margin beyond d_req from which a cell counts as comfortably clear: among those
    the nearest to the nominal ψ is chosen, below it the safest."""
    hysteresis_m: float = 0.01
    """m: the last target is kept while its value is within this of the best."""
    hysteresis_rad: float = math.radians(3.0)
    """rad: ...and while it is at most this much farther from the nominal ψ than the best."""
    futile_margin_m: float = 0.004
    """m: a link no ψ would give more than this much more margin counts as comfortable
    wherever it is that close to its best: ψ cannot help it, so it does not steer ψ (it may
    still stop the task)."""
    escape_hysteresis_m: float = 0.05
    """m: while no cell is comfortable, ψ keeps going the way the last target lay while the
    best cell that way is within this of the best of all (turning back mid-escape throws away
    the clearance gained)."""
    grid_step_rad: float = math.radians(1.5)
    """rad: δψ, the spacing of the arm-angle grid."""
    window_rad: float = math.pi / 2
    """rad: the grid reaches this far either side of the current ψ."""
    rate_fraction: float = 0.9
    """The share of each joint's speed limit ψ's motion may use."""
    max_rate_rad_s: float = 2.0
    """rad/s: a cap on ψ's rate where the joints would allow more (the elbow near full stretch)."""
    max_acceleration_rad_s2: float = 40.0
    """rad/s²: a, the largest change of ψ's rate (full rate of 1 rad/s in 25 ms)."""
    interval_margin_rad: float = 0.02
    """rad: how far inside the ends of the feasible interval the cells are kept."""
    memory_s: float = 0.5
    """s: how long the nearest ball seen near each link stays after the frames stop showing it
    (control.obstacle_memory; 0: no memory)."""
    anticipated_speed_m_s: float = 2.0
    """m/s: the speed a seen point that may move (ObstaclePoints.movable) may set off at (ISO
    13855's hand speed within 0.5 m of a hazard; 1.6 m/s beyond), counted where comfortable
    cells are compared and nowhere else: among them ψ takes the cell that keeps the most
    margin, were every such point to come at least this fast, so a still hand already has the
    arm turned away when it sets off (0, or no more than the least approach speed: the
    comfortable cell nearest the nominal ψ). It never stops the task."""
    escape_reserve_s: float = 0.3
    """s: T_esc, added to the horizon where cells are compared (comfort and escape), not where the
    protective stop is decided: a comfortable cell leaves ψ T_esc to take the link out of the
    way should the obstacle keep coming (at ψ's 0.5 rad/s the elbow moves about a link's radius
    in 0.3 s), so ψ sets off before a fast obstacle is near rather than once it is."""
    rest_before_contact: bool = True
    """Brake ψ to rest and stop the task where a closing point would reach the arm before the
    next plan can act (the module docstring's step 6)."""
    caught_fall_m: float = 0.01
    """m: how much the clearance at ψ_c must fall, within caught_hold_s, for step 6 to keep
    braking an arm already within d_min (the cube-world's points move in steps of a sub-cube)."""
    caught_hold_s: float = 0.2
    """s: ...and that time (a point coming at 0.1 m/s closes 2 cm in it)."""
    go_on_horizon_s: float = 0.5
    """s: how far ahead the task's own course is looked at where the protective stop would
    pause it (step 5: it goes on instead where that takes the arm away from what comes; 0:
    it always pauses)."""
    go_on_gain_m: float = 0.02
    """m: ...how much more clearance going on must keep than pausing."""

    def __post_init__(self):
        for name in ("d_st", "grid_step_rad", "window_rad", "rate_fraction", "max_rate_rad_s",
                     "max_acceleration_rad_s2"):
            if not getattr(self, name) > 0:
                raise ValueError(f"WholeArmParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("contact_margin_m", "stopping_time_s", "stop_distance_m", "min_approach_speed_m_s",
                     "comfort_margin_m", "hysteresis_m", "hysteresis_rad", "futile_margin_m", "escape_hysteresis_m",
                     "interval_margin_rad", "memory_s", "anticipated_speed_m_s", "escape_reserve_s", "caught_fall_m",
                     "caught_hold_s", "go_on_horizon_s", "go_on_gain_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"WholeArmParams.{name} must be >= 0, got {getattr(self, name)}")
        if self.rate_fraction > 1.0:
            raise ValueError(f"WholeArmParams.rate_fraction must be <= 1, got {self.rate_fraction}")
        if not self.contact_margin_m <= self.stop_distance_m <= self.d_st:
            raise ValueError("WholeArmParams needs contact_margin_m <= stop_distance_m <= d_st, got "
                             f"{self.contact_margin_m}, {self.stop_distance_m}, {self.d_st}")


class ObstaclePoints(NamedTuple):
    """Obstacle points in W: centres p_W (M, 3), radii (M,) (m; 0 for a bare point),
    velocities v_W (M, 3) (m/s; 0 where unknown) and whether each may set off (M,) bool (a
    tracked obstacle's, or unknown; False: static structure, a table or a wall, of which no
    anticipated speed is assumed). M may be 0."""

    p_W: np.ndarray
    radius: np.ndarray
    v_W: np.ndarray
    movable: np.ndarray

    @classmethod
    def of(cls, p_W, radius=None, v_W=None, movable=None) -> "ObstaclePoints":
        """Points (M, 3) (or one (3,)), with radii (scalar or (M,)), velocities ((3,) or
        (M, 3)) and movable flags (scalar or (M,)) broadcast to them; missing radii and
        velocities are 0, missing flags True. NaN rows (no point) are dropped."""
        p = np.asarray(p_W, dtype=float).reshape(-1, 3)
        r = np.broadcast_to(np.asarray(0.0 if radius is None else radius, dtype=float), p.shape[:1])
        v = np.broadcast_to(np.asarray(0.0 if v_W is None else v_W, dtype=float), p.shape)
        m = np.broadcast_to(np.asarray(True if movable is None else movable, dtype=bool), p.shape[:1])
        keep = np.isfinite(p).all(axis=1) & np.isfinite(r)
        v = np.where(np.isfinite(v), v, 0.0)
        return cls(p[keep], np.array(r[keep]), np.array(v[keep]), np.array(m[keep]))

    @classmethod
    def none(cls) -> "ObstaclePoints":
        return cls(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), np.zeros(0, dtype=bool))


class WholeArmPlan(NamedTuple):
    """One camera frame's plan, what track_step follows until the next.

    psi_target_rad: the target, unwrapped near psi_frame_rad (the ψ the plan was made at).
    follow_nominal: the target is the nominal ψ (everything clear there): the tick follows its
    own nominal input. protective_stop: no reachable ψ keeps the required clearance.
    threatened_link: the LINK_NAMES entry of the least margin at the target ("" where every
    margin is ≥ 0). margin_current_m, margin_target_m: min over links and points of c - d_req
    at ψ_frame and at the target (inf with no obstacle); clearance_current_m,
    clearance_target_m: the least link clearance there. link_margin_m (K,): per capsule
    (arm.capsules order), at the target. The rate table: cell i0 + j is at (i0 + j)·δψ and
    allows |ψ̇| ≤ cell_rate_rad_s[j] (a list of floats for the tick); range_lo_rad,
    range_hi_rad: the range the tick keeps ψ in (unwrapped, as the target): the reachable
    cells', reaching halfway into interval_margin_rad where the feasible interval cuts them,
    and ψ_frame. brake: a point would reach
    the arm before the next plan: ψ comes to rest (protective_stop is raised with it).
    caught_low_m, caught_low_at_s: while the clearance at ψ_frame is within d_min, its lowest
    value (stepping by caught_fall_m) and the plan time it was reached (step 6's hold).
    going_on: the protective stop would have paused the task, and the task goes on instead
    (its own course takes the arm away from what comes: step 5)."""

    psi_frame_rad: float
    psi_target_rad: float
    follow_nominal: bool
    protective_stop: bool
    threatened_link: str
    margin_current_m: float
    margin_target_m: float
    clearance_current_m: float
    clearance_target_m: float
    link_margin_m: np.ndarray
    grid_step_rad: float
    i0: int
    cell_rate_rad_s: list
    range_lo_rad: float
    range_hi_rad: float
    brake: bool = False
    caught_low_m: float = math.inf
    caught_low_at_s: float = 0.0
    going_on: bool = False

    @property
    def threatened_role(self) -> str:
        """threatened_link as a user names it (upper arm, elbow, forearm, wrist, hand, ...)."""
        return LINK_ROLES.get(self.threatened_link, "")


class TrackState(NamedTuple):
    """What the tick carries: the commanded ψ (rad) and its rate (rad/s)."""

    psi_rad: float
    rate_rad_s: float = 0.0


class TrackResult(NamedTuple):
    """The tick's next state, the commanded ψ (rad, in [-π, π]) and the plan's protective_stop."""

    state: TrackState
    psi_command_rad: float
    protective_stop: bool


def _wrap(angle: float) -> float:
    return math.remainder(angle, TWO_PI)


def hold_plan(arm: SrsArm, psi: float, protective_stop: bool = True) -> WholeArmPlan:
    """A plan that holds ψ where it is (no rate table): the safe hold, which asks for the
    protective stop; without it, the plan before the first frame."""
    return WholeArmPlan(psi, psi, False, protective_stop, "", -math.inf, -math.inf, math.nan, math.nan,
                        np.full(len(arm.capsules), -math.inf), 1.0, 0, [], psi, psi)


class _Layout(NamedTuple):
    """Per capsule (arm.capsules order): which centre it starts from (0 the base origin, 1 the
    shoulder, 2 the elbow, 3 the wrist), which axis it lies along (0 W's z, 1 S→E, 2 E→W, 3
    the flange's z), its ends' offsets along it, its radius, and whether ψ moves it."""

    origin: np.ndarray
    axis: np.ndarray
    s_a: np.ndarray
    s_b: np.ndarray
    radius: np.ndarray
    moving: np.ndarray


def _capsule_layout(arm: SrsArm) -> _Layout:
    """The joints alternate z, y, z, ...: S3 does not turn S2's z, E2 not E1's, W2 not W1's, so
    each link's z is one of _Layout's axes. Raises ValueError for a capsule off its link's z."""
    origin, axis, s_a, s_b, radius = [], [], [], [], []
    for capsule in arm.capsules:
        if capsule.link > 0 and any(abs(v) > 1e-12 for v in (*capsule.p_a[:2], *capsule.p_b[:2])):
            raise ValueError(f"the whole-arm law places capsules along their link's z axis; link "
                             f"{LINK_NAMES[capsule.link]} has one off it")
        k = capsule.link
        origin.append(0 if k == 0 else 1 if k <= 3 else 2 if k <= 5 else 3)
        axis.append(0 if k <= 1 else 1 if k <= 3 else 2 if k <= 5 else 3)
        s_a.append(capsule.p_a[2])
        s_b.append(capsule.p_b[2])
        radius.append(capsule.radius)
    origin, axis, s_a, s_b = np.array(origin), np.array(axis), np.array(s_a), np.array(s_b)
    moving = (origin == 2) | (((axis == 1) | (axis == 2)) & ((s_a != 0.0) | (s_b != 0.0)))
    return _Layout(origin, axis, s_a, s_b, np.array(radius), moving)


_LAYOUTS: dict = {}


def _layout(arm: SrsArm) -> _Layout:
    if arm not in _LAYOUTS:
        _LAYOUTS[arm] = _capsule_layout(arm)
    return _LAYOUTS[arm]


class _EndTerms(NamedTuple):
    """One end of every capsule (arm.capsules order) as α·E + const + w·W + f·z: the elbow
    centre E, the wrist centre W and the flange's z axis."""

    alpha: np.ndarray
    const: np.ndarray
    wrist: np.ndarray
    flange: np.ndarray


_END_TERMS: dict = {}


def _end_terms(arm: SrsArm) -> tuple[_EndTerms, _EndTerms]:
    """The capsules' ends p_a and p_b as _EndTerms. An end s along S→E is (1 - s/d_se)·S +
    (s/d_se)·E, one s along E→W (1 - s/d_ew)·E + (s/d_ew)·W, one s along the flange's axis W +
    s·z; the base links' ends are fixed."""
    if arm not in _END_TERMS:
        layout = _layout(arm)
        origin, axis = layout.origin, layout.axis
        p_S = np.array([0.0, 0.0, arm.d_bs])
        e_z = np.array([0.0, 0.0, 1.0])
        ends = []
        for s in (layout.s_a, layout.s_b):
            alpha = np.where(axis == 1, s / arm.d_se, np.where(axis == 2, 1.0 - s / arm.d_ew, 0.0))
            const = np.where((origin == 0)[:, None], s[:, None] * e_z,
                    np.where((axis == 0)[:, None], p_S + s[:, None] * e_z,
                    np.where((axis == 1)[:, None], (1.0 - s / arm.d_se)[:, None] * p_S, 0.0)))
            wrist = np.where(axis == 2, s / arm.d_ew, np.where(axis == 3, 1.0, 0.0))
            ends.append(_EndTerms(alpha, const, wrist, np.where(axis == 3, s, 0.0)))
        _END_TERMS[arm] = tuple(ends)
    return _END_TERMS[arm]


def _affine_ends(arm: SrsArm, p_wrist, z_flange, which=None):
    """Each capsule end is affine in the elbow centre E: α·E + β, α a scalar per end (fixed by
    the arm), β fixed by the pose (the shoulder, the wrist centre W and the flange's z), for
    one pose (p_wrist, z_flange (3,): β (K, 3)) or several ((T, 3): β (T, K, 3)). Returns α_a,
    β_a, α_b, β_b and the radii (K,) (_end_terms)."""
    select = slice(None) if which is None else which
    p_wrist = np.asarray(p_wrist, dtype=float)[..., None, :]
    z_flange = np.asarray(z_flange, dtype=float)[..., None, :]
    out = []
    for end in _end_terms(arm):
        out += [end.alpha[select], end.const[select] + end.wrist[select, None] * p_wrist
                + end.flange[select, None] * z_flange]
    return (*out, _layout(arm).radius[select])


def capsule_ends(arm: SrsArm, p_elbow, p_wrist, z_flange, which=None):
    """The ends p_a, p_b (N, K, 3) of the arm's capsules (arm.capsules order, or the capsules
    `which` selects) for elbow centres p_elbow (N, 3) and the pose's wrist centre and flange z
    axis (3,), and their radii (K,)."""
    alpha_a, beta_a, alpha_b, beta_b, radii = _affine_ends(arm, p_wrist, z_flange, which)
    p_elbow = np.asarray(p_elbow, dtype=float).reshape(-1, 1, 3)
    return alpha_a[:, None] * p_elbow + beta_a, alpha_b[:, None] * p_elbow + beta_b, radii


def capsule_clearance(p_a, p_b, radii, obstacles: ObstaclePoints):
    """Clearance (N, K, M) of capsules (ends (N, K, 3), radii (K,)) to obstacle points, and the
    approach speed (N, K, M) of each point towards its nearest capsule point (≥ 0; None where
    every velocity is 0). Expanded into dot products (|p - a - t·d|² = |p - a|² - 2t(p - a)·d
    + t²|d|²), so the work is a few matrix products of the points with the segments."""
    N, K = p_a.shape[:2]
    a = p_a.reshape(-1, 3)
    d = p_b.reshape(-1, 3) - a
    p = obstacles.p_W
    pa = p @ a.T - np.einsum("ij,ij->i", a, a)  # (M, NK): p·a - |a|²
    pd = p @ d.T - np.einsum("ij,ij->i", a, d)  # (p - a)·d
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    t = np.clip(pd / dd, 0.0, 1.0)
    squared = np.einsum("ij,ij->i", p, p)[:, None] - pa - pa - np.einsum("ij,ij->i", a, a) + t * (t * dd - 2.0 * pd)
    dist = np.sqrt(np.maximum(squared, 0.0))
    clearance = (dist.T.reshape(N, K, -1) - radii[:, None]) - obstacles.radius
    v = obstacles.v_W
    if not np.any(v):
        return clearance, None
    # v·(p - a - t·d), the point's speed along the offset from its nearest capsule point.
    along = np.einsum("ij,ij->i", v, p)[:, None] - v @ a.T - t * (v @ d.T)
    closing = (-along / np.maximum(dist, 1e-12)).T.reshape(N, K, -1)
    return clearance, np.maximum(closing, 0.0, out=closing)


def _outrun(clearance, speed, measured, psi, psi_c: float, c: int, rate: float, brake_s: float,
            d_min: float) -> tuple[bool, bool, bool]:
    """Whether a point closing on a link ψ moves (clearance, speed (n + 1, k, M): the cells,
    then ψ_c) gains on it faster than ψ's escape can open the gap (at rate, towards the better
    of the cells c ± 1) and would reach d_min within brake_s from beyond it; the same at its
    measured approach speed (measured, like speed, or None: none known); and whether one
    already within d_min gains on it so: the law's step 6."""
    now = clearance[-1]
    opening = np.zeros_like(now)
    for j in (c - 1, c + 1):
        if 0 <= j < len(psi) and psi[j] != psi_c:
            opening = np.maximum(opening, (clearance[j] - now) * (rate / abs(psi[j] - psi_c)))
    beyond = now > d_min

    def lost(gaining):
        return bool(np.any((gaining > 0.0) & beyond & (now - d_min <= gaining * brake_s)))

    gaining = speed[-1] - opening
    return (lost(gaining), measured is not None and lost(measured[-1] - opening),
            bool(np.any((gaining > 0.0) & ~beyond)))


def _cumulative_from(values: np.ndarray, c: int) -> np.ndarray:
    """For each cell, the minimum of `values` over the cells from c's neighbour up to it (inf
    at c): the bottleneck of the path from cell c."""
    out = np.empty_like(values)
    out[c] = math.inf
    out[c + 1:] = np.minimum.accumulate(values[c + 1:])
    out[:c] = np.minimum.accumulate(values[:c][::-1])[::-1]
    return out


def _pose_key(X_WE: np.ndarray) -> bytes:
    return np.ascontiguousarray(X_WE, dtype=float).tobytes()


def _edge_rates(q, ok, step: float, budget: np.ndarray, max_rate: float) -> np.ndarray:
    """ψ's rate bound on each edge between neighbouring cells (q (n, 7), ok (n,), step apart):
    min_j budget_j·step/|Δq_j| (a joint a whole turn apart counts as unmoved), at most
    max_rate; 0 on an edge with a refused cell. budget (7,): the joint speed ψ may use."""
    dq = np.abs(np.remainder(np.diff(q, axis=0) + math.pi, TWO_PI) - math.pi)  # (n - 1, 7)
    with np.errstate(divide="ignore", invalid="ignore"):
        edge = np.minimum(step * np.min(np.where(dq > 0.0, budget / dq, np.inf), axis=1), max_rate)
    return np.where(ok[1:] & ok[:-1], edge, 0.0)


def speed_budget(arm: SrsArm, rate_fraction: float, task_joint_rates=None) -> np.ndarray:
    """The joint speed (7,) rad/s left to ψ: rate_fraction of each joint's limit less what the
    task itself moves it at (task_joint_rates, at a fixed ψ; None: the flange at rest), never
    below 0 (a joint the task alone drives to its share leaves ψ nothing on cells that move it)."""
    budget = rate_fraction * np.asarray(arm.v_max, dtype=float)
    if task_joint_rates is not None:
        task = np.abs(np.asarray(task_joint_rates, dtype=float))
        budget = np.maximum(budget - np.where(np.isfinite(task), task, 0.0), 0.0)
    return budget


def task_joint_rates(arm: SrsArm, config, X_WE_before, X_WE_now, psi: float, dt: float):
    """How fast the flange's own motion moves each joint (7,) rad/s at arm angle ψ: the IK of
    the pose dt seconds ago and now, differenced (a joint a whole turn apart counts as
    unmoved); None when dt ≤ 0 or ψ is out of reach at either pose."""
    if not dt > 0.0:
        return None
    q_before = solve_ik(arm, X_WE_before, psi, config)  # one pose, one ψ: on Python floats
    q_now = solve_ik(arm, X_WE_now, psi, config)
    if q_before is None or q_now is None:
        return None
    return (np.remainder(q_now - q_before + math.pi, TWO_PI) - math.pi) / dt


@functools.lru_cache(maxsize=16)
def _grid_kinematics(arm: SrsArm, pose: bytes, config: Config, g_lo: int, g_hi: int, step: float,
                     budget: tuple, max_rate: float):
    """The cells g_lo..g_hi (ψ = i·step) of one pose: whether solve_ik_batch solves each, and
    the rate bound of each edge between neighbours (_edge_rates). Remembered: a held pose
    (the flange at rest while an obstacle comes) asks for the same cells frame after frame."""
    X_WE = np.frombuffer(pose, dtype=float).reshape(4, 4)
    q, ok = solve_ik_batch(arm, X_WE, np.arange(g_lo, g_hi + 1) * step, config)
    edge = _edge_rates(q, ok, step, np.array(budget), max_rate)
    ok.flags.writeable = False
    edge.flags.writeable = False
    return ok, edge


GO_ON_STEP_S = 0.02
"""s: how far apart in time step 5 looks at the task's course: a point and a link closing at
2 m/s meet within 4 cm of one of its samples, less than a link's or a ball's diameter, so no
crossing slips between them."""


def go_on_offsets(params: WholeArmParams) -> tuple[float, ...]:
    """The task times ahead (s) whose poses step 5 weighs against pausing, GO_ON_STEP_S apart up
    to go_on_horizon_s (none: it always pauses): what the caller's poses_ahead must hold."""
    steps = math.floor(params.go_on_horizon_s / GO_ON_STEP_S + 1e-9)
    return tuple(GO_ON_STEP_S * k for k in range(1, steps + 1))


def _course_clearance(arm: SrsArm, config, poses, psi: float, obstacles: ObstaclePoints, latency_s: float) -> float:
    """The least clearance of any link, the arm at ψ, over poses ((offset_s, X_WE) pairs) to
    the points moved on at their velocity to the frame's age plus offset_s (-inf where a pose
    puts ψ's elbow out of reach)."""
    offsets = np.array([offset_s for offset_s, _ in poses], dtype=float)
    X_WE = np.array([np.asarray(pose, dtype=float) for _, pose in poses])  # (T, 4, 4)
    elbows = {}
    for pose in X_WE:  # a paused course is one pose
        key = pose.tobytes()
        if key not in elbows:
            circle = redundancy_circle(arm, pose, psi, config)
            if circle is None:
                return -math.inf
            elbows[key] = circle.p_elbow
    p_elbow = np.array([elbows[pose.tobytes()] for pose in X_WE])[:, None, :]  # (T, 1, 3)
    z_flange = X_WE[:, :3, 2]
    alpha_a, beta_a, alpha_b, beta_b, radii = _affine_ends(arm, X_WE[:, :3, 3] - arm.d_wf * z_flange, z_flange)
    p_a = alpha_a[:, None] * p_elbow + beta_a  # (T, K, 3)
    axis = (alpha_b[:, None] * p_elbow + beta_b - p_a)[:, :, None, :]  # (T, K, 1, 3)
    points = obstacles.p_W[None] + (latency_s + offsets)[:, None, None] * obstacles.v_W[None]  # (T, M, 3)
    offset = points[:, None] - p_a[:, :, None, :]  # (T, K, M, 3)
    t = np.clip(np.sum(offset * axis, axis=-1) / np.maximum(np.sum(axis * axis, axis=-1), 1e-300), 0.0, 1.0)
    distance = np.linalg.norm(offset - t[..., None] * axis, axis=-1)
    return float(np.min(distance - radii[None, :, None] - obstacles.radius[None, None, :]))


def plan_arm_angle(
    arm: SrsArm, config, X_WE, psi_current: float, psi_nominal: float, intervals, obstacles: ObstaclePoints,
    latency_s: float, params: WholeArmParams = WholeArmParams(), previous: WholeArmPlan | None = None,
    task_rates=None, now_s: float = 0.0, poses_ahead=(),
) -> WholeArmPlan:
    """One camera frame's plan (see the module docstring): the target ψ, the protective-stop
    flag, the threatened link and the rate table track_step follows.

    X_WE (4, 4): the desired flange pose; psi_current: where the arm is (the last command);
    intervals: feasible_arm_angles(arm, X_WE, config); obstacles: the seen points;
    latency_s: how old the frame is plus how long until the next can take effect (s);
    previous: the last frame's plan (its target is kept with hysteresis); task_rates (7,): how
    fast the flange's own motion moves each joint (task_joint_rates; None: at rest), taken
    from ψ's share of the joints' speed limits (speed_budget); now_s: the plan's time (s), for
    step 6's hold; poses_ahead: (offset_s, X_WE) pairs, the task's desired poses offset_s
    later at full speed (at go_on_offsets(params); none: the protective stop always pauses)."""
    X_WE = np.asarray(X_WE, dtype=float)
    psi_c = _wrap(float(psi_current))
    interval, distance = nearest_interval(intervals, psi_c)
    if interval is None or distance > 0.0:
        return hold_plan(arm, psi_c)
    circle = redundancy_circle(arm, X_WE, psi_c, config)
    if circle is None:
        return hold_plan(arm, psi_c)
    step = params.grid_step_rad
    lo = interval[0] + TWO_PI * math.floor((psi_c - interval[0]) / TWO_PI)  # psi_c in [lo, lo + 2π)
    hi = lo + (interval[1] - interval[0])
    whole_circle = interval[1] - interval[0] >= TWO_PI - 1e-12
    if whole_circle:  # half a turn either way
        i_c = round(psi_c / step)
        half = math.ceil(math.pi / step)
        g_lo, g_hi = i_c - half, i_c + half
    else:
        g_lo = math.ceil((lo + params.interval_margin_rad) / step - 1e-9)
        g_hi = math.floor((hi - params.interval_margin_rad) / step + 1e-9)
    if g_hi < g_lo:  # an interval narrower than a cell: hold where the arm is
        return hold_plan(arm, psi_c)
    budget = speed_budget(arm, params.rate_fraction, task_rates)
    ok, edge = _grid_kinematics(arm, _pose_key(X_WE), Config(*config), g_lo, g_hi, step, tuple(budget.tolist()),
                                params.max_rate_rad_s)
    # The window about ψ_c, cut at the first cell either side that the IK refuses.
    w_lo = max(g_lo, math.ceil((psi_c - params.window_rad) / step - 1e-9)) - g_lo
    w_hi = min(g_hi, math.floor((psi_c + params.window_rad) / step + 1e-9)) - g_lo
    c = min(max(round(psi_c / step) - g_lo, w_lo), w_hi)
    if w_hi < w_lo or not ok[c]:
        return hold_plan(arm, psi_c)
    bad = np.flatnonzero(~ok[w_lo:w_hi + 1]) + w_lo
    first = int(bad[bad < c].max()) + 1 if np.any(bad < c) else w_lo
    last = int(bad[bad > c].min()) - 1 if np.any(bad > c) else w_hi
    i_lo = g_lo + first
    psi = np.arange(i_lo, g_lo + last + 1) * step
    edge = edge[first:last]
    c -= first
    n = len(psi)

    # The joint-speed bound per cell (the smaller of its edges'), the time to reach each cell.
    cell_rate = np.full(n, params.max_rate_rad_s)
    if n > 1:
        cell_rate[:-1] = edge
        cell_rate[1:] = np.minimum(cell_rate[1:], edge)
    else:  # one cell: the bound at ψ_c from a step of δψ/4 each way
        q2, ok2 = solve_ik_batch(arm, X_WE, psi_c + np.array([-0.25, 0.25]) * step, config)
        cell_rate[:] = _edge_rates(q2, ok2, 0.5 * step, budget, params.max_rate_rad_s)[0]
    edge_time = step / np.maximum(edge, 1e-12)
    t_reach = np.zeros(n)
    t_reach[c + 1:] = np.cumsum(edge_time[c:])
    t_reach[:c] = np.cumsum(edge_time[:c][::-1])[::-1]
    t_reach += np.where(np.arange(n) == c, 0.0, cell_rate[c] / params.max_acceleration_rad_s2)

    # The elbow on the redundancy circle at every cell, and at ψ_c itself (last row).
    delta = np.append(psi - psi_c, 0.0)
    radial = circle.p_elbow - circle.centre
    p_elbow = circle.centre + np.cos(delta)[:, None] * radial + np.sin(delta)[:, None] * circle.tangent
    z_flange = X_WE[:3, 2]
    p_wrist = X_WE[:3, 3] - arm.d_wf * z_flange
    K = len(arm.capsules)
    t_all = np.append(t_reach, 0.0)
    link_margin = np.full((n + 1, K), math.inf)
    link_now = np.full((n + 1, K), math.inf)  # each link's margin were the arm there now (t_i = 0)
    link_comfort = np.full((n + 1, K), math.inf)  # link_margin less the escape reserve
    link_anticipated = np.full((n + 1, K), math.inf)  # link_now, what may move at anticipated_speed_m_s at least
    link_clearance = np.full((n + 1, K), math.inf)
    passing = np.full(n + 1, math.inf)
    brake_s = latency_s + cell_rate[c] / params.max_acceleration_rad_s2  # until a next plan could stop ψ
    brake = brake_measured = within = False
    if len(obstacles.p_W):
        # The capsules ψ moves (upper arm, elbow, forearm) at every cell and at ψ_c; the others
        # once (their rows broadcast: their clearance and approach speed do not change with ψ).
        moving = _layout(arm).moving
        alpha_a, beta_a, alpha_b, beta_b, all_radii = _affine_ends(arm, p_wrist, z_flange)
        for moves, which, elbows in ((True, moving, p_elbow), (False, ~moving, p_elbow[-1:])):
            if not which.any():
                continue
            elbows = elbows[:, None, :]
            p_a = alpha_a[which, None] * elbows + beta_a[which]
            p_b = alpha_b[which, None] * elbows + beta_b[which]
            radii = all_radii[which]
            clearance, closing = capsule_clearance(p_a, p_b, radii, obstacles)  # (rows, k, M)
            measured = np.zeros_like(clearance) if closing is None else closing
            movable = obstacles.movable
            # The stop and the threat count every point coming at the least approach speed at
            # least; where cells are compared and passed, static structure stands still and
            # keeps the stop distance, and what may move is anticipated.
            speed = np.maximum(measured, params.min_approach_speed_m_s)
            steering = np.maximum(measured, np.where(movable, params.min_approach_speed_m_s, 0.0))
            anticipated = np.maximum(measured, np.where(movable, params.anticipated_speed_m_s, 0.0))
            beyond = clearance - np.where(movable, params.d_st, params.stop_distance_m)
            horizon = latency_s + (t_all if moves else t_all[-1:])[:, None, None]
            reserve = params.stopping_time_s + params.escape_reserve_s
            stop_horizon = horizon + params.stopping_time_s
            link_margin[:, which] = np.min(clearance - params.d_st - speed * stop_horizon, axis=2)
            link_comfort[:, which] = np.min(beyond - steering * (horizon + reserve), axis=2)
            link_now[:, which] = np.min(beyond - steering * (latency_s + reserve), axis=2)
            link_anticipated[:, which] = np.min(beyond - anticipated * (latency_s + reserve), axis=2)
            passing = np.minimum(passing, np.min(clearance - params.contact_margin_m - steering * horizon, axis=(1, 2)))
            least = clearance.min(axis=2)
            if moves and params.rest_before_contact:
                brake, brake_measured, within = _outrun(clearance, steering, closing, psi, psi_c, c, cell_rate[c],
                                                        brake_s, params.contact_margin_m)
            link_clearance[:, which] = least
    margin = link_margin.min(axis=1)
    cell_margin, cell_passing = margin[:n], passing[:n]
    path = _cumulative_from(cell_passing, c)
    passable = min(0.0, float(passing[n]))  # already closer than d_min: no worse than now
    reachable = path >= passable

    h = params.comfort_margin_m
    moved = _layout(arm).moving
    # Each link ψ moves is comfortable at a cell when it keeps h there, the travel time counted,
    # or when no cell would give it more than futile_margin_m more as if the arm were there now
    # (a ball at the wrist end of the forearm is as near at every ψ: it may stop the task, it
    # does not steer ψ).
    now = link_now[:n][:, moved]
    best_now = now.max(axis=0)
    comfortable = reachable & np.all((link_comfort[:n][:, moved] >= h) | (now >= best_now - params.futile_margin_m),
                                     axis=1)
    margin_now = now.min(axis=1) if moved.any() else np.full(n, math.inf)
    # Among comfortable cells, the anticipated shortfall: how far the links ψ moves fall short of
    # h were what may move to set off at the anticipated speed (0: none; a link no cell helps
    # beyond futile_margin_m does not count, as above).
    ahead = link_anticipated[:n][:, moved]
    shortfall = np.min(ahead - np.minimum(h, ahead.max(axis=0) - params.futile_margin_m), axis=1, initial=math.inf)
    anticipation = np.minimum(shortfall, 0.0)
    value = np.where(comfortable, h, np.minimum(margin_now, h - 1e-6))
    from_nominal = np.abs(np.remainder(psi - psi_nominal + math.pi, TWO_PI) - math.pi)
    from_current = np.abs(psi - psi_c)
    # Within d_min at ψ_c, the clearance there tracked: once it has stood still for
    # caught_hold_s, what overlaps the arm is not closing in, and no point brakes ψ at the least
    # approach speed assumed alone (step 6).
    clearance_now = float(link_clearance[n].min())
    low, low_at = math.inf, now_s
    if clearance_now <= params.contact_margin_m:
        if previous is not None:
            low, low_at = previous.caught_low_m, previous.caught_low_at_s
        if clearance_now < low - params.caught_fall_m:
            low, low_at = clearance_now, now_s
    falling = now_s - low_at < params.caught_hold_s
    brake = brake_measured or (brake and falling)
    protective_stop = brake or not bool(np.any(reachable & (cell_margin + (params.d_st - params.stop_distance_m) >= 0.0)))
    escaping = not comfortable.any()
    if escaping:  # the cell of most margin, passing no closer than d_min (or than now) on the way
        score = np.minimum(margin_now, path - passable)
    else:
        score = np.where(reachable, value, -math.inf)
    best_value = score.max()
    candidates = np.flatnonzero(score >= best_value - 1e-12)
    if not escaping:  # the comfortable cells: those of the least anticipated shortfall
        ahead_best = anticipation[candidates].max()
        candidates = candidates[anticipation[candidates] >= ahead_best - params.futile_margin_m]
    best = candidates[np.lexsort((from_current[candidates], from_nominal[candidates]))[0]]
    if previous is not None and previous.grid_step_rad == step and not escaping:
        j = round(_wrap(previous.psi_target_rad - psi_c) / step + psi_c / step) - i_lo
        if 0 <= j < n and score[j] >= score[best] - params.hysteresis_m and \
                anticipation[j] >= anticipation[best] - params.hysteresis_m and \
                from_nominal[j] <= from_nominal[best] + params.hysteresis_rad and reachable[j] == reachable[best]:
            best = j
    elif previous is not None and escaping and not previous.follow_nominal:
        # Escaping: keep going the way the last target lay, unless the other way is clearly better.
        side = np.sign(_wrap(previous.psi_target_rad - psi_c))
        same = np.flatnonzero((psi - psi_c) * side > 0.0) if side != 0.0 else np.zeros(0, dtype=int)
        if len(same):
            k = same[np.lexsort((from_current[same], from_nominal[same], -score[same]))[0]]
            if score[k] >= score[best] - params.escape_hysteresis_m:
                best = k
    # A point within d_min gaining on a link ψ moves brakes once no reachable cell takes those
    # links out of contact (caught), and keeps the brake it set on while it gains; both while
    # the clearance at ψ_c keeps falling.
    caught = np.min(link_clearance[best][moved], initial=math.inf) <= params.contact_margin_m
    held = previous is not None and previous.brake and previous.clearance_current_m <= params.contact_margin_m
    if within and not brake and (caught or held) and falling:
        brake = protective_stop = True
    # Pause, or go on where the task's own course keeps the arm clearer of what comes (step 5).
    going_on = False
    if protective_stop and not brake and len(poses_ahead) and len(obstacles.p_W):
        paused = [(offset_s, X_WE) for offset_s, _ in poses_ahead]
        going_on = _course_clearance(arm, config, poses_ahead, psi_c, obstacles, latency_s) >= \
            _course_clearance(arm, config, paused, psi_c, obstacles, latency_s) + params.go_on_gain_m
        protective_stop = not going_on
    # Within d_min at ψ_c and at every cell, not braked (nothing closing in, as step 6 judges
    # it): ψ holds (a sweep inside an object's conservative space can be one along it).
    inside = np.min(link_clearance[:, moved], axis=1, initial=math.inf) <= params.contact_margin_m  # (n + 1,)
    if not brake and inside.all():  # ψ_c and every cell of the window within d_min
        best = n  # ψ_c itself, the last row: the target, and what the plan reports of it
    follow_nominal = bool(best < n and value[best] >= h and from_nominal[best] <= 0.5 * step + 1e-12
                          and reachable[best] and not protective_stop)
    target = psi_c + _wrap(psi_nominal - psi_c) if follow_nominal else (psi_c if best == n else float(psi[best]))
    cells_lo, cells_hi = float(min(psi[0], psi_c)), float(max(psi[-1], psi_c))
    if follow_nominal:
        target = min(max(target, cells_lo), cells_hi)
    # The tick's range: the cells', out to halfway into the interval's margin where the interval
    # cuts them (room for ψ to brake when the cut moves in with the pose, not a jump back).
    reserve = 0.5 * params.interval_margin_rad
    lo_range = min(lo + reserve, psi_c) if not whole_circle and first == 0 else cells_lo
    hi_range = max(hi - reserve, psi_c) if not whole_circle and last == g_hi - g_lo else cells_hi
    target_margin = link_margin[best]
    threatened = ""
    if target_margin.min() < 0.0:
        threatened = LINK_NAMES[arm.capsules[int(np.argmin(target_margin))].link]
    return WholeArmPlan(
        psi_c, float(target), follow_nominal, protective_stop, threatened, float(margin[n]), float(margin[best]),
        clearance_now, float(link_clearance[best].min()), target_margin, step, int(i_lo),
        cell_rate.tolist(), lo_range, hi_range, brake, low, low_at, going_on,
    )


def track_step(plan: WholeArmPlan, state: TrackState, dt: float, params: WholeArmParams = WholeArmParams(),
               psi_nominal: float | None = None) -> TrackResult:
    """One robot tick: ψ moved towards the plan's target within its rate table and the
    acceleration bound, inside its reachable range (see the module docstring). state.psi_rad
    is the last command; psi_nominal, the tick's nominal ψ, is the target when the plan
    follows the nominal; where the plan brakes, ψ comes to rest where it is. Holds (rate 0)
    where the plan has no rate table (the safe hold)."""
    rates = plan.cell_rate_rad_s
    psi_frame = plan.psi_frame_rad
    psi = psi_frame + _wrap(state.psi_rad - psi_frame)  # unwrapped, as the plan's target
    if not rates:
        return TrackResult(TrackState(_wrap(psi), 0.0), _wrap(psi), plan.protective_stop)
    lo, hi = plan.range_lo_rad, plan.range_hi_rad
    target = plan.psi_target_rad
    if plan.brake:  # to rest where the arm is, at the acceleration bound
        target = psi
    elif plan.follow_nominal and psi_nominal is not None:
        target = min(max(psi_frame + _wrap(psi_nominal - psi_frame), lo), hi)
    j = int(round(psi / plan.grid_step_rad)) - plan.i0
    w = rates[0 if j < 0 else len(rates) - 1 if j >= len(rates) else j]
    error = target - psi
    dv = params.max_acceleration_rad_s2 * dt
    # The largest speed from which steps shrinking by dv each tick stop within |error|.
    brake = dv * (math.sqrt(0.25 + 2.0 * abs(error) / (dv * dt)) - 0.5) if dv > 0.0 else 0.0
    desired = math.copysign(min(w, brake, abs(error) / dt), error)
    rate = min(max(desired, state.rate_rad_s - dv), state.rate_rad_s + dv)
    rate = min(max(rate, -w), w)  # the joints' speed limit is hard
    new = psi + rate * dt
    # The step reaches the target: land on it, unless that stops ψ far harder than the bound
    # (the target moved in closer than ψ can stop: ψ overshoots and comes back, sparing the
    # servos a jerk; the braking profile's own last step may need up to 2·a·dt).
    if (new - target) * error >= 0.0 and error != 0.0 and abs(error / dt - state.rate_rad_s) <= 2.0 * dv:
        new = target
        rate = error / dt
    if new < lo or new > hi:
        new = min(max(new, lo), hi)
        rate = (new - psi) / dt
    command = _wrap(new)
    return TrackResult(TrackState(command, rate), command, plan.protective_stop)
