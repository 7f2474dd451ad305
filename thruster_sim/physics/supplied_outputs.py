"""The compiled form of ``SuppliedThrusterModel.outputs``: one loop over thrusters and HPUs.

``hpu.SuppliedThrusterModel.outputs`` in numpy is the reference; this loop does the same
operations in the same order on each element (eqs. 1-7, 10-11 and the HPU flows of
``docs/HPU.md``), so that both give the same bits.  At N = 8 the numpy form's cost is its
few dozen array calls, not the arithmetic; here the whole evaluation is one call.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from . import kernel

__all__ = ['COEFFICIENTS', 'FLOAT_ROWS', 'FLAG_ROWS', 'HPU_FLOAT_ROWS', 'HPU_FLAG_ROWS',
           'outputs_kernel']

#: Rows of the (len, N) coefficient array the loop takes.
COEFFICIENTS = ('u_max', 'amp_gain', 'current_max', 'kq', 'kc', 'q_max', 'dm', 'cic',
                'n_max_rpm', 'thrust_per_w2', 'torque_per_w2', 'rated')
#: Rows of the thruster results (N each), then of the HPU results (G each), in the float
#: buffer; the flags likewise in the boolean buffer.
FLOAT_ROWS = ('u_v_V', 'i_v_A', 'x_v_m', 'q_valve_m3s', 'q_motor_m3s', 'p_load_Pa',
              'm_motor_Nm', 'omega_rads', 'n_rpm', 'm_prop_Nm', 'thrust_N')
FLAG_ROWS = ('voltage_limited', 'current_limited', 'flow_limited', 'pressure_limited',
             'speed_limited')
HPU_FLOAT_ROWS = ('supply_pressure_Pa', 'pump_flow_m3s', 'thruster_flow_m3s', 'other_flow_m3s',
                  'leak_flow_m3s', 'relief_flow_m3s', 'pump_power_W')
HPU_FLAG_ROWS = ('pump_saturated', 'relief_open')

_RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
# np.maximum(a, b) and np.minimum(a, b) give b when a == b (so -0.0 and 0.0 differ): the
# limits below are written as ``a if a > b else b`` and ``a if a < b else b`` to match.
_TWO_PI = 2.0 * math.pi


def _scale(wi, va, table, i):  # pragma: no cover - compiled
    """K(J)/K(0) of thruster i: propeller_4q.quadrant_scale's operations, in its order."""
    n = wi / _TWO_PI
    forward = n >= 0.0
    along = va if forward else -va
    n_abs = abs(n)
    if n_abs > 0.0:
        j = along / (n_abs * table[0, i])
    else:
        j = np.inf if along > 0.0 else 0.0
    j = j if j > 0.0 else 0.0
    j = j if j < table[1, i] else table[1, i]
    scale = table[table.shape[0] - 1, i]
    for row in range(table.shape[0] - 2, 2, -1):
        scale = scale * j + table[row, i]
    return scale if forward else scale * table[2, i]


def _outputs(x, lp, w, ps, qc, raw, inflow, coef, thrust_factor, controls, hcoef, hcontrols,
             group, kt_table, kq_table, four_quadrant, values, flags):  # pragma: no cover
    """Fill ``values`` (11 N + 7 G) and ``flags`` (5 N + 2 G) as FLOAT_ROWS ... HPU_FLAG_ROWS.

    Returns 0, or (nothing written) 1 when a voltage is not finite, 2 when an array's
    length is not the model's.
    """
    n, g = coef.shape[1], hcoef.shape[1]
    if not (x.shape[0] == lp.shape[0] == w.shape[0] == raw.shape[0] == inflow.shape[0]
            == group.shape[0] == n and ps.shape[0] == qc.shape[0] == g
            and values.shape[0] == 11 * n + 7 * g and flags.shape[0] == 5 * n + 2 * g):
        return 2
    for i in range(n):
        if not math.isfinite(raw[i]):
            return 1
    for k in range(g):
        values[11 * n + 2 * g + k] = 0.0
    for i in range(n):
        u_max, current_max, q_max = coef[0, i], coef[2, i], coef[5, i]
        u = raw[i] if raw[i] > -u_max else -u_max
        u = u if u < u_max else u_max
        current_raw = coef[1, i] * u
        current = current_raw if current_raw > -current_max else -current_max
        current = current if current < current_max else current_max
        gi = group[i]
        ps_t = ps[gi]
        p = lp[i] if lp[i] > -ps_t else -ps_t
        p = p if p < ps_t else ps_t
        if ps_t > 0.0:
            r = math.sqrt(ps_t / coef[11, i])
            ri = math.sqrt(coef[11, i] / ps_t)
        else:
            r = 0.0
            ri = 0.0
        xi, wi = x[i], w[i]
        q_raw = coef[3, i] * xi * r - coef[4, i] * p * ri
        q_valve = q_raw if q_raw > -q_max else -q_max
        q_valve = q_valve if q_valve < q_max else q_max
        cic = coef[7, i] + (controls[3, i] - 1.0) * (coef[4, i] + coef[7, i])
        q_motor = coef[6, i] * wi + cic * p
        if (p >= ps_t and q_valve > q_motor) or (p <= -ps_t and q_valve < q_motor):
            q_valve = q_motor
        wa = wi * abs(wi)
        thrust = thrust_factor[i] * coef[9, i] * wa
        m_prop = coef[10, i] * wa
        if four_quadrant:
            thrust = thrust * _scale(wi, inflow[i], kt_table, i)
            m_prop = m_prop * _scale(wi, inflow[i], kq_table, i)
        n_rpm = wi * _RPM_PER_RAD_S
        values[i] = u
        values[n + i] = current
        values[2 * n + i] = xi
        values[3 * n + i] = q_valve
        values[4 * n + i] = q_motor
        values[5 * n + i] = p
        values[6 * n + i] = controls[4, i] * coef[6, i] * p
        values[7 * n + i] = wi
        values[8 * n + i] = n_rpm
        values[9 * n + i] = m_prop
        values[10 * n + i] = thrust
        flags[i] = abs(raw[i]) > u_max
        flags[n + i] = abs(current_raw) > current_max
        flags[2 * n + i] = abs(q_raw) >= q_max
        flags[3 * n + i] = abs(p) >= ps_t
        flags[4 * n + i] = abs(n_rpm) > coef[8, i]
        sign = 1.0 if xi > 0.0 else (-1.0 if xi < 0.0 else (0.0 if xi == 0.0 else xi))
        values[11 * n + 2 * g + gi] += sign * q_valve
    base = 11 * n
    for k in range(g):
        p_s = ps[k]
        ideal = hcontrols[4, k] != 0.0
        rated, qp_max, band = hcoef[1, k], hcoef[2, k], hcoef[3, k]
        p_relief, k_relief = hcoef[5, k], hcoef[6, k]
        p_set, cap, leak, demand = hcontrols[0, k], hcontrols[1, k], hcontrols[2, k], \
            hcontrols[3, k]
        draw = values[base + 2 * g + k]
        sq = math.sqrt((p_s if p_s > 0.0 else 0.0) / rated)
        target = qp_max * (p_set - p_s) / band
        target = target if target > 0.0 else 0.0
        target = target if target < cap else cap
        pump = draw if ideal else qc[k]
        values[base + k] = p_s
        values[base + g + k] = pump
        values[base + 3 * g + k] = 0.0 if ideal else demand * sq
        values[base + 4 * g + k] = 0.0 if ideal else leak * sq
        above = p_s - p_relief
        values[base + 5 * g + k] = 0.0 if ideal else k_relief * (above if above > 0.0 else 0.0)
        values[base + 6 * g + k] = p_s * pump
        flags[5 * n + k] = (not ideal) and target >= cap
        flags[5 * n + g + k] = (not ideal) and p_s > p_relief
    return 0


@functools.cache
def outputs_kernel():
    """Return the compiled ``_outputs`` (compiled on first use), or None without numba."""
    return _compile()


def _compile():
    scale = kernel.compile_loop(_scale, lambda nb: nb.float64(
        nb.float64, nb.float64, nb.float64[:, ::1], nb.int64))
    if scale is None:
        return None
    # The loop calls the scale by its global name: numba resolves it to the compiled one.
    globals()['_scale'] = scale

    def signature(nb):
        # An explicit signature: a call with other types raises TypeError before it runs.
        vector, matrix = nb.float64[::1], nb.float64[:, ::1]
        return nb.int64(vector, vector, vector, vector, vector, vector, vector, matrix,
                          vector, matrix, matrix, matrix, nb.int64[::1], matrix, matrix,
                          nb.boolean, vector, nb.boolean[::1])
    return kernel.compile_loop(_outputs, signature)
