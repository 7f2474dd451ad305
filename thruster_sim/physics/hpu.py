"""The hydraulic power unit (HPU) that feeds the thrusters, and per-thruster faults.

N thrusters in G groups, each group fed by one HPU (thruster i by HPU ``group[i]``),
all advanced in one step.  Parameters (``HpuParameters`` per HPU, the thrusters'
``ThrusterParameters``), run-time controls (set points, other consumers' demand,
faults: plain arrays the step reads at every call), state (``SupplyState``) and the
step are kept apart, so that a fleet system can own all of them.  Equations and every
coefficient's source: ``docs/HPU.md``.  In short, per HPU (pressures relative to the
return line, which the depth compensator holds at ambient):

- supply line, compliance V_s / beta_s:
  (V_s / beta_s) dp_s/dt = Q_p - sum_i Q_i - Q_other - Q_leak - Q_relief
- pressure-compensated pump, first-order compensator:
  tau_c dQ_p/dt = clip(Q_p,max (p_set - p_s) / dp_c, 0, (1 - loss) Q_p,max) - Q_p
- relief valve: Q_relief = k_r max(p_s - p_relief, 0)
- other consumers and a line leak, orifices: Q = Q_at_rated sqrt(p_s / p_rated)
- each servo valve sees the supply: eq. (2) scaled as an orifice scales with its supply,
  Q_L = K_q x_v sqrt(p_s / p_r) - K_c p_L sqrt(p_r / p_s), with |p_L| <= p_s (eq. 2
  exactly at p_s = p_r); thruster i draws Q_i = sign(x_v) Q_L from the supply.

With a four-quadrant propeller (``propeller=``) K_Q and K_T of eqs. (6)-(7) are scaled by
K(J)/K(0) at each thruster's advance speed V_A (``inflow_speed_m_s``), as in
``HydraulicThrusterModel``; without one the factors are 1.

The integration is the thruster model's (exact valve lag, Heun on pressure and speed)
with the HPU's two states in the same Heun stages: ``kernel._supplied_rows``, a loop over
``chain.py``'s one definition of a thruster, compiled by numba when it is installed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from . import chain, kernel
from .model import (DEFAULT_STEP_S, CommandError, HydraulicThrusterModel, StateError,
                    ThrusterOutputs, ThrusterState, hold_advance_speed)
from .parameters import ParameterError, ThrusterParameters, _check_float, _check_keys, _param

__all__ = [
    'HPU_FAULTS',
    'HpuOutputs',
    'HpuParameters',
    'SuppliedThrusterModel',
    'SupplyState',
    'THRUSTER_FAULTS',
    'hpu_parameters_from_mapping',
]

_FLOAT64 = np.dtype(np.float64)
_FLOAT_ROWS, _FLAG_ROWS = kernel.FLOAT_ROWS, kernel.FLAG_ROWS
_HPU_FLOAT_ROWS, _HPU_FLAG_ROWS = kernel.HPU_FLOAT_ROWS, kernel.HPU_FLAG_ROWS


@dataclass(frozen=True)
class HpuParameters:
    """One hydraulic power unit: pump, compensator, relief valve and supply line."""

    rated_pressure_Pa: float = _param(
        'p_rated: the rated working pressure; flows "at rated pressure" refer to it.')
    pressure_setpoint_Pa: float = _param(
        'p_set: the compensator setting; the pump delivers nothing at or above it.')
    pump_max_flow_m3_per_s: float = _param(
        'Q_p,max: the pump\'s actual flow limit (after its volumetric efficiency).')
    compensator_band_Pa: float = _param(
        'dp_c: the pump is at full flow at p_set - dp_c and at none at p_set.')
    compensator_time_constant_s: float = _param(
        'tau_c: first-order lag of the delivered flow behind the compensator\'s target.')
    relief_pressure_Pa: float = _param(
        'Cracking pressure of the relief valve.')
    relief_flow_gain_m3_per_s_Pa: float = _param(
        'k_r: relief flow per pascal above the cracking pressure.')
    line_volume_m3: float = _param(
        'V_s: oil volume under supply pressure (pump outlet, manifold, hoses, accumulator).')
    line_bulk_modulus_Pa: float = _param(
        'beta_s: effective bulk modulus of that volume, hoses and air included.')
    other_demand_m3_per_s: float = _param(
        'Other consumers (manipulators, tools) at rated pressure, at start; settable later.',
        strict=False, default=0.0)
    name: str = field(default='hpu', metadata={'doc': 'A name for messages.'})

    @property
    def line_capacitance_m3_per_Pa(self) -> float:
        """Return V_s / beta_s, the supply line's hydraulic capacitance."""
        return self.line_volume_m3 / self.line_bulk_modulus_Pa


def hpu_parameters_from_mapping(mapping: Any, source: str = '<mapping>') -> HpuParameters:
    """Validate a mapping (e.g. the ``hpu:`` section of a layout) and build the parameters.

    Raises ParameterError naming the key and ``source``.
    """
    _check_keys(mapping, HpuParameters, source, 'hpu.')
    values: dict[str, Any] = {}
    for f in dataclasses.fields(HpuParameters):
        if 'minimum' in f.metadata and f.name in mapping:
            values[f.name] = _check_float(f'hpu.{f.name}', mapping[f.name], f, source)
    name = mapping.get('name', 'hpu')
    if not isinstance(name, str) or not name.strip():
        raise ParameterError(f'{source}: key "hpu.name" must be a non-empty string')
    params = HpuParameters(name=name, **values)
    for key in ('rated_pressure_Pa', 'pressure_setpoint_Pa', 'relief_pressure_Pa'):
        value = getattr(params, key)
        if not 1e5 <= value <= 1e9:
            raise ParameterError(f'{source}: key "hpu.{key}" = {value:g} Pa is outside '
                                 '1 bar .. 10 000 bar: expected pascals, e.g. 3.2e7 for 320 bar')
    if params.relief_pressure_Pa <= params.pressure_setpoint_Pa:
        raise ParameterError(f'{source}: hpu.relief_pressure_Pa must be above '
                             'hpu.pressure_setpoint_Pa, or the relief valve would hold the '
                             'pressure instead of the pump')
    if params.compensator_band_Pa >= params.pressure_setpoint_Pa:
        raise ParameterError(f'{source}: hpu.compensator_band_Pa must be smaller than '
                             'hpu.pressure_setpoint_Pa')
    return params


#: Per-thruster faults and their "no fault" values (``SuppliedThrusterModel.set_thruster_fault``).
THRUSTER_FAULTS = {
    'valve_gain_loss': 0.0,     # fraction 0..1 of the servo-valve gain K_sv (eq. 1) lost
    'spool_stuck_m': math.nan,  # the spool stays at this opening (m); NaN: free
    'leakage_factor': 1.0,      # >= 1: multiplies the leakage K_c + C_ic (eqs. 2-3)
    'efficiency_loss': 0.0,     # fraction 0..1 of the motor torque D_M p_L (eq. 5) lost
    'thrust_loss': 0.0,         # fraction 0..1 of the propeller thrust (eq. 7) lost
    'off': 0.0,                 # 1: the valve closes, whatever the command
}
#: Per-HPU faults and their "no fault" values (``SuppliedThrusterModel.set_hpu_fault``).
HPU_FAULTS = {
    'pump_flow_loss': 0.0,      # fraction 0..1 of the pump's maximum flow lost
    'pressure_setpoint_Pa': math.nan,  # another compensator setting; NaN: the parameter's
    'total_loss': 0.0,          # 1: the pump delivers nothing
    'line_leak_m3_per_s': 0.0,  # a leak to the return: this flow at rated pressure (orifice)
}


@dataclass
class SupplyState:
    """The continuous state of N thrusters and their G HPUs."""

    thrusters: ThrusterState
    supply_pressure_Pa: np.ndarray  #: p_s of each HPU, (G,)
    pump_flow_m3_s: np.ndarray      #: Q_p, the flow each pump delivers (compensator state), (G,)

    def copy(self) -> 'SupplyState':
        """Return an independent copy."""
        return SupplyState(self.thrusters.copy(), self.supply_pressure_Pa.copy(),
                           self.pump_flow_m3_s.copy())


@dataclass
class HpuOutputs:
    """What each of G HPUs does, SI units, arrays of shape (G,)."""

    supply_pressure_Pa: np.ndarray
    pump_flow_m3s: np.ndarray        #: delivered by the pump
    thruster_flow_m3s: np.ndarray    #: drawn by its thrusters, sum of sign(x_v) Q_L
    other_flow_m3s: np.ndarray       #: other consumers
    leak_flow_m3s: np.ndarray        #: line leak
    relief_flow_m3s: np.ndarray      #: through the relief valve
    pump_power_W: np.ndarray         #: p_s Q_p
    pump_saturated: np.ndarray       #: the compensator asks for the pump's whole (remaining) flow
    relief_open: np.ndarray


class SuppliedThrusterModel:
    """N thrusters fed by G HPUs: thruster i by HPU ``group[i]``; the step lives here.

    ``ideal[g]`` (default False) holds HPU g's supply at its rated pressure with no
    dynamics, the paper's constant-pressure source.  Controls and faults are arrays
    (``thruster_controls``, ``hpu_controls``) that every step reads, so they can change
    between steps; ``set_thruster_fault``, ``set_hpu_fault``, ``set_other_demand`` and
    ``clear_faults`` write them.
    """

    def __init__(self, parameters: ThrusterParameters | Sequence[ThrusterParameters],
                 hpus: HpuParameters | Sequence[HpuParameters], group=None,
                 ideal=None, compiled: bool | None = None, propeller=None) -> None:
        """Build the model; ``group`` (N,) maps thrusters to HPUs (default: all to HPU 0).

        ``propeller`` as for ``HydraulicThrusterModel``: a ``four_quadrant``
        ``FourQuadrantPropeller`` scales K_T and K_Q of eqs. (6)-(7) with the advance speed
        and the quadrant; None: the constant coefficients.
        """
        if compiled and not kernel.available():
            raise RuntimeError('the compiled kernel needs numba (and THRUSTER_SIM_NUMBA not 0)')
        self.thruster_model = HydraulicThrusterModel(parameters, compiled=False,
                                                     propeller=propeller)
        self.parameters = self.thruster_model.parameters
        self.count = n = self.thruster_model.count
        self.hpus: tuple[HpuParameters, ...] = (
            (hpus,) if isinstance(hpus, HpuParameters) else tuple(hpus))
        self.groups = g_count = len(self.hpus)
        if g_count == 0:
            raise ValueError('at least one HPU is needed')
        group = np.zeros(n, dtype=np.int64) if group is None else np.asarray(group)
        if group.shape != (n,) or not np.issubdtype(group.dtype, np.integer):
            raise ValueError(f'group must be {n} integers, got {group!r}')
        if group.size and (group.min() < 0 or group.max() >= g_count):
            raise ValueError(f'group indices must be in 0..{g_count - 1}')
        self.group = group.astype(np.int64)
        order = np.argsort(self.group, kind='stable')
        offsets = np.zeros(g_count + 1, dtype=np.int64)
        offsets[1:] = np.cumsum(np.bincount(self.group, minlength=g_count))
        self.compiled = kernel.available() if compiled is None else bool(compiled)
        self._kernel = kernel.supplied_step(self.compiled)

        tm = self.thruster_model
        rows_t = len(kernel.COEFFICIENTS)
        rows_s = rows_t + len(kernel.THRUSTER_SUPPLY_COEFFICIENTS)
        rows_c = rows_s + len(kernel.THRUSTER_CONTROLS)
        rows_h = len(kernel.HPU_COEFFICIENTS)
        rows_hc = rows_h + len(kernel.HPU_CONTROLS)
        #: Whether K_Q and K_T of eqs. (6)-(7) are scaled by the four-quadrant tables.
        self._four_quadrant = tm.four_quadrant
        if tm.four_quadrant:
            kq_table, kt_table = tm._kq_table, tm._kt_table      # padded to SCALE_ROWS
        else:
            kq_table = kt_table = kernel.constant_table(n)
        # One flat array for the loop: a (rows, N) thruster array, rows: coefficients,
        # supply coefficients, controls, decay, 9 scratch, V_A, the K_Q and the K_T scale
        # tables; then a (rows, G) HPU array.  The names below are views.
        table_row = kernel.SUPPLIED_TABLE_ROW
        rows = table_row + kq_table.shape[0] + kt_table.shape[0]
        self._data = np.zeros(rows * n + kernel.HPU_ROWS * g_count)
        self._tarr = self._data[:rows * n].reshape(rows, n)
        self._harr = self._data[rows * n:].reshape(kernel.HPU_ROWS, g_count)
        self._kq_table = self._tarr[table_row:table_row + kq_table.shape[0]]
        self._kt_table = self._tarr[table_row + kq_table.shape[0]:]
        self._kq_table[:], self._kt_table[:] = kq_table, kt_table
        # The loop's index: kernel.CALL_HEADER, then offsets and order.
        self._index = np.ascontiguousarray(np.concatenate(
            [[int(self._four_quadrant)], offsets, order]), dtype=np.int64)
        self._scratch = self._tarr[rows_c + 1:rows_c + 10]
        #: The advance speed V_A (m/s) the step holds (kernel row 32), set by ``step``.
        self._inflow = self._tarr[rows_c + 10]
        self._inflow_zero = True
        self._voltage_shape = (n,)
        #: The state arrays the last full check passed (x, p, w, p_s, Q_p), by identity.
        self._checked = ()
        self._coef = self._tarr[:rows_t]
        self._coef[:] = tm._kernel_coefficients
        self._supply = self._tarr[rows_t:rows_s]
        self._decay_row, self._decay_dt = self._tarr[rows_c], math.nan
        self._hcoef = self._harr[:rows_h]
        rated = np.array([h.rated_pressure_Pa for h in self.hpus])
        p_ref = np.array([p.supply_pressure_Pa for p in self.parameters])
        inv_s = np.array([p.oil_volume_m3 / (4.0 * p.oil_bulk_modulus_Pa)
                          for p in self.parameters])
        self._supply[:] = kernel.coefficient_array({
            'inv_stiffness': inv_s, 'supply_ratio': np.sqrt(rated[self.group] / p_ref)},
            kernel.THRUSTER_SUPPLY_COEFFICIENTS)
        self._hcoef[:] = kernel.coefficient_array(
            {name: np.array([value(h) for h in self.hpus]) for name, value in (
                ('line_stiffness', lambda h: 1.0 / h.line_capacitance_m3_per_Pa),
                ('rated_pressure', lambda h: h.rated_pressure_Pa),
                ('pump_max_flow', lambda h: h.pump_max_flow_m3_per_s),
                ('compensator_band', lambda h: h.compensator_band_Pa),
                ('compensator_tau', lambda h: h.compensator_time_constant_s),
                ('relief_pressure', lambda h: h.relief_pressure_Pa),
                ('relief_gain', lambda h: h.relief_flow_gain_m3_per_s_Pa))},
            kernel.HPU_COEFFICIENTS)
        #: Run-time controls the kernel reads, rows as kernel.THRUSTER_CONTROLS / HPU_CONTROLS.
        self.thruster_controls = self._tarr[rows_s:rows_c]
        self.hpu_controls = self._harr[rows_h:rows_hc]
        # outputs only (eq. 7): a damaged propeller; in the kernel's array, which does not
        # read it, for the vehicle's compiled loop (vehicle/coupling.py)
        self.thrust_factor = self._tarr[kernel.THRUST_FACTOR_ROW]
        self.thrust_factor[:] = 1.0
        self._thruster_faults = {k: np.full(n, v) for k, v in THRUSTER_FAULTS.items()}
        self._hpu_faults = {k: np.full(g_count, v) for k, v in HPU_FAULTS.items()}
        self._other_demand = np.array([h.other_demand_m3_per_s for h in self.hpus])
        self._ideal = np.zeros(g_count, dtype=bool) if ideal is None else np.broadcast_to(
            np.asarray(ideal, dtype=bool), (g_count,)).copy()
        self._apply_controls()
        #: Volumes (m^3) moved since construction, rows as kernel.TOTALS, per HPU.
        self.totals = self._harr[rows_hc:]
        self._outputs_call = kernel.outputs_loop(self.compiled)
        # The constant coefficients the outputs take (kernel.OUTPUT_COEFFICIENTS); 'rated' is
        # each thruster's own p_r, as ``supply_factors`` has it.
        self._outputs_coef = kernel.coefficient_array({
            'u_max': tm._u_max, 'amp_gain': tm._amp_gain, 'current_max': tm._current_max,
            'kq': tm._kq, 'kc': tm._kc, 'q_max': tm._q_max, 'dm': tm._dm, 'cic': tm._cic,
            'n_max_rpm': tm._n_max_rpm, 'thrust_per_w2': tm.thrust_per_w2,
            'torque_per_w2': tm.torque_per_w2,
            'rated': self._hcoef[1][self.group] / self._supply[1] ** 2},
            kernel.OUTPUT_COEFFICIENTS).reshape(-1)
        self._no_inflow = np.zeros(n)
        # the outputs' views of the flat arrays: the controls they read (rows of the thruster
        # array: leakage factor, efficiency, thrust factor), the HPUs', the tables
        self._flat_tarr, self._flat_harr = self._tarr.reshape(-1), self._harr.reshape(-1)
        self._kq_flat, self._kt_flat = self._kq_table.reshape(-1), self._kt_table.reshape(-1)
        # what every outputs call passes but the state, voltage and V_A, and its layout
        control_rows = tuple(row * n for row in (
            rows_s + kernel.THRUSTER_CONTROLS.index('leakage_factor'),
            rows_s + kernel.THRUSTER_CONTROLS.index('motor_efficiency'),
            kernel.THRUST_FACTOR_ROW))
        self._outputs_arguments = (
            self._outputs_coef, self._flat_tarr, *control_rows, self._flat_harr, self.group,
            self._kt_flat, self._kq_flat,
            chain.FOUR_QUADRANT if self._four_quadrant else chain.NO_SCALE, True)
        self._outputs_sizes = (_FLOAT_ROWS * n + _HPU_FLOAT_ROWS * g_count,
                               _FLAG_ROWS * n + _HPU_FLAG_ROWS * g_count)

    # -- controls and faults --------------------------------------------------------------

    def _apply_controls(self) -> None:
        tf, hf = self._thruster_faults, self._hpu_faults
        c = self.thruster_controls
        c[0] = 1.0 - tf['valve_gain_loss']
        stuck = ~np.isnan(tf['spool_stuck_m'])
        c[1] = stuck
        c[2] = np.where(stuck, tf['spool_stuck_m'], 0.0)
        c[3] = tf['leakage_factor']
        c[4] = 1.0 - tf['efficiency_loss']
        c[5] = tf['off']
        self.thrust_factor[:] = 1.0 - tf['thrust_loss']
        h = self.hpu_controls
        base = np.array([p.pressure_setpoint_Pa for p in self.hpus])
        h[0] = np.where(np.isnan(hf['pressure_setpoint_Pa']), base, hf['pressure_setpoint_Pa'])
        h[1] = np.where(hf['total_loss'] != 0.0, 0.0, (1.0 - hf['pump_flow_loss'])
                        * self._hcoef[2])
        h[2] = hf['line_leak_m3_per_s']
        h[3] = self._other_demand
        h[4] = self._ideal

    def set_thruster_fault(self, index: int, kind: str, value: float = 1.0) -> None:
        """Set a fault of thruster ``index`` (a key of THRUSTER_FAULTS); takes effect next step.

        ``spool_stuck_m`` NaN frees the spool.
        """
        if kind == 'spool_stuck_m' and isinstance(value, float) and math.isnan(value):
            self._check(kind, THRUSTER_FAULTS, index, self.count, 0.0)
            self._thruster_faults[kind][index] = math.nan
            self._apply_controls()
            return
        limits = {'valve_gain_loss': (0.0, 1.0), 'efficiency_loss': (0.0, 1.0),
                  'thrust_loss': (0.0, 1.0), 'leakage_factor': (1.0, 1e6), 'off': (0.0, 1.0)}
        self._check(kind, THRUSTER_FAULTS, index, self.count, value)
        if kind == 'spool_stuck_m':
            limit = self.parameters[index].spool_travel_limit_m
            if not abs(value) <= limit:
                raise ValueError(f'spool_stuck_m must be within +/-{limit:g} m, got {value!r}')
        else:
            low, high = limits[kind]
            if not low <= value <= high:
                raise ValueError(f'{kind} must be within {low:g}..{high:g}, got {value!r}')
        self._thruster_faults[kind][index] = float(value)
        self._apply_controls()

    def set_hpu_fault(self, group: int, kind: str, value: float = 1.0) -> None:
        """Set a fault of HPU ``group`` (a key of HPU_FAULTS); takes effect next step."""
        self._check(kind, HPU_FAULTS, group, self.groups, value)
        if kind in ('pump_flow_loss', 'total_loss') and not 0.0 <= value <= 1.0:
            raise ValueError(f'{kind} must be within 0..1, got {value!r}')
        if kind == 'pressure_setpoint_Pa' and not (
                self.hpus[group].compensator_band_Pa < value <= 1e9):
            raise ValueError(f'pressure_setpoint_Pa must be above the compensator band and '
                             f'at most 1e9 Pa, got {value!r}')
        if kind == 'line_leak_m3_per_s' and not value >= 0.0:
            raise ValueError(f'line_leak_m3_per_s must be >= 0, got {value!r}')
        self._hpu_faults[kind][group] = float(value)
        self._apply_controls()

    def set_other_demand(self, group: int, flow_m3_per_s: float) -> None:
        """Set the other consumers' flow demand (at rated pressure) on HPU ``group``."""
        self._check('other_demand', {'other_demand': 0.0}, group, self.groups, flow_m3_per_s)
        if not flow_m3_per_s >= 0.0:
            raise ValueError(f'other demand must be >= 0, got {flow_m3_per_s!r}')
        self._other_demand[group] = float(flow_m3_per_s)
        self._apply_controls()

    def clear_faults(self, thrusters=None, hpus=None) -> None:
        """Clear the faults of the given thruster and HPU indices (None: all of them)."""
        for faults, defaults, chosen in ((self._thruster_faults, THRUSTER_FAULTS, thrusters),
                                         (self._hpu_faults, HPU_FAULTS, hpus)):
            where = slice(None) if chosen is None else np.atleast_1d(chosen)
            for kind, default in defaults.items():
                faults[kind][where] = default
        self._apply_controls()

    def faults(self) -> dict[str, dict[str, np.ndarray]]:
        """Return copies of the fault arrays, by kind, for thrusters and HPUs."""
        return {'thrusters': {k: v.copy() for k, v in self._thruster_faults.items()},
                'hpus': {k: v.copy() for k, v in self._hpu_faults.items()}}

    @staticmethod
    def _check(kind: str, known: Mapping, index: int, count: int, value: float) -> None:
        if kind not in known:
            raise ValueError(f'unknown fault {kind!r}; known: {", ".join(known)}')
        if not 0 <= index < count:
            raise IndexError(f'no index {index} (0..{count - 1})')
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                not math.isfinite(value)):
            raise ValueError(f'{kind} must be a finite number, got {value!r}')

    # -- state ----------------------------------------------------------------------------

    def initial_state(self) -> SupplyState:
        """Thrusters at rest, each HPU running at its no-load steady state."""
        pressure = self.hpu_controls[0].copy()
        rated = self._hcoef[1]
        pressure = np.where(self._ideal, rated, pressure)
        # With other consumers at start, settle the pump on them (a few steps of the
        # compensator characteristic would do the same; the root is closed form enough).
        from .steady_state import supplied_steady_state
        thrusters = ThrusterState.at_rest(self.count)
        state = SupplyState(thrusters, pressure, np.zeros(self.groups))
        if np.any(self._other_demand > 0.0) or np.any(self.hpu_controls[2] > 0.0):
            steady = supplied_steady_state(self, np.zeros(self.count))[0]
            state.supply_pressure_Pa[:] = steady.supply_pressure_Pa
            state.pump_flow_m3_s[:] = steady.pump_flow_m3_s
        return state

    def held_elsewhere(self) -> None:
        """The loop's V_A row was written by another loop (``vehicle.coupling``): the next
        step writes its own."""
        self._inflow_zero = False

    def _decay(self, dt: float) -> np.ndarray:
        """Return e^(-dt/tau) of the valve lag (eq. 1), held in the kernel's array."""
        if dt != self._decay_dt:
            self._decay_row[:] = np.exp(-dt / self.thruster_model._tau)
            self._decay_dt = dt
        return self._decay_row

    # -- step -----------------------------------------------------------------------------

    @property
    def four_quadrant(self) -> bool:
        """Whether the four-quadrant propeller scales eqs. (6)-(7)."""
        return self.thruster_model.four_quadrant

    def step(self, state: SupplyState, voltage_V, dt_s: float = DEFAULT_STEP_S,
             substeps: int = 1, inflow_speed_m_s=None) -> SupplyState:
        """Advance thrusters and HPUs in place by ``substeps`` steps of ``dt_s``.

        ``voltage_V`` of shape (k, N) gives one voltage per step for k steps;
        ``inflow_speed_m_s`` (N,), the advance speed V_A held over the call (None: 0).  Bad
        commands raise CommandError and bad states StateError, leaving the state as it was.
        """
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise CommandError(f'dt_s must be a positive finite number, got {dt_s!r}')
        inflow = (None if inflow_speed_m_s is None else
                  self.thruster_model._vector(inflow_speed_m_s, 'inflow_speed_m_s'))
        t = state.thrusters
        held = (t.spool_position_m, t.load_pressure_Pa, t.shaft_speed_rad_s,
                state.supply_pressure_Pa, state.pump_flow_m3_s)
        # The arrays the last check passed are not checked again: the compiled kernel's
        # signature refuses one changed in place since (TypeError, handled below).
        checked = self._checked
        if not (checked and held[0] is checked[0] and held[1] is checked[1]
                and held[2] is checked[2] and held[3] is checked[3] and held[4] is checked[4]):
            self._check_state(held)
        v = voltage_V
        if type(v) is np.ndarray and v.dtype is _FLOAT64 and v.shape == self._voltage_shape:
            # a float64 (N,) voltage as it is: the loop refuses a non-finite one before any
            # step, and the compiled one a strided one by its signature (TypeError, before it
            # runs)
            flat, repeat = v, int(substeps)
        else:
            voltages = np.ascontiguousarray(
                self.thruster_model._vector(voltage_V, 'voltage_V', rows=True))
            repeat = int(substeps) if voltages.ndim == 1 else 1
            flat = voltages.reshape(-1)
        hold_advance_speed(self, inflow)
        dt = float(dt_s)
        if dt != self._decay_dt:
            self._decay(dt)
        try:
            finite = self._kernel(*held, flat, repeat, dt, self._data, self._index)
        except TypeError:
            # The compiled loop takes contiguous arrays only (its signature is checked before
            # it runs, so nothing was changed): strided ones are copied in and back.
            self._checked = ()
            self._check_state(held)
            work = [np.ascontiguousarray(a) for a in (*held, flat)]
            finite = self._kernel(*work[:5], work[5], repeat, dt, self._data, self._index)
            for array, result in zip(held, work):
                if array is not result:
                    array[...] = result
        if not finite:      # nothing was stepped: say which voltages
            self.thruster_model._vector(voltage_V, 'voltage_V', rows=True)
            raise CommandError('voltage_V is not finite')
        return state

    def _check_state(self, held) -> None:
        """Raise StateError unless ``held`` (x, p, w, p_s, Q_p) are float64 arrays of the
        model's shapes; remember them when they are contiguous (checked by identity then)."""
        x, p, w, ps, qc = held
        n, g = (self.count,), (self.groups,)
        if not (getattr(x, 'shape', None) == getattr(p, 'shape', None)
                == getattr(w, 'shape', None) == n
                and getattr(ps, 'shape', None) == getattr(qc, 'shape', None) == g):
            raise StateError(f'the state must hold thruster arrays of shape {n} '
                             f'and HPU arrays of shape {g}')
        if not (x.dtype == p.dtype == w.dtype == ps.dtype == qc.dtype == _FLOAT64):
            raise StateError('the state must hold float64 arrays (results are stored in place)')
        if self.compiled and all(a.flags.c_contiguous and a.flags.writeable for a in held):
            self._checked = tuple(held)

    def step_supply(self, state: SupplyState, thruster_flow_m3_s, dt_s: float = DEFAULT_STEP_S,
                    substeps: int = 1) -> SupplyState:
        """Advance only the HPUs, (H1)-(H2), with their thrusters' draw given and held.

        For thrusters stepped elsewhere (other processes): ``thruster_flow_m3_s`` (G,) is
        what each HPU's thrusters draw; the thruster states are not touched.  Heun, as in
        ``step``; an ideal HPU keeps its pressure.
        """
        cl, rated, qp_max, band, tau_c, p_relief, k_relief = self._hcoef
        p_set, cap, leak, demand, ideal = self.hpu_controls
        ideal = ideal != 0.0
        draw = np.broadcast_to(np.asarray(thruster_flow_m3_s, dtype=float), (self.groups,))
        ps, qc = state.supply_pressure_Pa, state.pump_flow_m3_s
        h = float(dt_s)

        def rates(pressure, pump):
            orifice = (demand + leak) * np.sqrt(np.maximum(pressure, 0.0) / rated)
            relief = k_relief * np.maximum(pressure - p_relief, 0.0)
            target = np.minimum(np.maximum(qp_max * (p_set - pressure) / band, 0.0), cap)
            return cl * (pump - draw - orifice - relief), (target - pump) / tau_c

        for _ in range(int(substeps)):
            rp1, rq1 = rates(ps, qc)
            ps1, qc1 = np.maximum(ps + h * rp1, 0.0), qc + h * rq1
            rp2, rq2 = rates(ps1, qc1)
            ps[:] = np.where(ideal, ps, np.maximum(ps + 0.5 * h * (rp1 + rp2), 0.0))
            qc[:] = np.where(ideal, qc, qc + 0.5 * h * (rq1 + rq2))
        return state

    # -- outputs --------------------------------------------------------------------------

    def supply_factors(self, supply_pressure_Pa) -> tuple[np.ndarray, np.ndarray]:
        """Return per thruster sqrt(p_s / p_r) and sqrt(p_r / p_s) (0 without supply)."""
        ps = np.asarray(supply_pressure_Pa, dtype=float)[self.group]
        rated = self._hcoef[1][self.group] / self._supply[1] ** 2  # the thruster's own p_r
        positive = ps > 0.0
        safe = np.where(positive, ps, 1.0)
        return (np.where(positive, np.sqrt(safe / rated), 0.0),
                np.where(positive, np.sqrt(rated / safe), 0.0))

    def propeller_loads(self, state: SupplyState, inflow_speed_m_s=None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Return (thrust T (eq. 7), propeller torque M (eq. 6)) of the state at V_A, (N,) each.

        The same numbers as ``outputs``' thrust_N and m_prop_Nm, for the vehicle coupling.
        """
        outputs, _ = self.outputs(state, self._no_inflow, inflow_speed_m_s)
        return outputs.thrust_N, outputs.m_prop_Nm

    def outputs(self, state: SupplyState, voltage_V, inflow_speed_m_s=None
                ) -> tuple[ThrusterOutputs, HpuOutputs]:
        """Return every quantity of the thrusters' chain and of the HPUs for the state.

        ``inflow_speed_m_s`` (N,): the advance speed V_A of eqs. (6)-(7) (None: 0).  One call
        of ``kernel._outputs`` (compiled with the step, or plain Python likewise).
        """
        n, g = self.count, self.groups
        v = voltage_V
        if not (type(v) is np.ndarray and v.dtype is _FLOAT64 and v.shape == self._voltage_shape
                and v.flags.c_contiguous):
            v = np.ascontiguousarray(self.thruster_model._vector(voltage_V, 'voltage_V'))
        if inflow_speed_m_s is None:
            inflow = self._no_inflow
        else:
            inflow = np.ascontiguousarray(
                self.thruster_model._vector(inflow_speed_m_s, 'inflow_speed_m_s'))
        t = state.thrusters
        held = [t.spool_position_m, t.load_pressure_Pa, t.shaft_speed_rad_s,
                state.supply_pressure_Pa, state.pump_flow_m3_s]
        values = np.empty(self._outputs_sizes[0])
        flags = np.empty(self._outputs_sizes[1], dtype=bool)
        rest = (*self._outputs_arguments, values, flags)
        try:
            status = self._outputs_call(*held, v, inflow, *rest)
        except TypeError:
            # the signature takes contiguous float64 arrays only (checked before it runs)
            status = self._outputs_call(*[np.ascontiguousarray(a, dtype=float) for a in held],
                                        v, inflow, *rest)
        if status == 1:
            self.thruster_model._vector(voltage_V, 'voltage_V')
            raise CommandError('voltage_V is not finite')
        if status:
            raise StateError(f'the state must hold thruster arrays of shape ({n},) '
                             f'and HPU arrays of shape ({g},)')
        rows = values[:_FLOAT_ROWS * n].reshape(_FLOAT_ROWS, n)
        bits = flags[:_FLAG_ROWS * n].reshape(_FLAG_ROWS, n)
        hpu = values[_FLOAT_ROWS * n:].reshape(_HPU_FLOAT_ROWS, g)
        hpu_bits = flags[_FLAG_ROWS * n:].reshape(_HPU_FLAG_ROWS, g)
        return ThrusterOutputs(*rows, *bits), HpuOutputs(*hpu, *hpu_bits)

    def hpu_flows(self, supply_pressure_Pa, pump_flow_m3_s) -> dict[str, np.ndarray]:
        """Return each HPU's pump, compensator target, other, leak and relief flows (m^3/s)."""
        ps = np.asarray(supply_pressure_Pa, dtype=float)
        cl, rated, qp_max, band, tau_c, p_relief, k_relief = self._hcoef
        p_set, cap, leak, demand, ideal = self.hpu_controls
        live = ideal == 0.0
        sq = np.sqrt(np.maximum(ps, 0.0) / rated)
        return {'pump': np.asarray(pump_flow_m3_s, dtype=float).copy(),
                'target': np.minimum(np.maximum(qp_max * (p_set - ps) / band, 0.0), cap),
                'other': np.where(live, demand * sq, 0.0),
                'leak': np.where(live, leak * sq, 0.0),
                'relief': np.where(live, k_relief * np.maximum(ps - p_relief, 0.0), 0.0)}
