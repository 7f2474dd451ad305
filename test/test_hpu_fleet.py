"""The HPU wired into the fleet system: every thruster and the pump in one physics step.

Numbers come from test/hpu_reference.py's independent root-find (docs/HPU.md's equations,
no code of thruster_sim.physics), closed forms of docs/HPU.md, the paper's pump figures
(210 L/min actual) or the unchanged ideal-supply model; never from the fleet's own output.
"""

import math

import numpy as np
import pytest

from hpu_reference import reference_supplied_steady
from thruster_sim.fleet.system import FleetSystem
from thruster_sim.fleet.telemetry import HPU_FIELD_INDEX, HPU_FIELDS, HPU_LIMIT_BITS
from thruster_sim.physics.model import HydraulicThrusterModel
from thruster_sim.settings import SettingError

LPM = 1e-3 / 60.0
S = 1_000_000_000
#: The watchdog out of the way: voltages are held for the whole run.
HELD = {'cmd_timeout_s': 60.0}


def _fleet(layout, voltages, **options):
    system = FleetSystem(layout, [dict(HELD) for _ in layout.thrusters], **options)
    for index, voltage in enumerate(voltages):
        system.command_voltage(index, voltage, 0)
    return system


def _hpu(snapshot, field):
    return float(snapshot.hpu[HPU_FIELD_INDEX[field]])


def test_all_eight_at_5V_share_the_pump_through_the_fleet(quantum):
    """Supply and every thrust within 1 % of the root-find; total flow <= 210 L/min."""
    voltages = [5.0] * 8
    snapshot = _fleet(quantum, voltages).advance_to(3 * S)[-1]
    reference = reference_supplied_steady([m.parameters for m in quantum.thrusters],
                                          quantum.hpu, voltages)
    assert _hpu(snapshot, 'supply_pressure_Pa') == pytest.approx(reference['supply_Pa'],
                                                                 rel=0.01)
    np.testing.assert_allclose(snapshot.thrust_N, reference['thrust_N'], rtol=0.01)
    assert _hpu(snapshot, 'thruster_flow_m3_s') <= 210 * LPM * (1 + 1e-6)
    assert _hpu(snapshot, 'pump_flow_m3_s') == pytest.approx(210 * LPM, rel=1e-3)
    # Starved: well below what each would give alone (6079 N and 4767 N at 320 bar).
    assert snapshot.thrust_N.max() < 0.3 * 6079
    limits = int(_hpu(snapshot, 'limits'))
    assert limits & HPU_LIMIT_BITS['pump_saturated'] and limits & HPU_LIMIT_BITS['supply_low']
    assert not limits & HPU_LIMIT_BITS['supply_lost']


def test_one_thruster_with_the_pump_holds_the_papers_figure(quantum):
    """55 L/min < 210: the supply droops by dp_c Q / Q_max only, the thrust by under 1 %."""
    snapshots = _fleet(quantum, [5.0] + [0.0] * 7).advance_to(3 * S)
    ideal = _fleet(quantum, [5.0] + [0.0] * 7, hpu=False).advance_to(3 * S)[-1]
    last = snapshots[-1]
    hpu = quantum.hpu
    flow = _hpu(last, 'thruster_flow_m3_s')
    assert 50 * LPM < flow < 57 * LPM
    assert _hpu(last, 'supply_pressure_Pa') == pytest.approx(
        hpu.pressure_setpoint_Pa - hpu.compensator_band_Pa * flow / hpu.pump_max_flow_m3_per_s,
        rel=1e-4)
    assert last.thrust_N[0] == pytest.approx(ideal.thrust_N[0], rel=0.01)
    assert int(_hpu(last, 'limits')) == 0


def test_without_the_hpu_the_fleet_is_todays_model(quantum):
    """hpu=False: every output equals the unchanged ideal-supply model's, step for step."""
    voltages = [5.0, -3.0, 2.0, 0.0, 3.0, -1.0, 0.0, 2.5]
    snapshot = _fleet(quantum, voltages, hpu=False).advance_to(S)[-1]
    model = HydraulicThrusterModel([m.parameters for m in quantum.thrusters])
    state = model.initial_state()
    model.step(state, voltages, 1e-3, substeps=1000)
    np.testing.assert_array_equal(snapshot.thrust_N, model.outputs(state, voltages).thrust_N)
    assert snapshot.hpu is None


def test_hpu_state_is_self_consistent_and_labelled(quantum):
    """Total demand = thrusters + other + leak; power = p_s Q_p; the limit after faults."""
    system = _fleet(quantum, [3.0] * 8)
    system.change_hpu_settings({'hpu_other_demand_L_per_min': 30,
                                'hpu_line_leak_L_per_min': 10,
                                'hpu_pump_flow_loss_pct': 20}, 0)
    row = system.advance_to(S)[-1]
    assert len(row.hpu) == len(HPU_FIELDS)
    assert _hpu(row, 't_s') == 1.0
    assert _hpu(row, 'total_demand_m3_s') == pytest.approx(
        _hpu(row, 'thruster_flow_m3_s') + _hpu(row, 'other_demand_m3_s')
        + _hpu(row, 'leak_flow_m3_s'), rel=1e-12)
    assert _hpu(row, 'hydraulic_power_W') == pytest.approx(
        _hpu(row, 'supply_pressure_Pa') * _hpu(row, 'pump_flow_m3_s'), rel=1e-12)
    assert _hpu(row, 'pump_flow_limit_m3_s') == pytest.approx(0.8 * 210 * LPM, rel=1e-12)
    # the orifices at the supply pressure (docs/HPU.md): Q sqrt(p_s / p_rated)
    root = math.sqrt(_hpu(row, 'supply_pressure_Pa') / quantum.hpu.rated_pressure_Pa)
    assert _hpu(row, 'other_demand_m3_s') == pytest.approx(30 * LPM * root, rel=1e-9)
    assert _hpu(row, 'leak_flow_m3_s') == pytest.approx(10 * LPM * root, rel=1e-9)


VOLTAGES = [4.0, -3.0, 2.0, 0.0, 3.0, -1.0, 0.0, 2.5]
#: (thruster index or None for the HPU, fleet setting, value, the reference's fault)
FLEET_FAULTS = [
    (0, 'fault_valve_gain_loss_pct', 40.0, {'valve_gain_loss': 0.4}),
    (3, 'fault_spool_stuck', True, {'spool_stuck_m': 3e-3}),
    (1, 'fault_leakage_factor', 4.0, {'leakage_factor': 4.0}),
    (0, 'fault_motor_efficiency_loss_pct', 25.0, {'efficiency_loss': 0.25}),
    (4, 'fault_propeller_efficiency_loss_pct', 30.0, {'thrust_loss': 0.3}),
    (0, 'enabled', False, {'off': True}),
    (None, 'hpu_pump_flow_loss_pct', 60.0, {'pump_flow_loss': 0.6}),
    (None, 'hpu_pressure_setpoint_Pa', 2.5e7, {'pressure_setpoint_Pa': 2.5e7}),
    (None, 'hpu_total_loss', True, {'total_loss': True}),
    (None, 'hpu_line_leak_L_per_min', 60.0, {'line_leak_m3_per_s': 60 * LPM}),
]


@pytest.mark.parametrize('index, setting, value, fault', FLEET_FAULTS,
                         ids=[case[1] for case in FLEET_FAULTS])
def test_each_fault_through_the_fleet_settles_where_the_root_find_says(quantum, index, setting,
                                                                       value, fault):
    """A fault set at run time (0.5 s): the steady thrusts and supply within 2 %."""
    params = [m.parameters for m in quantum.thrusters]
    system = _fleet(quantum, VOLTAGES)
    changes = {setting: value}
    if setting == 'fault_spool_stuck':
        changes['fault_spool_position_mm'] = 3.0
    if index is None:
        system.change_hpu_settings(changes, S // 2)
        reference = reference_supplied_steady(params, quantum.hpu, VOLTAGES, hpu_fault=fault)
    else:
        system.change_settings(index, changes, S // 2)
        reference = reference_supplied_steady(params, quantum.hpu, VOLTAGES,
                                              thruster_faults={index: fault})
    healthy = reference_supplied_steady(params, quantum.hpu, VOLTAGES)
    before = system.advance_to(S // 2)[-1]
    snapshot = system.advance_to((7 if setting == 'hpu_total_loss' else 4) * S)[-1]
    scale = np.maximum(np.abs(reference['thrust_N']), np.abs(healthy['thrust_N']))
    assert np.all(np.abs(snapshot.thrust_N - reference['thrust_N']) <= 0.02 * scale + 1.0), (
        snapshot.thrust_N, reference['thrust_N'])
    assert _hpu(snapshot, 'supply_pressure_Pa') == pytest.approx(
        reference['supply_Pa'], rel=0.02, abs=0.02 * 320e5 * (setting == 'hpu_total_loss'))
    # the fault did something, and only from its time
    assert np.any(np.abs(reference['thrust_N'] - healthy['thrust_N'])
                  > 0.05 * np.abs(healthy['thrust_N']) + 10)
    assert before.faults == () and snapshot.faults


def test_faults_act_from_their_time_on_the_grid(quantum):
    """A fault stored for t acts from the first step at or after t, as a command does."""
    system = _fleet(quantum, [5.0] * 8)
    system.change_hpu_settings({'hpu_total_loss': True}, 1_234_500_000)
    limits = {round(s.stamp_ns / 1e6): _hpu(s, 'pump_flow_limit_m3_s')
              for s in system.advance_to(2 * S)}
    assert limits[1230] == pytest.approx(210 * LPM) and limits[1240] == 0.0


def test_bad_fault_settings_are_refused_and_change_nothing(quantum):
    system = _fleet(quantum, [2.0] * 8)
    with pytest.raises(SettingError, match='fault_valve_gain_loss_pct'):
        system.change_settings(0, {'fault_valve_gain_loss_pct': 140}, 0)
    with pytest.raises(SettingError, match='fault_spool_position_mm'):
        system.change_settings(0, {'fault_spool_position_mm': 9.0}, 0)
    with pytest.raises(SettingError, match='hpu_pump_flow_loss_pct'):
        system.change_hpu_settings({'hpu_line_leak_L_per_min': 10,
                                    'hpu_pump_flow_loss_pct': -1}, 0)
    assert system.check_hpu_settings({'hpu_other_demand_L_per_min': 40}) is None
    snapshot = system.advance_to(S)[-1]
    assert snapshot.faults == () and _hpu(snapshot, 'leak_flow_m3_s') == 0.0
    # Without the HPU model a fault has nothing to act on: refused with the reason.
    ideal = _fleet(quantum, [2.0] * 8, hpu=False)
    assert 'HPU model' in ideal.check_settings(0, {'fault_leakage_factor': 2.0})
    assert 'no HPU model' in ideal.check_hpu_settings({'hpu_total_loss': True})
    assert ideal.check_settings(0, {'enabled': False}) is None
    with pytest.raises(SettingError, match='HPU model'):
        FleetSystem(quantum, [{'fault_leakage_factor': 3.0}] + [{}] * 7, hpu=False)


def test_a_leakage_factor_below_1_is_refused(quantum):
    """The leakage fault multiplies K_c + C_ic by k, the increase acting as C_ic (docs/HPU.md).
    Both types have C_ic = 0 (Table 1's C_tc blank), so k < 1 would mean C_ic = (k - 1) K_c < 0:
    a motor that makes oil from its pressure difference, whose flow limit of eq. 3 (D_M w +
    C_ic p_L = Q_max) has no real root above some speed.  Refused with the range where the
    setting enters, the model's too, and nothing changes; k = 1 (healthy) is taken."""
    system = _fleet(quantum, [2.0] * 8)
    for value in (0.5, 0.0, 0.999):
        with pytest.raises(SettingError, match='fault_leakage_factor'):
            system.change_settings(1, {'fault_leakage_factor': value}, 0)
        assert 'fault_leakage_factor' in system.check_settings(1, {'fault_leakage_factor': value})
    assert system.check_settings(1, {'fault_leakage_factor': 1}) is None
    with pytest.raises(SettingError, match='fault_leakage_factor'):
        FleetSystem(quantum, [{'fault_leakage_factor': 0.5}] + [{}] * 7)
    model = system.supply
    with pytest.raises(ValueError, match='leakage_factor'):
        model.set_thruster_fault(1, 'leakage_factor', 0.5)
    snapshot = system.advance_to(S)[-1]
    assert snapshot.faults == ()


def test_the_supply_alone_with_a_held_draw_settles_on_the_pumps_characteristic(quantum):
    """step_supply (the supervisor's HPU for remote thrusters): the closed forms of (H1)-(H2).

    Below the pump's flow, p_s = p_set - dp_c Q / Q_max; above it, with an orifice Q_o
    (other consumers) open, Q_max = Q + Q_o sqrt(p_s / p_rated).
    """
    from thruster_sim.physics.hpu import SuppliedThrusterModel
    hpu = quantum.hpu
    model = SuppliedThrusterModel([m.parameters for m in quantum.thrusters], hpu)
    state = model.initial_state()
    model.step_supply(state, [100 * LPM], 1e-3, 2000)
    assert state.supply_pressure_Pa[0] == pytest.approx(
        hpu.pressure_setpoint_Pa - hpu.compensator_band_Pa * 100 / 210, rel=1e-6)
    model.set_other_demand(0, 120 * LPM)
    model.step_supply(state, [150 * LPM], 1e-3, 3000)
    expected = hpu.rated_pressure_Pa * ((210 - 150) / 120) ** 2
    assert state.supply_pressure_Pa[0] == pytest.approx(expected, rel=1e-3)
    thrusters = state.thrusters.shaft_speed_rad_s
    assert np.all(thrusters == 0.0)       # the thrusters' state is not stepped here
