"""Thrusters and vehicle stepped together as one compiled loop (numba), when numba is installed.

``fleet.vehicle_part.VehiclePart.step`` is the reference (docs/VEHICLE.md, "Coupling with
the thrusters"): the thrusters take a Heun step every physics step h, the vehicle an RK4
step every ``vehicle_step_s`` (a whole number of physics steps).  Over a vehicle step the
advance speed V_A = G nu of each thruster is held (from the vehicle's state at the vehicle
step's start) and the vehicle feels the mean over its physics steps of the thrusters' body
wrench (eqs. 6-7 at each physics step's start).  In Python that costs about 100 us a
physics step in small-array calls; this loop does the same arithmetic in well under one.
Used without a water current (``nu_r = nu``); with one the reference runs.
``supplied_step`` is the same with the thrusters fed by the HPU
(``physics.hpu.SuppliedThrusterModel``): each physics step runs the thrusters and the
supply line through ``physics.kernel``'s coupled loop at the held V_A.

Both loops keep the vehicle step's progress between calls in ``hold`` (physics steps
since the vehicle's last step on the grid, physics steps summed since it or since a reset,
physics steps per vehicle step, the time the sums started), ``inflow`` (N,) the held V_A
and ``sums`` (2, N) the summed thrust and reaction torque of each thruster: a call may
end in the middle of a vehicle step (a command's time splits the fleet's steps).
"""

from __future__ import annotations

import numpy as np

from ..physics import kernel as thruster_kernel
from . import kernel as vehicle_kernel

__all__ = ['HOLD_SIZE', 'available', 'coupled_step', 'supplied_step']

#: Entries of ``hold``: phase, held, physics steps per vehicle step, start time of the sums.
HOLD_SIZE = 4


def _held_advance_speeds(geometry, vstate, inflow):  # pragma: no cover - compiled
    """V_A = G nu (no current: nu_r = nu) of every thruster into ``inflow``."""
    for i in range(inflow.shape[0]):
        va = 0.0
        for c in range(6):
            va += geometry[i, c] * vstate[7 + c]
        inflow[i] = va


def _vehicle_update(sums, held, thrust_map, torque_map, vstate, vcoef, vscratch, start, h,
                    tau):  # pragma: no cover - compiled
    """The mean body wrench of the ``held`` physics steps into ``tau``, then one RK4 step of
    the vehicle over them from time ``start``; the sums are cleared."""
    for c in range(6):
        tau[c] = 0.0
    for i in range(sums.shape[1]):
        thrust = sums[0, i] / held
        axial = sums[1, i] / held
        for c in range(6):
            tau[c] += thrust_map[c, i] * thrust + torque_map[c, i] * axial
        sums[0, i] = 0.0
        sums[1, i] = 0.0
    _vehicle_step(vstate, tau, vcoef, vscratch, start, h * held, 1)


def _loop(x, p, w, voltages, coef, decay, h, kq_table, kt_table, geometry, thrust_map,
          torque_map, loads, vstate, vcoef, vscratch, t0, tau, hold, inflow,
          sums):  # pragma: no cover - compiled
    """Advance thrusters (x, p, w) by one physics step per voltage row, the vehicle
    ``vstate`` by one step each time a vehicle step is complete.

    ``loads`` rows: thrust_per_w2, torque_per_w2 times the reaction sign; ``tau`` (6,)
    holds the last vehicle step's body wrench; ``hold``, ``inflow``, ``sums`` as in the
    module docstring.
    """
    u_max, amp_gain, current_max = coef[0], coef[1], coef[2]
    valve_gain, spool_max = coef[3], coef[4]
    g_kq, g_kc, g_qmax, g_dm, g_cic = coef[5], coef[6], coef[7], coef[8], coef[9]
    p_max, a_p, a_b, a_q = coef[10], coef[11], coef[12], coef[13]
    half_h = 0.5 * h
    count = x.shape[0]
    rows = voltages.shape[0]
    ratio = int(hold[2])
    phase, held = int(hold[0]), int(hold[1])
    row = 0
    while row < rows:
        if held == 0:
            hold[3] = t0 + row * h
            _held_advance_speeds(geometry, vstate, inflow)
        block = min(ratio - phase, rows - row)
        # V_A is held over the block: thruster by thruster, as physics.kernel's loops
        for i in range(count):
            xi, pi, wi, di, va = x[i], p[i], w[i], decay[i], inflow[i]
            kq, kc, qmax, dm, cic = g_kq[i], g_kc[i], g_qmax[i], g_dm[i], g_cic[i]
            pmax, ap, ab, aq = p_max[i], a_p[i], a_b[i], a_q[i]
            thrust_sum, axial_sum = sums[0, i], sums[1, i]
            for r in range(row, row + block):
                # the thrust and torque at the step's start (eqs. 6-7) join the sums
                wa = wi * abs(wi)
                torque_scale = _scale(wi, va, kq_table, i)
                thrust_sum += loads[0, i] * wa * _scale(wi, va, kt_table, i)
                axial_sum += loads[1, i] * wa * torque_scale
                # one Heun step of thruster i (physics.kernel._step_loop_4q, repeat 1)
                u = min(max(voltages[r, i], -u_max[i]), u_max[i])
                current = min(max(amp_gain[i] * u, -current_max[i]), current_max[i])
                target = min(max(valve_gain[i] * current, -spool_max[i]), spool_max[i])
                gx_now = kq * xi
                x_next = (xi - target) * di + target
                gx_next = kq * x_next
                q = min(max(gx_now - kc * pi, -qmax), qmax)
                k1p = q - dm * wi - cic * pi
                k1w = ap * pi - (abs(wi) * aq * torque_scale + ab) * wi
                p1 = min(max(k1p * h + pi, -pmax), pmax)
                w1 = k1w * h + wi
                q = min(max(gx_next - kc * p1, -qmax), qmax)
                k2p = q - dm * w1 - cic * p1
                k2w = ap * p1 - (abs(w1) * aq * _scale(w1, va, kq_table, i) + ab) * w1
                pi = min(max(pi + (k1p + k2p) * half_h, -pmax), pmax)
                wi = wi + (k1w + k2w) * half_h
                xi = x_next
            x[i], p[i], w[i] = xi, pi, wi
            sums[0, i], sums[1, i] = thrust_sum, axial_sum
        row += block
        phase += block
        held += block
        if phase == ratio:
            _vehicle_update(sums, held, thrust_map, torque_map, vstate, vcoef, vscratch,
                            hold[3], h, tau)
            phase = held = 0
    hold[0], hold[1] = phase, held


def _supplied_loop(x, p, w, ps, qc, voltages, tarr, harr, index, h, kq_table, kt_table,
                   geometry, thrust_map, torque_map, loads, vstate, vcoef, vscratch, t0, tau,
                   row_voltages, hold, inflow, sums):  # pragma: no cover - compiled
    """Advance thrusters with their HPUs (x, p, w, ps, qc) one physics step a row and the
    vehicle each time a vehicle step is complete.

    The arguments of ``physics.kernel._coupled_loop`` (row 32 of ``tarr``, V_A, is written
    here) and of ``_loop``; ``loads`` rows: the thrust fault factor times thrust_per_w2,
    torque_per_w2 times the reaction sign; ``row_voltages`` (1, N) scratch.
    """
    count = x.shape[0]
    va_row = tarr[32]
    ratio = int(hold[2])
    phase, held = int(hold[0]), int(hold[1])
    for i in range(count):
        va_row[i] = inflow[i]
    for row in range(voltages.shape[0]):
        if held == 0:
            hold[3] = t0 + row * h
            _held_advance_speeds(geometry, vstate, inflow)
            for i in range(count):
                va_row[i] = inflow[i]
        for i in range(count):
            # the thrust and torque at the step's start (eqs. 6-7) join the sums
            va = inflow[i]
            wi = w[i]
            wa = wi * abs(wi)
            sums[0, i] += loads[0, i] * wa * _scale(wi, va, kt_table, i)
            sums[1, i] += loads[1, i] * wa * _scale(wi, va, kq_table, i)
            row_voltages[0, i] = voltages[row, i]
        # one Heun step of the thrusters and their supply lines at V_A held
        _supplied_step(x, p, w, ps, qc, row_voltages, 1, tarr, harr, index, h, kq_table)
        phase += 1
        held += 1
        if phase == ratio:
            _vehicle_update(sums, held, thrust_map, torque_map, vstate, vcoef, vscratch,
                            hold[3], h, tau)
            phase = held = 0
    hold[0], hold[1] = phase, held


_scale = thruster_kernel._quadrant_scale
_vehicle_step = vehicle_kernel.step_one
_supplied_step = thruster_kernel._coupled_loop
_compiled = []
_compiled_supplied = []


def _compile():
    global _scale, _held_advance_speeds, _vehicle_update
    if not (thruster_kernel.available() and vehicle_kernel.available()):
        return None
    import numba
    f64 = numba.float64
    vector, matrix = f64[::1], f64[:, ::1]
    _scale = numba.njit(f64(f64, f64, matrix, numba.int64), cache=True, nogil=True,
                        inline='always')(thruster_kernel._quadrant_scale.py_func
                                         if hasattr(thruster_kernel._quadrant_scale, 'py_func')
                                         else thruster_kernel._quadrant_scale)
    # called once a vehicle step, not a physics step: plain calls
    _held_advance_speeds = numba.njit(cache=True, nogil=True)(_held_advance_speeds)
    _vehicle_update = numba.njit(cache=True, nogil=True)(_vehicle_update)
    signature = numba.void(vector, vector, vector, matrix, matrix, vector, f64, matrix, matrix,
                           matrix, matrix, matrix, matrix, vector, vector, vector, f64, vector,
                           vector, vector, matrix)
    return numba.njit(signature, cache=True, nogil=True)(_loop)


def _compile_supplied():
    global _supplied_step
    if coupled_step() is None:
        return None
    kernel = thruster_kernel.coupled_kernel()
    if kernel is None:
        return None
    import numba
    f64 = numba.float64
    vector, matrix = f64[::1], f64[:, ::1]
    # Called by its global name from the loop: numba resolves it to the compiled one.
    _supplied_step = kernel
    signature = numba.void(vector, vector, vector, vector, vector, matrix, matrix, matrix,
                           numba.int64[::1], f64, matrix, matrix, matrix, matrix, matrix,
                           matrix, vector, vector, vector, f64, vector, matrix, vector, vector,
                           matrix)
    return numba.njit(signature, cache=True, nogil=True)(_supplied_loop)


def supplied_step():
    """The compiled loop with the HPU (compiled on first use), or None without numba."""
    if not _compiled_supplied:
        _compiled_supplied.append(_compile_supplied())
    return _compiled_supplied[0]


def available() -> bool:
    """Whether the compiled coupled step is in use (numba, and THRUSTER_SIM_NUMBA not 0)."""
    return coupled_step() is not None


def coupled_step():
    """The compiled loop (compiled on first use), or None without numba."""
    if not _compiled:
        _compiled.append(_compile())
    return _compiled[0]


def constant_table(count: int) -> np.ndarray:
    """A ``scale_table`` of the paper's constant coefficients: K(J)/K(0) = 1 in every quadrant."""
    table = np.zeros((4, count))
    table[0], table[2], table[3] = 1.0, 1.0, 1.0
    return table
