"""Speed control of the paper (section 2.2 and 3.1): Eqs. 6-8 and 17-18, plus the settle rule.

Units: distances mm, speeds m/s, one control cycle = one 16 ms tick.

- Eq. 6, on the distance D to the FINAL target (NOTES.md: "Dist_ob" in Eq. 6 is a misprint):
  SP_max = sqrt(0.0048 D - 0.22) - 0.26, zero at D = 60 mm; below 60 mm the paper commands SP_min.
- Eqs. 7-8: SP(k) = SP(k-1) + dSP, +0.04 below the cap, -0.04 above it, -0.02 above it when
  SP(k-1) <= SP_low. A step never crosses the cap (it stops on it), so the speed does not
  chatter +-0.04 around a cap that lies between two steps.
- Eq. 17: R_min = 262.5 SP^2 + 252.5 SP + 95 (mm); Eq. 18 is its inverse.
- Final approach (an addition): below the Eq. 6 curve the cap is ``final_gain * D`` (at most
  ``final_speed``), so the robot settles on the target instead of creeping at 0.01 m/s.
"""

from __future__ import annotations

import math

from ..settings import PlannerSettings


def eq6(dist_mm: float) -> float:
    """Eq. 6 as printed, on the distance to the final target (mm -> m/s); 0 where the root's
    argument is negative."""
    arg = 0.0048 * dist_mm - 0.22
    return math.sqrt(arg) - 0.26 if arg > 0.0 else -0.26


def eq6_cap(dist_mm: float, stop_distance: float = 60.0, sp_min: float = 0.01) -> float:
    """Eq. 6: the speed cap from the distance to the final target (m/s); SP_min at or below
    ``stop_distance``. Never negative."""
    if dist_mm <= stop_distance:
        return sp_min
    arg = 0.0048 * dist_mm - 0.22
    if arg <= 0.0:
        return sp_min
    return max(math.sqrt(arg) - 0.26, sp_min)


def eq17_min_radius(speed: float) -> float:
    """Eq. 17: the measured minimum turning radius (mm) at ``speed`` (m/s)."""
    return 262.5 * speed * speed + 252.5 * speed + 95.0


def eq18_cap(radius_mm: float) -> float:
    """Eq. 18, the inverse of Eq. 17: the highest speed (m/s) that turns on ``radius_mm``.

    ``inf`` for an infinite radius (no turn), 0 below the radius Eq. 17 gives at rest."""
    if radius_mm == math.inf:
        return math.inf
    arg = radius_mm - 34.28
    if arg <= 0.0:
        return 0.0
    return max((-7.8 + math.sqrt(arg)) / 16.2, 0.0)


def turn_radius(angle: float, ttp_to_target: float) -> float:
    """The radius of the circle through robot, TTP and target (mm).

    ``angle`` is the angle at the robot between the DPL and the line to the TTP, and
    ``ttp_to_target`` the side opposite it, so by the law of sines R = b / (2 sin angle). This
    form stays exact when the TTP comes close to the robot. Collinear points give ``inf``."""
    s = abs(math.sin(angle))
    if s < 1e-9:
        return math.inf
    return ttp_to_target / (2.0 * s)


def approach_cap(dist_mm: float, settings: PlannerSettings) -> float:
    """The final-approach cap (m/s): proportional to the distance, at most ``final_speed``."""
    return min(settings.final_gain * dist_mm * 0.001, settings.final_speed)


def ramp(prev: float, cap: float, settings: PlannerSettings) -> float:
    """Eqs. 7-8: one 16 ms step of the commanded speed from ``prev`` toward ``cap``.

    The step is +dsp_up below the cap, -dsp_down above it, -dsp_down_low above it when
    ``prev <= sp_low``; it stops on the cap rather than stepping past it."""
    if prev < cap:
        return min(prev + settings.dsp_up, cap)
    if prev > cap:
        step = settings.dsp_down if prev > settings.sp_low else settings.dsp_down_low
        return max(prev - step, cap)
    return prev
