"""The robot module's camera watchdog and the task clock it pauses, in pure numpy.

- The watchdog: the age of the obstacle report the robot module shows, and whether it is past
  the configured maximum (frame_age, auto_max_frame_age).
- The task clock: the task runs on its own time τ = t - delay, whose rate in [0, 1] eases
  between a target's values along a smoothstep over ramp_s, so the flange's velocity (rate
  times the path's) and acceleration stay continuous when the task pauses or resumes. A
  clock at full rate never changes its delay (0.0 stays 0.0: τ is t exactly). The same clock
  serves whatever pauses the task (the watchdog today, a protective stop next).
"""

from __future__ import annotations

import math
from typing import NamedTuple

SAME_INSTANT_S = 1e-9
"""An age this much past the maximum is still within it (event times are sums of floats)."""


def auto_max_frame_age(camera_period_s: float, camera_latency_s: float) -> float:
    """The watchdog's default maximum frame age: 3·T_c + L. The frame the robot module shows is
    at most 2·T_c + L old on a healthy camera (taken at t_k, shown from t_k + T_c + L until the
    next one shows, T_c later), so a single lost frame does not trip it, two in a row do."""
    return 3.0 * camera_period_s + camera_latency_s


def frame_age(frame_time: float, now: float, first_frame_s: float) -> float:
    """The age (s) at `now` of the frame taken at frame_time; before any frame (NaN), the time
    since the first frame was due to be taken (first_frame_s), so the watchdog of an arm at rest
    waiting for its first frame trips only if that frame is as late as a lost one."""
    return now - (first_frame_s if math.isnan(frame_time) else frame_time)


def tripped(age_s: float, max_frame_age_s: float) -> bool:
    """Whether a frame of age_s is too old."""
    return age_s > max_frame_age_s + SAME_INSTANT_S


class TaskClock(NamedTuple):
    """The task's time: the delay (s) it has fallen behind the simulation's time, and the phase
    of its rate in [0, 1] (rate = smoothstep(phase); 1 at full speed)."""

    delay_s: float = 0.0
    phase: float = 1.0

    @property
    def rate(self) -> float:
        return smoothstep(self.phase)

    def task_time(self, t: float) -> float:
        """The task's time at simulation time t."""
        return t - self.delay_s


def smoothstep(s: float) -> float:
    """3s² - 2s³ on [0, 1]: from 0 to 1 with zero slope at both ends."""
    return s * s * (3.0 - 2.0 * s)


def smoothstep_inverse(rate: float) -> float:
    """The s in [0, 1] with smoothstep(s) = rate, for rate in [0, 1]."""
    return 0.5 - math.sin(math.asin(1.0 - 2.0 * rate) / 3.0)


def task_clock_step(clock: TaskClock, target_rate: float, dt: float, ramp_s: float) -> TaskClock:
    """The clock one tick of dt (s) later: the delay grows by what the rate lacks of 1 over the
    tick, and the phase moves toward the target rate's (in [0, 1], clipped) by at most
    dt / ramp_s, so a full pause or resume takes ramp_s."""
    target = min(1.0, max(0.0, float(target_rate)))
    goal = 1.0 if target == 1.0 else (0.0 if target == 0.0 else smoothstep_inverse(target))
    step = dt / ramp_s
    phase = clock.phase + min(step, max(-step, goal - clock.phase))
    return TaskClock(clock.delay_s + (1.0 - clock.rate) * dt, phase)
