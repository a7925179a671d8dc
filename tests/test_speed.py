"""Eqs. 6-8 and 17-18 against hand-worked numbers (NOTES.md)."""

from __future__ import annotations

import math

import pytest

from susano_ai.planner.speed import (
    approach_cap,
    eq6,
    eq6_cap,
    eq17_min_radius,
    eq18_cap,
    ramp,
    turn_radius,
)
from susano_ai.settings import PlannerSettings

S = PlannerSettings()


@pytest.mark.parametrize(
    ("dist", "speed"), [(100, 0.25), (500, 1.22), (1000, 1.88), (2000, 2.80), (2200, 2.96)]
)
def test_eq6_values(dist: float, speed: float) -> None:
    assert eq6(dist) == pytest.approx(speed, abs=0.005)
    assert eq6_cap(dist) == pytest.approx(speed, abs=0.005)


def test_eq6_meets_zero_at_60mm_and_sp_min_below() -> None:
    assert eq6(60.0) == pytest.approx(0.0, abs=0.002)
    assert eq6_cap(60.0) == 0.01
    assert eq6_cap(30.0) == 0.01
    assert eq6_cap(0.0) == 0.01
    assert eq6_cap(61.0) >= 0.01


def test_eq6_braking_curve_is_about_2_4_m_s2() -> None:
    # (SP + 0.26)^2 = 0.0048 D - 0.22: d(SP^2)/dD ~ 0.0048 m/s^2 per mm = 2 * 2.4 m/s^2 per m
    a = ((eq6(2000) + 0.26) ** 2 - (eq6(1000) + 0.26) ** 2) / (2 * 1.0)
    assert a == pytest.approx(2.4, abs=1e-9)


def test_eq17_and_eq18_are_inverse() -> None:
    assert eq17_min_radius(1.0) == pytest.approx(610.0)
    assert eq17_min_radius(2.0) == pytest.approx(1650.0)
    assert eq18_cap(610.0) == pytest.approx(1.000, abs=0.001)
    assert eq18_cap(1650.0) == pytest.approx(2.000, abs=0.001)
    for sp in (0.3, 0.8, 1.5, 2.5, 3.0):
        assert eq18_cap(eq17_min_radius(sp)) == pytest.approx(sp, abs=0.002)


def test_eq18_edges() -> None:
    assert eq18_cap(math.inf) == math.inf
    assert eq18_cap(20.0) == 0.0
    assert eq18_cap(95.0) == pytest.approx(0.0, abs=0.001)


def test_turn_radius_is_the_circumradius() -> None:
    # robot (0, 0), TTP (1000, 1000), target (2000, 0): circle centre (1000, 0), radius 1000
    angle = math.atan2(1000, 1000)
    b = math.hypot(2000 - 1000, 0 - 1000)
    assert turn_radius(angle, b) == pytest.approx(1000.0)
    assert turn_radius(0.0, 500.0) == math.inf


def test_ramp_steps_of_eq8() -> None:
    assert ramp(0.5, 3.0, S) == pytest.approx(0.54)  # +0.04 below the cap
    assert ramp(1.0, 0.5, S) == pytest.approx(0.96)  # -0.04 above it
    assert ramp(0.05, 0.0, S) == pytest.approx(0.01)  # -0.04 while above SP_low
    assert ramp(0.03, 0.0, S) == pytest.approx(0.01)  # -0.02 at or below SP_low = 0.03
    assert ramp(0.02, 0.0, S) == pytest.approx(0.0)
    assert ramp(0.5, 0.52, S) == pytest.approx(0.52)  # stops on the cap, never past it
    assert ramp(0.5, 0.48, S) == pytest.approx(0.48)
    assert ramp(0.7, 0.7, S) == 0.7


def test_ramp_accelerates_at_2_5_m_s2() -> None:
    sp = 1.2
    for _ in range(25):  # 25 ticks of 16 ms = 0.4 s
        sp = ramp(sp, 3.0, S)
    assert sp == pytest.approx(2.2)


def test_approach_cap_replaces_creeping() -> None:
    assert approach_cap(50.0, S) == pytest.approx(0.2)
    assert approach_cap(1000.0, S) == pytest.approx(0.25)
    assert approach_cap(10.0, S) == pytest.approx(0.04)
