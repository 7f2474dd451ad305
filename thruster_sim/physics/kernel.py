"""The inner loop of ``HydraulicThrusterModel.step`` compiled with numba, when numba is installed.

Why it exists: for a fleet-sized N the numpy step costs about 40 array
operations per 1 ms step at ~0.4 us each, whatever N, so 8 thrusters cannot run
much faster than ~50x real time or ~3x ``solve_ivp`` (docs/BENCHMARKS.md).
This module is the same arithmetic as the numpy path, written as a scalar loop
over thrusters and steps, and compiled once (cached on disk) with numba.  The
numpy path in ``model.py`` stays the reference: the test suite checks that both
agree to rounding, and the model falls back to it without numba, or with
``THRUSTER_SIM_NUMBA=0`` in the environment.

Equations as in ``model.py``: amplifier and spool clamps (eqs. 10, 11, 1), the
exact valve lag, Heun's method on eqs. (2)-(6) with the flow limit and the
supply-pressure clamp (solving steps 6 and 9) at every stage.

``_coupled_steps`` is the same for thrusters fed by hydraulic power units (``hpu.py``,
docs/HPU.md): HPU by HPU, step by step, its thrusters and its supply line in the same Heun
stages, K_Q scaled by the four-quadrant factor at each thruster's advance speed;
``SuppliedThrusterModel`` calls it through ``supplied_kernel`` and keeps the numpy
reference of it; ``vehicle.coupling`` inlines its rows (``_coupled_rows``) and runs them once
a vehicle step, with the thrusts and torques of eqs. (6)-(7) summed for the vehicle's mean
wrench.  Every loop takes one Heun stage of a thruster from ``_heun_stage``.
"""

from __future__ import annotations

import functools
import math
import os

import numpy as np

from .. import numba_cache

_TWO_PI = 2.0 * math.pi

__all__ = ['CALL_HEADER', 'COEFFICIENTS', 'HPU_COEFFICIENTS', 'HPU_CONTROLS', 'HPU_ROWS',
           'THRUSTER_CONTROLS', 'THRUSTER_SUPPLY_COEFFICIENTS', 'TOTALS', 'available',
           'clear_stale_cache', 'coefficient_array', 'constant_table', 'coupled_kernel',
           'four_quadrant_kernel', 'step_kernel', 'supplied_kernel']

#: Rows of the coefficient array ``step_kernel`` takes, in order (each of shape (N,)).
COEFFICIENTS = (
    'u_max',        # |u_v| limit, eq. (11) (V)
    'amp_gain',     # K1 of eq. (10) (A/V)
    'current_max',  # amplifier saturation (A)
    'valve_gain',   # K_sv of eq. (1) (m/A)
    'spool_max',    # spool travel limit (m)
    'g_kq',         # 4 beta_e / V_t * K_q   (eqs. 2-3)
    'g_kc',         # 4 beta_e / V_t * K_c
    'g_qmax',       # 4 beta_e / V_t * Q_max (the motor's maximum flow)
    'g_dm',         # 4 beta_e / V_t * D_M
    'g_cic',        # 4 beta_e / V_t * C_ic
    'p_max',        # supply pressure p_r (Pa)
    'a_p',          # D_M / J        (eq. 4)
    'a_b',          # B_M / J
    'a_q',          # K_Q rho D^5 / (4 pi^2 J)  (eq. 6 with n = omega / 2 pi)
)


def _heun_stage(gx, kc_p, p, w, ps, qmax, dm, cic, ap, ab, load,
                supplied):  # pragma: no cover - compiled, inlined
    """One Heun stage of one thruster: (Q_L, dp/dt, domega/dt), both slopes scaled (eqs. 2-6).

    ``gx``, ``kc_p``: the two terms of eq. (2), K_q x_v and K_c p_L, times the stiffness
    4 beta_e / V_t (and the supply's orifice factors); ``load``: |omega| a_q times any
    K_Q(J)/K_Q(0) (eq. 6).  ``supplied`` (a constant at each call site): the thruster is fed
    at ``ps`` by an HPU, where a motor circuit at the supply takes no flow beyond the
    motor's; otherwise the supply clamp is the caller's.  The sum of eq. (3) is taken in
    each numpy reference's order (``HydraulicThrusterModel._rhs``,
    ``SuppliedThrusterModel._numpy_steps``), which rounds differently.
    """
    q = min(max(gx - kc_p, -qmax), qmax)
    if supplied:
        m = dm * w + cic * p
        if (p >= ps and q > m) or (p <= -ps and q < m):
            # at the supply: no drop across the valve, no flow beyond the motor's
            q = m
        dp = q - m
    else:
        dp = q - dm * w - cic * p
    return q, dp, ap * p - (load + ab) * w


def _step_loop(x, p, w, voltages, repeat, coef, decay, h):  # pragma: no cover - compiled
    """Advance x, p, w (N,) in place: row k of ``voltages`` (K, N) is held for ``repeat`` steps.

    Returns False, with nothing changed, when a voltage is NaN or infinite (True when done).
    """
    for row in range(voltages.shape[0]):
        for i in range(voltages.shape[1]):
            if not np.isfinite(voltages[row, i]):
                return False
    u_max, amp_gain, current_max = coef[0], coef[1], coef[2]
    valve_gain, spool_max = coef[3], coef[4]
    g_kq, g_kc, g_qmax, g_dm, g_cic = coef[5], coef[6], coef[7], coef[8], coef[9]
    p_max, a_p, a_b, a_q = coef[10], coef[11], coef[12], coef[13]
    half_h = 0.5 * h
    for i in range(x.shape[0]):
        xi, pi, wi, di = x[i], p[i], w[i], decay[i]
        kq, kc, qmax, dm, cic = g_kq[i], g_kc[i], g_qmax[i], g_dm[i], g_cic[i]
        pmax, ap, ab, aq = p_max[i], a_p[i], a_b[i], a_q[i]
        gx_now = kq * xi
        for row in range(voltages.shape[0]):
            # eqs. (11), (10), (1): the spool opening the held voltage settles to
            u = min(max(voltages[row, i], -u_max[i]), u_max[i])
            current = min(max(amp_gain[i] * u, -current_max[i]), current_max[i])
            target = min(max(valve_gain[i] * current, -spool_max[i]), spool_max[i])
            for _ in range(repeat):
                # valve lag, exact for a held command
                x_next = (xi - target) * di + target
                gx_next = kq * x_next
                # Heun predictor: slope at the start (eqs. 2-6, flow limit)
                _, k1p, k1w = _heun_stage(gx_now, kc * pi, pi, wi, pmax, qmax, dm, cic, ap,
                                          ab, abs(wi) * aq, False)
                p1 = min(max(k1p * h + pi, -pmax), pmax)
                w1 = k1w * h + wi
                # corrector: mean of the start and end slopes
                _, k2p, k2w = _heun_stage(gx_next, kc * p1, p1, w1, pmax, qmax, dm, cic, ap,
                                          ab, abs(w1) * aq, False)
                pi = min(max(pi + (k1p + k2p) * half_h, -pmax), pmax)  # solving step 9
                wi = wi + (k1w + k2w) * half_h
                xi, gx_now = x_next, gx_next
        x[i], p[i], w[i] = xi, pi, wi
    return True


def _quadrant_scale(wi, va, table, i):  # pragma: no cover - compiled
    """K_Q(J)/K_Q(0) of thruster i (propeller_4q.quadrant_scale, the same operations)."""
    n = wi / _TWO_PI
    forward = n >= 0.0
    along = va if forward else -va
    n_abs = abs(n)
    if n_abs > 0.0:
        j = along / (n_abs * table[0, i])
    else:
        j = np.inf if along > 0.0 else 0.0
    j = min(max(j, 0.0), table[1, i])
    scale = table[table.shape[0] - 1, i]
    for row in range(table.shape[0] - 2, 2, -1):
        scale = scale * j + table[row, i]
    return scale if forward else scale * table[2, i]


def _propeller_loads(w, va, thrust_per_w2, torque_per_w2, kt_table, kq_table,
                     i):  # pragma: no cover - compiled, inlined
    """(thrust T, propeller torque M) of thruster i at shaft speed w and V_A va (eqs. 6-7).

    ``*_per_w2``: the coefficient of omega |omega|; the tables as ``scale_table`` (K_T, K_Q).
    """
    wa = w * abs(w)
    return (thrust_per_w2 * wa * _quadrant_scale(w, va, kt_table, i),
            torque_per_w2 * wa * _quadrant_scale(w, va, kq_table, i))


def _step_loop_4q(x, p, w, voltages, repeat, coef, decay, h, inflow,
                  table):  # pragma: no cover - compiled
    """``_step_loop`` with the four-quadrant propeller torque of eq. (6) at V_A = inflow (N,).

    ``table`` is ``FourQuadrantPropeller.scale_table('torque')``: K_Q is scaled by
    K_Q(J)/K_Q(0) at each Heun stage's shaft speed.
    """
    u_max, amp_gain, current_max = coef[0], coef[1], coef[2]
    valve_gain, spool_max = coef[3], coef[4]
    g_kq, g_kc, g_qmax, g_dm, g_cic = coef[5], coef[6], coef[7], coef[8], coef[9]
    p_max, a_p, a_b, a_q = coef[10], coef[11], coef[12], coef[13]
    half_h = 0.5 * h
    for i in range(x.shape[0]):
        xi, pi, wi, di, va = x[i], p[i], w[i], decay[i], inflow[i]
        kq, kc, qmax, dm, cic = g_kq[i], g_kc[i], g_qmax[i], g_dm[i], g_cic[i]
        pmax, ap, ab, aq = p_max[i], a_p[i], a_b[i], a_q[i]
        gx_now = kq * xi
        for row in range(voltages.shape[0]):
            u = min(max(voltages[row, i], -u_max[i]), u_max[i])
            current = min(max(amp_gain[i] * u, -current_max[i]), current_max[i])
            target = min(max(valve_gain[i] * current, -spool_max[i]), spool_max[i])
            for _ in range(repeat):
                x_next = (xi - target) * di + target
                gx_next = kq * x_next
                _, k1p, k1w = _heun_stage(gx_now, kc * pi, pi, wi, pmax, qmax, dm, cic, ap,
                                          ab, abs(wi) * aq * _quadrant_scale(wi, va, table, i),
                                          False)
                p1 = min(max(k1p * h + pi, -pmax), pmax)
                w1 = k1w * h + wi
                _, k2p, k2w = _heun_stage(gx_next, kc * p1, p1, w1, pmax, qmax, dm, cic, ap,
                                          ab, abs(w1) * aq * _quadrant_scale(w1, va, table, i),
                                          False)
                pi = min(max(pi + (k1p + k2p) * half_h, -pmax), pmax)
                wi = wi + (k1w + k2w) * half_h
                xi, gx_now = x_next, gx_next
        x[i], p[i], w[i] = xi, pi, wi


#: Rows of the per-thruster supply coefficients the coupled kernel takes besides COEFFICIENTS.
THRUSTER_SUPPLY_COEFFICIENTS = (
    'inv_stiffness',  # V_t / (4 beta_e): scaled flow -> m^3/s (eq. 3)
    'supply_ratio',   # sqrt(p_rated of the HPU / p_r of the thruster's eq. 2 calibration)
)
#: Rows of the per-thruster run-time controls (faults), read at every call.
THRUSTER_CONTROLS = (
    'valve_gain_factor',   # 1 - servo-valve gain loss (multiplies K_sv of eq. 1)
    'spool_stuck',         # 1: the spool stays at stuck_position_m whatever the command
    'stuck_position_m',
    'leakage_factor',      # multiplies the leakage K_c + C_ic; the increase acts as C_ic
    'motor_efficiency',    # multiplies the motor torque D_M p_L (eq. 5)
    'thruster_off',        # 1: the valve closes (spool target 0)
)
#: Rows of the per-HPU coefficients.
HPU_COEFFICIENTS = (
    'line_stiffness',      # beta_s / V_s (Pa per m^3)
    'rated_pressure',      # p_rated: the reference of "flow at rated pressure"
    'pump_max_flow',       # Q_p,max (m^3/s)
    'compensator_band',    # Delta p_c: full stroke at p_set - Delta p_c, none at p_set (Pa)
    'compensator_tau',     # tau_c (s)
    'relief_pressure',     # cracking pressure (Pa)
    'relief_gain',         # relief flow per Pa above cracking (m^3/s/Pa)
)
#: Rows of the per-HPU run-time controls (set points, demands, faults).
HPU_CONTROLS = (
    'pressure_setpoint',   # p_set (Pa)
    'pump_flow_cap',       # (1 - pump flow loss) Q_p,max, 0 after a total loss (m^3/s)
    'line_leak',           # leak flow at rated pressure, orifice law (m^3/s)
    'other_demand',        # other consumers' flow at rated pressure, orifice law (m^3/s)
    'ideal',               # 1: supply held at p_rated, no HPU dynamics (the paper's supply)
)
#: Rows of the volumes (m^3) the coupled kernel adds up over a call, per HPU.
TOTALS = ('pump', 'thrusters', 'other', 'leak', 'relief', 'makeup')


# Rows of ``_coupled_steps``' thruster array (COEFFICIENTS, THRUSTER_SUPPLY_COEFFICIENTS,
# THRUSTER_CONTROLS, the decay, scratch rows, V_A), named for the loop.
(_U_MAX, _AMP_GAIN, _CURRENT_MAX, _VALVE_GAIN, _SPOOL_MAX, _G_KQ, _G_KC, _G_QMAX, _G_DM,
 _G_CIC, _P_MAX, _A_P, _A_B, _A_Q) = range(14)
_INV_S, _RATIO = 14, 15
_GAIN_F, _STUCK, _STUCK_X, _LEAK_F, _EFF, _OFF = range(16, 22)
_DECAY = 22
_TARGET, _SG, _K1P, _K1W, _CIC, _AP, _KQ, _KC = 23, 24, 25, 26, 28, 29, 30, 31
# Row 27, not read here: the thrust fault factor of eq. (7) (SuppliedThrusterModel's
# thrust_factor), for vehicle.coupling's loop to read without an argument of its own.
THRUST_FACTOR_ROW = 27
_INFLOW = 32


def _coupled_steps(x, p, w, ps_arr, qc_arr, voltages, repeat, tarr, harr, index, h, table,
                   four_quadrant, loads, sums, thrust_table,
                   accumulate):  # pragma: no cover - compiled
    """``_coupled_rows`` over every row of ``voltages`` (its docstring says the rest)."""
    _coupled_rows(x, p, w, ps_arr, qc_arr, voltages, 0, voltages.shape[0], True, repeat, tarr,
                  harr, index, h, table, four_quadrant, loads, sums, thrust_table, accumulate)


def _coupled_rows(x, p, w, ps_arr, qc_arr, voltages, first, stop, faults, repeat, tarr, harr,
                  index, h, table, four_quadrant, loads, sums, thrust_table,
                  accumulate):  # pragma: no cover - compiled, inlined
    """Advance thrusters and their HPUs together in place, group by group (hpu.py, eqs. 1-6).

    ``tarr`` stacks COEFFICIENTS, THRUSTER_SUPPLY_COEFFICIENTS, THRUSTER_CONTROLS, the
    valve lag's decay e^(-h/tau) and 9 scratch rows (rows, N); ``harr`` stacks
    HPU_COEFFICIENTS, HPU_CONTROLS and the TOTALS the call adds to (rows, G); ``index`` is
    offsets (G + 1) then order (N): the thrusters fed by HPU g are
    ``order[offsets[g]:offsets[g + 1]]``, in increasing index.  Row 32 of ``tarr`` is each
    thruster's advance speed V_A, held for the call; ``table`` is the propeller's
    ``scale_table('torque')``: with ``four_quadrant``, K_Q of eq. (6) is scaled by
    K_Q(J)/K_Q(0) at each stage's shaft speed; without, by nothing (the constant
    coefficients).  With ``accumulate``, each thruster's thrust and propeller torque at
    each step's start (eqs. 6-7: ``loads`` rows 0 and 1 times omega |omega|, with
    four_quadrant scaled by ``thrust_table``'s and ``table``'s K(J)/K(0)) are added to
    ``sums`` (2N: thrusts, then torques); without, those three are not read.  Only the
    rows ``first`` to ``stop`` (excluded) of ``voltages`` are stepped: a caller stepping a
    block of rows makes no view of them (each view costs an atomic reference count).  With
    ``faults``, the coefficients with the faults in force are found first (rows _CIC, _AP,
    _KQ, _KC of ``tarr``); without, those of an earlier call of the same faults are used.
    """
    # Rows are indexed in place, without views: numba counts references to every view it
    # makes, an atomic operation each, which would cost more than a fleet of eight's step.
    groups, count = ps_arr.shape[0], x.shape[0]
    half_h = 0.5 * h
    for g in range(groups):
        start, end = index[g], index[g + 1]
        ps, qc = ps_arr[g], qc_arr[g]
        # HPU_COEFFICIENTS, then HPU_CONTROLS
        cl, rated, qp_max = harr[0, g], harr[1, g], harr[2, g]
        band, tau_c, p_relief, k_relief = harr[3, g], harr[4, g], harr[5, g], harr[6, g]
        p_set, cap, leak, demand = harr[7, g], harr[8, g], harr[9, g], harr[10, g]
        ideal = harr[11, g] != 0.0
        v_pump = v_thr = v_other = v_leak = v_relief = v_makeup = 0.0
        for j in range(start if faults else end, end):
            # the coefficients with the faults in force, once per call
            i = index[groups + 1 + j]
            g_kc, g_cic, ratio = tarr[_G_KC, i], tarr[_G_CIC, i], tarr[_RATIO, i]
            tarr[_CIC, i] = g_cic + (tarr[_LEAK_F, i] - 1.0) * (g_kc + g_cic)
            tarr[_AP, i] = tarr[_EFF, i] * tarr[_A_P, i]
            tarr[_KQ, i] = tarr[_G_KQ, i] * ratio
            tarr[_KC, i] = g_kc / ratio
        for row in range(first, stop):
            for j in range(start, end):
                i = index[groups + 1 + j]
                u_max, current_max = tarr[_U_MAX, i], tarr[_CURRENT_MAX, i]
                spool_max = tarr[_SPOOL_MAX, i]
                u = min(max(voltages[row, i], -u_max), u_max)
                current = min(max(tarr[_AMP_GAIN, i] * u, -current_max), current_max)
                t = min(max(tarr[_VALVE_GAIN, i] * tarr[_GAIN_F, i] * current, -spool_max),
                        spool_max)
                tarr[_TARGET, i] = 0.0 if tarr[_OFF, i] != 0.0 else t
            for _ in range(repeat):
                # stage 1 at the supply of the step's start; the orifice scaling of eq. (2)
                # is r = sqrt(p_s / p_rated) on K_q and 1 / r on K_c
                r = np.sqrt(ps / rated) if ps > 0.0 else 0.0
                ri = 1.0 / r if r > 0.0 else 0.0
                draw1 = 0.0
                for j in range(start, end):
                    i = index[groups + 1 + j]
                    xi, pi, wi = x[i], p[i], w[i]
                    if tarr[_STUCK, i] != 0.0:
                        xn = tarr[_STUCK_X, i]
                    else:
                        target = tarr[_TARGET, i]
                        xn = (xi - target) * tarr[_DECAY, i] + target
                    s = xi + xn
                    sgi = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
                    load = abs(wi) * tarr[_A_Q, i]
                    if four_quadrant:
                        torque_scale = _quadrant_scale(wi, tarr[_INFLOW, i], table, i)
                        load = load * torque_scale
                        if accumulate:
                            wa = wi * abs(wi)
                            sums[i] += loads[0, i] * wa * _quadrant_scale(
                                wi, tarr[_INFLOW, i], thrust_table, i)
                            sums[count + i] += loads[1, i] * wa * torque_scale
                    elif accumulate:
                        wa = wi * abs(wi)
                        sums[i] += loads[0, i] * wa
                        sums[count + i] += loads[1, i] * wa
                    q, k1p, k1w = _heun_stage(tarr[_KQ, i] * xi * r, tarr[_KC, i] * pi * ri, pi,
                                              wi, ps, tarr[_G_QMAX, i], tarr[_G_DM, i],
                                              tarr[_CIC, i], tarr[_AP, i], tarr[_A_B, i], load,
                                              True)
                    draw1 += sgi * q * tarr[_INV_S, i]
                    x[i], tarr[_SG, i], tarr[_K1P, i], tarr[_K1W, i] = xn, sgi, k1p, k1w
                # the HPU at the step's start
                if ideal:
                    ps1, qc1, rp1, rq1 = ps, qc, 0.0, 0.0
                    relief1 = other1 = leak1 = 0.0
                else:
                    pump_target = min(max(qp_max * (p_set - ps) / band, 0.0), cap)
                    rq1 = (pump_target - qc) / tau_c
                    relief1 = k_relief * max(ps - p_relief, 0.0)
                    other1, leak1 = demand * r, leak * r
                    rp1 = cl * (qc - draw1 - other1 - leak1 - relief1)
                    ps1 = max(ps + h * rp1, 0.0)
                    qc1 = qc + h * rq1
                # stage 2 at the predicted supply
                r = np.sqrt(ps1 / rated) if ps1 > 0.0 else 0.0
                ri = 1.0 / r if r > 0.0 else 0.0
                draw2 = returned = 0.0
                for j in range(start, end):
                    i = index[groups + 1 + j]
                    p0, w0, xn = p[i], w[i], x[i]
                    k1p, k1w, sgi = tarr[_K1P, i], tarr[_K1W, i], tarr[_SG, i]
                    inv_s = tarr[_INV_S, i]
                    p1 = min(max(p0 + h * k1p, -ps1), ps1)
                    w1 = w0 + h * k1w
                    load = abs(w1) * tarr[_A_Q, i]
                    if four_quadrant:
                        load = load * _quadrant_scale(w1, tarr[_INFLOW, i], table, i)
                    q, k2p, k2w = _heun_stage(tarr[_KQ, i] * xn * r, tarr[_KC, i] * p1 * ri, p1,
                                              w1, ps1, tarr[_G_QMAX, i], tarr[_G_DM, i],
                                              tarr[_CIC, i], tarr[_AP, i], tarr[_A_B, i], load,
                                              True)
                    draw2 += sgi * q * inv_s
                    # the load pressure within the supply predicted for the step's end;
                    # what the clamp takes off a motor circuit goes back through the valve
                    # to the supply line (added to p_s below)
                    pu = p0 + (k1p + k2p) * half_h
                    pn = min(max(pu, -ps1), ps1)
                    returned += sgi * (pu - pn) * inv_s
                    p[i] = pn
                    w[i] = w0 + (k1w + k2w) * half_h
                # the HPU corrector
                if ideal:
                    ps_new, qc_new = ps, qc
                    relief2 = other2 = leak2 = 0.0
                else:
                    pump_target = min(max(qp_max * (p_set - ps1) / band, 0.0), cap)
                    rq2 = (pump_target - qc1) / tau_c
                    relief2 = k_relief * max(ps1 - p_relief, 0.0)
                    other2, leak2 = demand * r, leak * r
                    rp2 = cl * (qc1 - draw2 - other2 - leak2 - relief2)
                    ps_new = ps + (rp1 + rp2) * half_h
                    qc_new = qc + (rq1 + rq2) * half_h
                makeup = 0.0
                if not ideal:
                    ps_new += cl * returned
                    if ps_new < 0.0:  # anti-cavitation check valve: the return feeds the line
                        makeup = -ps_new / cl
                        ps_new = 0.0
                    v_pump += (qc + qc1) * half_h
                    v_thr += (draw1 + draw2) * half_h - returned
                    v_other += (other1 + other2) * half_h
                    v_leak += (leak1 + leak2) * half_h
                    v_relief += (relief1 + relief2) * half_h
                    v_makeup += makeup
                ps, qc = ps_new, qc_new
        ps_arr[g], qc_arr[g] = ps, qc
        # TOTALS
        harr[12, g] += v_pump
        harr[13, g] += v_thr
        harr[14, g] += v_other
        harr[15, g] += v_leak
        harr[16, g] += v_relief
        harr[17, g] += v_makeup


#: Entries of the header ``_supplied_call``'s ``index`` starts with, before ``_coupled_steps``'s.
CALL_HEADER = (
    'table_row',      # the first row of the torque scale_table in the thruster array
    'four_quadrant',  # 1: K_Q scaled by the table (eq. 6); 0: the constant coefficients
)
#: Rows of the HPU array (HPU_COEFFICIENTS, HPU_CONTROLS, TOTALS).
HPU_ROWS = len(HPU_COEFFICIENTS) + len(HPU_CONTROLS) + len(TOTALS)


def _supplied_call(x, p, w, ps, qc, voltages, repeat, h, data,
                   index):  # pragma: no cover - compiled
    """``SuppliedThrusterModel.step``'s one call: ``_coupled_steps`` on packed arguments.

    ``voltages``: k x N voltages, row after row, flat; ``data``: the thruster array
    (``_coupled_steps``' ``tarr`` with the torque ``scale_table`` from row ``table_row`` on),
    flat, then the HPU array (HPU_ROWS, G), flat; ``index``: CALL_HEADER, then
    ``_coupled_steps``' index.  Returns False, with nothing changed, when a voltage is NaN or
    infinite (True when done).  (Few arguments: numba's dispatch costs per argument, which
    matters for a fleet of eight.)
    """
    for k in range(voltages.shape[0]):
        if not np.isfinite(voltages[k]):
            return False
    count, groups = x.shape[0], ps.shape[0]
    thruster_size = data.shape[0] - HPU_ROWS * groups
    tarr = data[:thruster_size].reshape((thruster_size // count, count))
    harr = data[thruster_size:].reshape((HPU_ROWS, groups))
    _coupled_steps(x, p, w, ps, qc, voltages.reshape((voltages.shape[0] // count, count)),
                   repeat, tarr, harr, index[2:], h, tarr[index[0]:], index[1] != 0, tarr, x,
                   tarr, False)
    return True


def _compile():
    """Return the compiled loop, or None when numba is missing or switched off."""
    if os.environ.get('THRUSTER_SIM_NUMBA', '1').strip().lower() in ('0', 'false', 'no', 'off'):
        return None
    try:
        import numba
    except ImportError:
        return None
    # The loops call the stage by its global name: numba resolves it to the compiled one,
    # inlined into each loop (no call per stage).
    globals()['_heun_stage'] = numba.njit(inline='always', nogil=True)(_heun_stage)
    vector, matrix = numba.float64[::1], numba.float64[:, ::1]
    signature = numba.boolean(vector, vector, vector, matrix, numba.int64, matrix, vector,
                              numba.float64)
    # An explicit signature: compiled (or loaded from numba's cache) at import, and a call
    # with other types raises TypeError instead of compiling a silent specialisation.
    return numba.njit(signature, cache=True, nogil=True)(_step_loop)


def _compile_coupled():
    """Return the compiled coupled (thrusters + HPU) loop, or None without numba."""
    if step_kernel is None:
        return None
    import numba
    vector, matrix = numba.float64[::1], numba.float64[:, ::1]
    index = numba.int64[::1]
    four_quadrant_kernel()      # the compiled _quadrant_scale the loop calls by name
    arguments = (vector, vector, vector, vector, vector, matrix, numba.int64, matrix, matrix,
                 index, numba.float64, matrix)
    # ``_supplied_call`` calls the steps by their global name: numba resolves it to the
    # compiled one (the rows inlined into the steps).
    globals()['_coupled_rows'] = numba.njit(inline='always', nogil=True)(_coupled_rows)
    steps = numba.njit(numba.void(*arguments, numba.boolean, matrix, vector, matrix,
                                  numba.boolean), cache=True, nogil=True)(_coupled_steps)
    globals()['_coupled_steps'] = steps
    call = numba.njit(numba.boolean(vector, vector, vector, vector, vector, vector, numba.int64,
                                    numba.float64, vector, index), cache=True,
                      nogil=True)(_supplied_call)
    return steps, call


def _compile_four_quadrant():
    """Return the compiled four-quadrant loop, or None without numba."""
    if step_kernel is None:
        return None
    import numba
    vector, matrix = numba.float64[::1], numba.float64[:, ::1]
    # inlined where called: a call (its table argument) costs as much as the scale itself,
    # and the coupled loops make three a thruster and physics step
    scale = numba.njit(numba.float64(numba.float64, numba.float64, matrix, numba.int64),
                       cache=True, nogil=True, inline='always')(_quadrant_scale)
    # The loop calls the scale by its global name: numba resolves it to the compiled one.
    globals()['_quadrant_scale'] = scale
    globals()['_propeller_loads'] = numba.njit(inline='always', nogil=True)(_propeller_loads)
    signature = numba.void(vector, vector, vector, matrix, numba.int64, matrix, vector,
                           numba.float64, vector, matrix)
    return numba.njit(signature, cache=True, nogil=True)(_step_loop_4q)


step_kernel = _compile()


@functools.cache
def four_quadrant_kernel():
    """Return the compiled four-quadrant step loop (compiled on first use), or None."""
    return _compile_four_quadrant()


@functools.cache
def _coupled_kernels():
    """The compiled (``_coupled_steps``, ``_supplied_call``), compiled once, or (None, None)."""
    return _compile_coupled() or (None, None)


def coupled_kernel():
    """Return the compiled ``_coupled_steps`` (compiled on first use, not at import), or None."""
    return _coupled_kernels()[0]


def supplied_kernel():
    """Return the compiled ``_supplied_call`` (compiled on first use, not at import), or None."""
    return _coupled_kernels()[1]


def available() -> bool:
    """Return True when the compiled kernel is in use (numba installed and not switched off)."""
    return step_kernel is not None


def constant_table(count: int) -> np.ndarray:
    """A ``scale_table`` of the paper's constant coefficients: K(J)/K(0) = 1 in every quadrant."""
    table = np.zeros((4, count))
    table[0], table[2], table[3] = 1.0, 1.0, 1.0
    return table


def coefficient_array(values: dict[str, np.ndarray], rows=COEFFICIENTS) -> np.ndarray:
    """Stack the named (N,) coefficients into the (len(rows), N) array a kernel takes."""
    return np.ascontiguousarray(np.stack([np.asarray(values[name], dtype=float)
                                          for name in rows]))


def compile_loop(function, signature_of):
    """Return ``function`` compiled by numba (cached, nogil), or None when the kernel is off.

    ``signature_of(numba)`` gives its explicit signature: a loop of another module
    (``supplied_outputs``) compiled here, the one module that imports numba.
    """
    if step_kernel is None:
        return None
    import numba
    return numba.njit(signature_of(numba), cache=True, nogil=True)(function)


def clear_stale_cache(cached_file, *inlined_from, stamp: str | None = None) -> bool:
    """``numba_cache.clear_stale`` for a module whose cached kernels inline ``inlined_from``'s
    code: call it before that module compiles (does nothing when the kernel is off)."""
    return step_kernel is not None and numba_cache.clear_stale(cached_file, *inlined_from,
                                                               stamp=stamp)
