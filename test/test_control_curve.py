"""u_v = f(T) of eq. (16): units, negative thrust, clamping, inverse and the refit to the model."""

import numpy as np
import pytest

from thruster_sim.physics.control_curve import (PAPER_EQ16, ControlCurve, CurveBranch,
                                                curve_error, curve_for, fit_control_curve,
                                                model_voltage_thrust_curve, refit_control_curve)


def test_thrust_unit_is_decanewton():
    # Eq. (16) at its upper end T_a = 600 gives 4.98 V, the 5 V limit of eq. (11): 600 daN = 6000 N.
    assert PAPER_EQ16.voltage_for_thrust(6000.0) == pytest.approx(4.984, abs=1e-9)
    assert PAPER_EQ16.voltage_for_thrust(0.0) == 0.0
    # Each branch as printed: 0 <= T_a <= 50, 50 < T_a <= 130, 130 < T_a <= 600.
    assert PAPER_EQ16.voltage_for_thrust(500.0) == pytest.approx(-0.6e-3 * 2500 + 0.0513 * 50)
    assert PAPER_EQ16.voltage_for_thrust(1000.0) == pytest.approx(
        -2.4e-5 * 1e4 + 0.0145 * 100 + 0.442)
    assert PAPER_EQ16.max_thrust_N == 6000.0 and PAPER_EQ16.min_thrust_N == -6000.0


def test_each_breakpoint_belongs_to_the_branch_below_it():
    """Eq. (16)'s domains are closed above: 500 N is on the first branch, 500.01 N on the second."""
    first, second, third = PAPER_EQ16.branches
    for thrust_N, branch in ((500.0, first), (500.01, second), (1300.0, second),
                             (1300.01, third), (6000.0, third)):
        expected = branch.voltage(np.array(thrust_N / 10.0))
        assert PAPER_EQ16.voltage_for_thrust(thrust_N) == pytest.approx(expected, abs=1e-12)
        assert PAPER_EQ16.voltage_for_thrust(-thrust_N) == pytest.approx(-expected, abs=1e-12)


def test_a_curve_with_its_own_negative_side_and_one_with_gaps():
    forward = (CurveBranch(0.0, 100.0, 0.0, 0.04, 0.0), CurveBranch(100.0, 600.0, 0.0, 0.002, 3.8))
    reverse = (CurveBranch(0.0, 400.0, 0.0, 0.0125, 0.0),)
    curve = ControlCurve('asymmetric', forward, negative=reverse)
    assert curve.voltage_for_thrust([1000.0, 2000.0]).tolist() == pytest.approx([4.0, 4.2])
    assert curve.voltage_for_thrust([-2000.0, -9000.0]).tolist() == pytest.approx([-2.5, -5.0])
    assert curve.min_thrust_N == -4000.0
    with pytest.raises(ValueError, match='each starting where the last ended'):
        ControlCurve('gap', (forward[0], CurveBranch(120.0, 600.0, 0.0, 0.002, 3.8)))


def test_negative_thrust_is_odd_and_domain_is_clamped():
    thrust = np.linspace(0, 6000, 61)
    np.testing.assert_allclose(PAPER_EQ16.voltage_for_thrust(-thrust),
                               -PAPER_EQ16.voltage_for_thrust(thrust))
    assert PAPER_EQ16.voltage_for_thrust(9000.0) == PAPER_EQ16.voltage_for_thrust(6000.0)
    assert PAPER_EQ16.voltage_for_thrust(-9000.0) == -PAPER_EQ16.voltage_for_thrust(6000.0)
    with pytest.raises(ValueError, match='finite'):
        PAPER_EQ16.voltage_for_thrust(np.nan)


def test_inverse_round_trips_and_is_monotone():
    voltage = np.linspace(-5.5, 5.5, 2001)
    thrust = PAPER_EQ16.thrust_for_voltage(voltage)
    assert np.all(np.diff(thrust) >= 0)
    assert thrust[0] == -6000.0 and thrust[-1] == 6000.0
    # Where f is increasing the inverse is exact.
    demand = np.concatenate([np.linspace(0, 420, 30), np.linspace(510, 6000, 100)])
    back = PAPER_EQ16.thrust_for_voltage(PAPER_EQ16.voltage_for_thrust(demand))
    np.testing.assert_allclose(back, demand, atol=0.2)
    np.testing.assert_allclose(PAPER_EQ16.thrust_for_voltage(-PAPER_EQ16.voltage_for_thrust(
        demand)), -demand, atol=0.2)


def test_inverse_of_the_dip_and_the_jumps_takes_the_smallest_thrust():
    # f rises to 1.0966 V at 427.5 N, dips to 1.065 V at 500 N and jumps to 1.107 V above it.
    peak = PAPER_EQ16.voltage_for_thrust(427.5)
    assert PAPER_EQ16.voltage_for_thrust(500.0) < peak
    assert PAPER_EQ16.thrust_for_voltage(1.07) < 427.5
    assert PAPER_EQ16.thrust_for_voltage(1.10) == pytest.approx(500.0, abs=0.2)


def test_refit_reproduces_the_model_and_the_paper_curve_is_reported(horizontal):
    voltages, thrust = model_voltage_thrust_curve(horizontal)
    refit = refit_control_curve(horizontal)
    demand = np.linspace(500, 6000, 111)
    # The refit, in eq. (16)'s form, gives the model's steady thrust within 1 % over 500-6000 N.
    assert np.max(np.abs(curve_error(refit, voltages, thrust, demand))) < 0.01
    # The paper's own eq. (16) on the calibrated model: within 3 % from 1000 N up; it asks
    # too little voltage at the bottom of its lowest branch (about -10 % at 500 N).
    paper_error = curve_error(PAPER_EQ16, voltages, thrust, demand)
    assert np.max(np.abs(paper_error[demand >= 1000])) < 0.03
    assert -0.15 < paper_error[0] < -0.05
    assert len(refit.branches) == 3 and refit.branches[0].c == 0.0


def test_fit_rejects_too_few_points():
    with pytest.raises(ValueError, match='too few points'):
        fit_control_curve(np.array([0.0, 100.0, 6000.0]), np.array([0.0, 0.5, 5.0]), 'x')


def test_curve_choice_per_type(horizontal, vertical):
    assert curve_for(horizontal, 'paper') is PAPER_EQ16
    assert curve_for(vertical, 'refit').max_thrust_N == pytest.approx(4767, rel=0.01)
    with pytest.raises(ValueError, match='HTE380BA-32'):
        curve_for(vertical, 'paper')
    with pytest.raises(ValueError, match='one of'):
        curve_for(horizontal, 'linear')
