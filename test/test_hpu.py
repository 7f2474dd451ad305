"""The HPU that feeds the thrusters, and per-thruster faults, in the physics core (docs/HPU.md).

Every expected number comes from outside the code under test: the paper's figures
through the unchanged ideal-supply model, a root-find written in ``hpu_reference.py``,
closed forms and linearisations derived here, scipy's integrator on the documented
equations, and energy bookkeeping from the states alone.
"""

import math

import numpy as np
import pytest
from chain_reference import SuppliedReference
from hpu_reference import reference_supplied_steady

from thruster_sim.layout import LayoutError, load_layout
from thruster_sim.physics import kernel
from thruster_sim.physics.hpu import (HPU_FAULTS, THRUSTER_FAULTS, SuppliedThrusterModel,
                                      hpu_parameters_from_mapping)
from thruster_sim.physics.model import HydraulicThrusterModel
from thruster_sim.validation.experiments import step_metrics

LPM = 1.0 / 60000.0  # one litre per minute in m^3/s
NO_KERNEL = 'compiled kernel off: numba not importable, or THRUSTER_SIM_NUMBA=0'
needs_kernel = pytest.mark.skipif(not kernel.available(), reason=NO_KERNEL)


def _params(layout):
    return [m.parameters for m in layout.thrusters]


def _run(model, voltages, seconds: float, state=None):
    state = model.initial_state() if state is None else state
    model.step(state, voltages, substeps=int(round(seconds / 1e-3)))
    return state


def test_quantum_layout_carries_its_hpu(quantum, tmp_path):
    """The paper's section 2: 320 bar rated, 350 bar maximum, 210 L/min actual."""
    hpu = quantum.hpu
    assert hpu.rated_pressure_Pa == 320e5 and hpu.relief_pressure_Pa == 350e5
    assert hpu.pump_max_flow_m3_per_s == pytest.approx(210 * LPM)
    text = (quantum_path := __import__('pathlib').Path(quantum.source)).read_text()
    bad = tmp_path / 'bad.yaml'
    bad.write_text(text.replace('relief_pressure_Pa: 3.5e7', 'relief_pressure_Pa: 350'))
    with pytest.raises(LayoutError, match=r'bad\.yaml.*hpu\.relief_pressure_Pa'):
        load_layout(bad)
    bad.write_text(text.replace('line_volume_m3:', 'line_volume_litres:'))
    with pytest.raises(LayoutError, match=r'unknown key.*hpu\.line_volume_litres'):
        load_layout(bad)
    assert quantum_path.exists()
    with pytest.raises(Exception, match='relief_pressure_Pa must be above'):
        hpu_parameters_from_mapping({**vars_of(hpu), 'relief_pressure_Pa': 3.0e7}, 'x')


def vars_of(hpu):
    """The HPU parameters as the mapping a layout's hpu: section holds."""
    import dataclasses
    return {f.name: getattr(hpu, f.name) for f in dataclasses.fields(hpu)}


# -- the ideal supply: the paper as today -------------------------------------------------

@pytest.mark.parametrize('compiled', [False, pytest.param(True, marks=needs_kernel)])
def test_ideal_supply_reproduces_the_papers_step_figures(horizontal, quantum, compiled):
    """An HPU held at 320 bar gives the 5 V step figures of the unchanged model within 0.1 %."""
    reference = HydraulicThrusterModel(horizontal, count=1, compiled=False)
    coupled = SuppliedThrusterModel([horizontal], quantum.hpu, ideal=True, compiled=compiled)
    ref_state, state = reference.initial_state(), coupled.initial_state()
    traces = {'ref': [], 'hpu': []}
    for _ in range(1000):
        reference.step(ref_state, 5.0)
        coupled.step(state, 5.0)
        traces['ref'].append(reference.outputs(ref_state, 5.0))
        traces['hpu'].append(coupled.outputs(state, 5.0)[0])

    def trace(outputs):
        names = ('u_v_V', 'p_load_Pa', 'q_motor_m3s', 'm_motor_Nm', 'n_rpm', 'm_prop_Nm',
                 'thrust_N')
        out = {n: np.array([getattr(o, n)[0] for o in outputs]) for n in names}
        out['t_s'] = np.arange(1, len(outputs) + 1) * 1e-3
        return out

    a, b = step_metrics(trace(traces['ref'])), step_metrics(trace(traces['hpu']))
    for name in ('peak_pressure_Pa', 'steady_pressure_Pa', 'steady_flow_m3s',
                 'steady_thrust_N', 'steady_speed_rpm', 'steepest_thrust_rise_N_per_s'):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-3), name
    assert b.settling_time_s == pytest.approx(a.settling_time_s, abs=2e-3)
    assert a.steady_thrust_N == pytest.approx(6000.0, rel=0.03)  # the paper's Fig. 8


# -- coupled steady state -----------------------------------------------------------------

@pytest.mark.parametrize('compiled', [False, pytest.param(True, marks=needs_kernel)])
def test_all_eight_at_5V_share_the_pump(quantum, compiled):
    """Eight at +5 V ask 447 L/min of a 210 L/min pump: supply and thrusts as the root-find."""
    params = _params(quantum)
    model = SuppliedThrusterModel(params, quantum.hpu, compiled=compiled)
    state = _run(model, 5.0, 3.0)
    thr, hpu = model.outputs(state, 5.0)
    reference = reference_supplied_steady(params, quantum.hpu, [5.0] * 8)
    assert hpu.thruster_flow_m3s[0] <= 210 * LPM * (1 + 1e-6)
    assert thr.q_motor_m3s.sum() <= 210 * LPM * (1 + 1e-6)
    assert hpu.supply_pressure_Pa[0] == pytest.approx(reference['supply_Pa'], rel=0.01)
    np.testing.assert_allclose(thr.thrust_N, reference['thrust_N'], rtol=0.01)
    # starved: far below the 6079 N / 4767 N each would give alone at 320 bar
    assert thr.thrust_N[0] < 0.3 * 6079 and thr.thrust_N[4] < 0.3 * 4767
    # and the model's own solver agrees with the independent root-find
    from thruster_sim.physics.steady_state import supplied_steady_state
    steady, (sthr, shpu) = supplied_steady_state(model, 5.0)
    assert steady.supply_pressure_Pa[0] == pytest.approx(reference['supply_Pa'], rel=1e-6)
    np.testing.assert_allclose(sthr.thrust_N, reference['thrust_N'], rtol=1e-6)


def test_ample_supply_is_the_pumps_droop(quantum, horizontal):
    """One thruster at 5 V (54.8 L/min): the pump holds p_set - dp_c Q/Q_max, no starving."""
    model = SuppliedThrusterModel([horizontal], quantum.hpu)
    state = _run(model, 5.0, 2.0)
    thr, hpu = model.outputs(state, 5.0)
    flow = hpu.thruster_flow_m3s[0]
    expected = quantum.hpu.pressure_setpoint_Pa - quantum.hpu.compensator_band_Pa * (
        flow / quantum.hpu.pump_max_flow_m3_per_s)
    assert hpu.supply_pressure_Pa[0] == pytest.approx(expected, rel=1e-6)
    reference = reference_supplied_steady([horizontal], quantum.hpu, [5.0])
    assert thr.thrust_N[0] == pytest.approx(reference['thrust_N'][0], rel=1e-3)
    assert thr.thrust_N[0] == pytest.approx(6079.0, rel=0.01)


# -- supply dynamics ----------------------------------------------------------------------

def test_demand_step_drop_and_recovery_follow_the_documented_compliance(quantum):
    """Other consumers 100 -> 400 -> 100 L/min, thrusters idle (they draw nothing).

    Drop: the pump saturates at Q_max and the consumers' orifice settles the supply at
    p_inf = p_rated (Q_max / Q_d)^2 with tau = (V/beta) / (dQ/dp) there.  Recovery: around
    the no-load point the compliance and the compensator make a linear pair whose
    eigenvalues set the ringing's frequency and decay; the whole trajectory also matches
    scipy's integration of the documented equations.
    """
    hpu = quantum.hpu
    cap = hpu.line_volume_m3 / hpu.line_bulk_modulus_Pa
    q_max, p_r = hpu.pump_max_flow_m3_per_s, hpu.rated_pressure_Pa
    model = SuppliedThrusterModel(_params(quantum), hpu)
    model.set_other_demand(0, 100 * LPM)
    state = model.initial_state()
    p_start = state.supply_pressure_Pa[0]
    model.set_other_demand(0, 400 * LPM)
    drop = []
    for _ in range(600):
        model.step(state, 0.0)
        drop.append(state.supply_pressure_Pa[0])
    model.set_other_demand(0, 100 * LPM)
    recovery = []
    for _ in range(600):
        model.step(state, 0.0)
        recovery.append(state.supply_pressure_Pa[0])
    drop, recovery = np.array(drop), np.array(recovery)
    t = np.arange(1, 601) * 1e-3

    # drop: closed-form end point and the linearised time constant
    demand = 400 * LPM
    p_inf = p_r * (q_max / demand) ** 2
    assert drop[-1] == pytest.approx(p_inf, rel=1e-4)
    slope = demand / (2.0 * math.sqrt(p_inf * p_r))          # d/dp of Q_d sqrt(p / p_r)
    tau = cap / slope
    window = (t > 0.2) & (t < 0.4)
    fitted = -1.0 / np.polyfit(t[window], np.log(drop[window] - p_inf), 1)[0]
    assert fitted == pytest.approx(tau, rel=0.03)
    assert 0.03 < tau < 0.06     # 43 ms for the documented 6 L at 0.7 GPa

    # recovery: the linear pair around the no-load point (p0, Q0)
    demand = 100 * LPM
    p0 = p_start
    assert recovery[-1] == pytest.approx(p0, rel=1e-6)
    g = demand / (2.0 * math.sqrt(p0 * p_r))
    k = q_max / hpu.compensator_band_Pa
    tau_c = hpu.compensator_time_constant_s
    eigen = np.linalg.eigvals(np.array([[-g / cap, 1.0 / cap], [-k / tau_c, -1.0 / tau_c]]))
    decay, frequency = -eigen[0].real, abs(eigen[0].imag)
    late = recovery - p0
    window = np.flatnonzero((t > 0.12) & (t < 0.45))
    crossings = [t[i] - late[i] * 1e-3 / (late[i + 1] - late[i])
                 for i in window if late[i] * late[i + 1] < 0.0]
    period = 2.0 * np.mean(np.diff(crossings))
    assert period == pytest.approx(2.0 * math.pi / frequency, rel=0.03)
    peaks = [i for i in window if abs(late[i]) >= abs(late[i - 1]) and abs(late[i]) >= abs(
        late[i + 1])]
    fitted_decay = -np.polyfit(t[peaks], np.log(np.abs(late[peaks])), 1)[0]
    assert fitted_decay == pytest.approx(decay, rel=0.05)

    # the whole drop and recovery against scipy on the documented equations
    solve_ivp = pytest.importorskip('scipy.integrate').solve_ivp

    def rhs(time, y, demand_of):
        p, q = y
        d = demand_of(time)
        target = min(max(q_max * (hpu.pressure_setpoint_Pa - p) / hpu.compensator_band_Pa,
                         0.0), q_max)
        relief = hpu.relief_flow_gain_m3_per_s_Pa * max(p - hpu.relief_pressure_Pa, 0.0)
        return [(q - d * math.sqrt(max(p, 0.0) / p_r) - relief) / cap, (target - q) / tau_c]

    q0 = q_max * (hpu.pressure_setpoint_Pa - p0) / hpu.compensator_band_Pa
    solution = solve_ivp(rhs, (0.0, 1.2), [p0, q0], args=(
        lambda time: (400 if time < 0.6 else 100) * LPM,), method='LSODA', rtol=1e-10,
        atol=[1.0, 1e-12], t_eval=np.arange(1, 1201) * 1e-3, max_step=1e-4)
    assert solution.success
    both = np.concatenate([drop, recovery])
    assert np.max(np.abs(both - solution.y[0])) < 0.01 * p_r


def test_power_balance_at_every_step(quantum):
    """Pump power = thrusters' + relief + leak + other consumers' + storage, each step.

    The thrusters' share and the storage are computed here from the states before and
    after the step and the parameter files: a thruster's supply flow is sign(x_v) times
    what enters its motor circuit (compression V_t/(4 beta_e) dp_L/dt plus
    D_M omega + C_ic p_L, eq. 3), the storage rate d/dt (V/(2 beta) p_s^2).  The pump,
    relief and orifice flows are the HPU's own step means (``totals``), each checked
    against its documented law at the step's ends.
    """
    params = _params(quantum)
    hpu = quantum.hpu
    model = SuppliedThrusterModel(params, hpu, compiled=False)
    model.set_hpu_fault(0, 'line_leak_m3_per_s', 20 * LPM)
    model.set_thruster_fault(2, 'leakage_factor', 3.0)
    state = model.initial_state()
    rng = np.random.default_rng(3)
    cap = hpu.line_volume_m3 / hpu.line_bulk_modulus_Pa
    inv_s = np.array([p.oil_volume_m3 / (4 * p.oil_bulk_modulus_Pa) for p in params])
    dm = np.array([p.motor_displacement_m3_per_rad for p in params])
    kc = np.array([p.valve_flow_pressure_coefficient_m3_per_s_Pa for p in params])
    cic = np.array([p.motor_leakage_coefficient_m3_per_s_Pa for p in params])
    leak_factor = np.ones(8)
    leak_factor[2] = 3.0
    cic = cic + (leak_factor - 1.0) * (kc + cic)
    h = 1e-3
    voltages = rng.uniform(-5, 5, 8)
    worst, worst_law, relief_seen = 0.0, 0.0, False
    for k in range(2000):
        if k % 150 == 0 and k < 1500:
            voltages = rng.choice([-5.0, 5.0, 0.0, 2.0], 8)
            model.set_other_demand(0, float(rng.choice([0.0, 100.0, 400.0])) * LPM)
        if k == 1500:      # the compensator set above the relief, little demand
            model.set_hpu_fault(0, 'pressure_setpoint_Pa', 3.6e7)
            model.set_other_demand(0, 0.0)
            voltages = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0])
        before, totals = state.copy(), model.totals[:, 0].copy()
        model.step(state, voltages, h)
        pump, _, other, leak, relief, makeup = (model.totals[:, 0] - totals) / h
        p0, p1 = before.supply_pressure_Pa[0], state.supply_pressure_Pa[0]
        t0, t1 = before.thrusters, state.thrusters
        mean_p = 0.5 * (p0 + p1)
        sign = np.sign(t0.spool_position_m + t1.spool_position_m)
        motor = 0.5 * (dm * (t0.shaft_speed_rad_s + t1.shaft_speed_rad_s)
                       + cic * (t0.load_pressure_Pa + t1.load_pressure_Pa))
        thruster_flow = sign * (inv_s * (t1.load_pressure_Pa - t0.load_pressure_Pa) / h + motor)
        terms = {
            'pump': mean_p * pump,
            'thrusters': mean_p * thruster_flow.sum(),
            'orifices': mean_p * (other + leak),
            'relief': mean_p * relief,
            'storage': cap * (p1 ** 2 - p0 ** 2) / (2 * h),
        }
        assert makeup == 0.0
        relief_seen |= relief > 0.0
        residual = terms['pump'] - sum(v for n, v in terms.items() if n != 'pump')
        scale = max(terms['pump'], sum(abs(v) for n, v in terms.items() if n != 'pump'))
        worst = max(worst, abs(residual) / scale)
        # the step means against the documented laws, trapezoidal over the step: pump flow
        # = the compensator state, orifices Q sqrt(p / p_rated), relief k_r (p - p_relief)+
        ends = np.array([p0, p1])
        laws = (
            (pump, np.mean([before.pump_flow_m3_s[0], state.pump_flow_m3_s[0]])),
            (other + leak, np.mean((20 * LPM + model.hpu_controls[3][0])
                                   * np.sqrt(ends / hpu.rated_pressure_Pa))),
            (relief, np.mean(hpu.relief_flow_gain_m3_per_s_Pa
                             * np.maximum(ends - hpu.relief_pressure_Pa, 0.0))))
        worst_law = max(worst_law, *(abs(value - law) / hpu.pump_max_flow_m3_per_s
                                     for value, law in laws))
    assert relief_seen
    assert worst < 0.005, worst
    # Heun's stage means differ from the trapezoid by O((h lambda)^2): at the relief,
    # k_r beta_s / V_s = 490/s, h lambda = 0.5
    assert worst_law < 0.03, worst_law


# -- faults -------------------------------------------------------------------------------

VOLTAGES = [4.0, -3.0, 2.0, 0.0, 3.0, -1.0, 0.0, 2.5]
FAULT_CASES = [
    ('thruster', 0, 'valve_gain_loss', 0.4),
    ('thruster', 3, 'spool_stuck_m', 3e-3),
    ('thruster', 1, 'leakage_factor', 4.0),
    ('thruster', 0, 'efficiency_loss', 0.25),
    ('thruster', 4, 'thrust_loss', 0.3),
    ('thruster', 0, 'off', 1.0),
    ('hpu', 0, 'pump_flow_loss', 0.6),
    ('hpu', 0, 'pressure_setpoint_Pa', 2.5e7),
    ('hpu', 0, 'total_loss', 1.0),
    ('hpu', 0, 'line_leak_m3_per_s', 60 * LPM),
]


@pytest.mark.parametrize('where, index, kind, value', FAULT_CASES,
                         ids=[case[2] for case in FAULT_CASES])
def test_each_fault_settles_where_the_steady_solver_says(quantum, where, index, kind, value):
    """Simulated steady effect = the model's coupled steady state (2 %) = the root-find."""
    from thruster_sim.physics.steady_state import supplied_steady_state
    params = _params(quantum)
    model = SuppliedThrusterModel(params, quantum.hpu)
    _, (healthy, _) = supplied_steady_state(model, VOLTAGES)
    state = _run(model, VOLTAGES, 0.5)            # faults change at run time, mid-run
    if where == 'thruster':
        model.set_thruster_fault(index, kind, value)
        reference = reference_supplied_steady(params, quantum.hpu, VOLTAGES,
                                              thruster_faults={index: {kind: value}})
    else:
        model.set_hpu_fault(index, kind, value)
        reference = reference_supplied_steady(params, quantum.hpu, VOLTAGES,
                                              hpu_fault={kind: value})
    settle_s = 6.0 if kind == 'total_loss' else 3.0
    _run(model, VOLTAGES, settle_s, state)
    thr, hpu = model.outputs(state, VOLTAGES)
    # the healthy fleet simulated as long, for the simulated effect of the fault
    healthy_model = SuppliedThrusterModel(params, quantum.hpu)
    healthy_sim = healthy_model.outputs(_run(healthy_model, VOLTAGES, 0.5 + settle_s),
                                        VOLTAGES)[0]
    steady, (sthr, shpu) = supplied_steady_state(model, VOLTAGES)
    # the solver against the independent root-find
    assert shpu.supply_pressure_Pa[0] == pytest.approx(reference['supply_Pa'], rel=1e-6,
                                                       abs=1.0)
    np.testing.assert_allclose(sthr.thrust_N, reference['thrust_N'], rtol=1e-6, atol=1e-6)
    # the simulation against the solver: the effect within 2 % of its size
    scale = np.maximum(np.abs(sthr.thrust_N), np.abs(healthy.thrust_N))
    assert np.all(np.abs(thr.thrust_N - sthr.thrust_N) <= 0.02 * scale + 1.0), (
        thr.thrust_N, sthr.thrust_N)
    assert hpu.supply_pressure_Pa[0] == pytest.approx(shpu.supply_pressure_Pa[0], rel=0.02,
                                                      abs=0.02 * 320e5 * (kind == 'total_loss'))
    # and the fault does something
    changed = np.abs(sthr.thrust_N - healthy.thrust_N) > 0.05 * np.abs(healthy.thrust_N) + 10
    assert changed.any()
    # the effect itself (faulted - healthy) within 2 % of what the solver predicts, on the
    # thrusters the fault changes
    delta_sim = thr.thrust_N - healthy_sim.thrust_N
    delta_solver = sthr.thrust_N - healthy.thrust_N
    assert np.all(np.abs(delta_sim - delta_solver)[changed]
                  <= 0.02 * np.abs(delta_solver)[changed]), (
        delta_sim[changed], delta_solver[changed])


def test_faults_clear_back_to_the_healthy_steady_state(quantum):
    from thruster_sim.physics.steady_state import supplied_steady_state
    model = SuppliedThrusterModel(_params(quantum), quantum.hpu)
    healthy = supplied_steady_state(model, VOLTAGES)[1][0].thrust_N
    for kind, value in (('valve_gain_loss', 0.5), ('off', 1.0), ('spool_stuck_m', 1e-3)):
        model.set_thruster_fault(0, kind, value)
    model.set_hpu_fault(0, 'pump_flow_loss', 0.5)
    assert not np.allclose(supplied_steady_state(model, VOLTAGES)[1][0].thrust_N, healthy)
    model.clear_faults()
    np.testing.assert_array_equal(supplied_steady_state(model, VOLTAGES)[1][0].thrust_N, healthy)
    with pytest.raises(ValueError, match='unknown fault'):
        model.set_thruster_fault(0, 'gremlins', 1.0)
    with pytest.raises(ValueError, match='within'):
        model.set_thruster_fault(0, 'valve_gain_loss', 1.5)
    with pytest.raises(ValueError, match='finite'):
        model.set_hpu_fault(0, 'pump_flow_loss', math.nan)
    assert set(model.faults()['thrusters']) == set(THRUSTER_FAULTS)
    assert set(model.faults()['hpus']) == set(HPU_FAULTS)


# -- vectorisation, groups, the two paths -------------------------------------------------

def _random_fleet(quantum, variants: int, seed: int):
    """``variants`` Quantums, thrusters interleaved over the HPUs, random HPU sizes and faults."""
    rng = np.random.default_rng(seed)
    params = _params(quantum) * variants
    group = np.tile(np.arange(variants), 8)          # not contiguous: thruster i -> i % G
    base = vars_of(quantum.hpu)
    hpus = [hpu_parameters_from_mapping({**base, 'pump_max_flow_m3_per_s': float(
        rng.uniform(100, 300)) * LPM}, 'random') for _ in range(variants)]
    ideal = rng.random(variants) < 0.2
    return params, hpus, group, ideal, rng


def _apply_random_faults(model, rng):
    for i in rng.choice(model.count, size=model.count // 3, replace=False):
        kind = rng.choice(['valve_gain_loss', 'leakage_factor', 'efficiency_loss', 'off',
                           'spool_stuck_m'])
        value = {'valve_gain_loss': rng.uniform(0, 1), 'leakage_factor': rng.uniform(1, 5),
                 'efficiency_loss': rng.uniform(0, 0.5), 'off': 1.0,
                 'spool_stuck_m': rng.uniform(-5e-3, 5e-3)}[kind]
        model.set_thruster_fault(int(i), str(kind), float(value))
    for g in range(model.groups):
        model.set_other_demand(g, float(rng.uniform(0, 300)) * LPM)
        if rng.random() < 0.3:
            model.set_hpu_fault(g, 'line_leak_m3_per_s', float(rng.uniform(0, 50)) * LPM)
        if rng.random() < 0.2:
            model.set_hpu_fault(g, 'pressure_setpoint_Pa', float(rng.uniform(2e7, 3.6e7)))


def assert_supplied_states_equal(a, b, totals_a, totals_b) -> None:
    """Two SupplyStates (and their models' totals) equal to rounding: spool, pressure and
    speed to 1e-12 of 5 mm, 320 bar and 300 rad/s, supply and pump flow alike."""
    scale = np.array([5e-3, 3.2e7, 300.0])[:, None]
    np.testing.assert_allclose(a.thrusters.as_array() / scale, b.thrusters.as_array() / scale,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.supply_pressure_Pa / 3.2e7, b.supply_pressure_Pa / 3.2e7,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.pump_flow_m3_s, b.pump_flow_m3_s, rtol=0, atol=1e-15)
    np.testing.assert_allclose(totals_a, totals_b, rtol=1e-12, atol=1e-15)


@needs_kernel
def test_compiled_kernel_equals_the_numpy_reference(quantum):
    """The compiled loop and the numpy reference, random commands, faults, demands and HPU
    sizes: identical to rounding."""
    params, hpus, group, ideal, rng = _random_fleet(quantum, 5, seed=11)
    models = [SuppliedThrusterModel(params, hpus, group, ideal, compiled=True),
              SuppliedReference(SuppliedThrusterModel(params, hpus, group, ideal,
                                                      compiled=False))]
    states = [m.initial_state() for m in models]
    walk = np.clip(np.cumsum(rng.normal(0, 1.5, (300, len(params))), axis=0), -7, 7)
    for k, u in enumerate(walk):
        if k % 60 == 0:
            seed = int(rng.integers(1 << 30))
            for m in models:
                m.clear_faults()
                _apply_random_faults(m, np.random.default_rng(seed))
        for m, s in zip(models, states):
            m.step(s, u, substeps=10)
    for m, s in zip(models, states):
        m.step(s, walk[:25])      # one voltage per step, (k, N)
    a, b = states
    assert_supplied_states_equal(a, b, models[0].totals, models[1].totals)
    assert np.ptp(a.supply_pressure_Pa) > 1e6       # the HPUs did differ


@pytest.mark.parametrize('compiled', [False, pytest.param(True, marks=needs_kernel)])
def test_variants_in_one_call_equal_each_alone(quantum, compiled):
    """G HPUs in one model behave as G separate models (the what-if sweep's premise)."""
    params, hpus, group, ideal, rng = _random_fleet(quantum, 4, seed=2)
    together = SuppliedThrusterModel(params, hpus, group, ideal, compiled=compiled)
    alone = [SuppliedThrusterModel([params[i] for i in np.flatnonzero(group == g)], hpus[g],
                                   ideal=bool(ideal[g]), compiled=compiled) for g in range(4)]
    together.set_other_demand(1, 150 * LPM)
    alone[1].set_other_demand(0, 150 * LPM)
    together.set_hpu_fault(2, 'pump_flow_loss', 0.5)
    alone[2].set_hpu_fault(0, 'pump_flow_loss', 0.5)
    state = together.initial_state()
    states = [m.initial_state() for m in alone]
    voltages = rng.uniform(-5, 5, (40, len(params)))
    for u in voltages:
        together.step(state, u, substeps=10)
        for g, (m, s) in enumerate(zip(alone, states)):
            m.step(s, u[group == g], substeps=10)
    for g, s in enumerate(states):
        np.testing.assert_allclose(state.thrusters.as_array()[:, group == g],
                                   s.thrusters.as_array(), rtol=1e-12, atol=1e-9)
        assert state.supply_pressure_Pa[g] == pytest.approx(s.supply_pressure_Pa[0], rel=1e-12)


def test_flow_volumes_balance_the_supply_line(quantum):
    """Over any run: (V/beta) delta p_s = pump - thrusters - other - leak - relief + makeup."""
    hpu = quantum.hpu
    model = SuppliedThrusterModel(_params(quantum), hpu)
    model.set_other_demand(0, 200 * LPM)
    state = model.initial_state()
    start = state.supply_pressure_Pa.copy()
    model.set_hpu_fault(0, 'line_leak_m3_per_s', 40 * LPM)
    model.step(state, np.array([5, 5, -5, 5, 5, 5, 5, -5.0]), substeps=800)
    model.set_hpu_fault(0, 'total_loss', 1.0)
    model.step(state, 5.0, substeps=800)
    pump, thrusters, other, leak, relief, makeup = model.totals[:, 0]
    cap = hpu.line_volume_m3 / hpu.line_bulk_modulus_Pa
    stored = cap * (state.supply_pressure_Pa[0] - start[0])
    assert stored == pytest.approx(pump - thrusters - other - leak - relief + makeup,
                                   abs=1e-9 * pump)
    assert state.supply_pressure_Pa[0] < 1e5          # total loss: no supply left


def test_without_numba_the_numpy_path_runs_and_shares_the_pump():
    """THRUSTER_SIM_NUMBA=0 (or no numba): the plain loops, the same 210 L/min ceiling."""
    import os
    import subprocess
    import sys
    script = (
        'from thruster_sim.layout import load_layout\n'
        'from thruster_sim.physics.hpu import SuppliedThrusterModel\n'
        'q = load_layout("quantum")\n'
        'm = SuppliedThrusterModel([t.parameters for t in q.thrusters], q.hpu)\n'
        's = m.step(m.initial_state(), 5.0, substeps=2000)\n'
        'print(m.compiled, m.outputs(s, 5.0)[1].thruster_flow_m3s[0] * 60000)\n')
    env = dict(os.environ, THRUSTER_SIM_NUMBA='0')
    result = subprocess.run([sys.executable, '-c', script], env=env, capture_output=True,
                            text=True, timeout=300, check=True)
    compiled, flow = result.stdout.split()
    assert compiled == 'False'
    assert float(flow) == pytest.approx(210.0, rel=1e-3)


def test_a_layout_without_hpu_section_has_none(quantum, tmp_path):
    text = __import__('pathlib').Path(quantum.source).read_text()
    plain = tmp_path / 'plain.yaml'
    plain.write_text(text.split('\nhpu:')[0].rsplit('\n# The hydraulic power unit', 1)[0] + '\n')
    layout = load_layout(plain)
    assert layout.hpu is None and len(layout.thrusters) == 8
