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
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ['COEFFICIENTS', 'available', 'coefficient_array', 'step_kernel']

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


def _step_loop(x, p, w, voltages, repeat, coef, decay, h):  # pragma: no cover - compiled
    """Advance x, p, w (N,) in place: row k of ``voltages`` (K, N) is held for ``repeat`` steps."""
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
                q = min(max(gx_now - kc * pi, -qmax), qmax)
                k1p = q - dm * wi - cic * pi
                k1w = ap * pi - (abs(wi) * aq + ab) * wi
                p1 = min(max(k1p * h + pi, -pmax), pmax)
                w1 = k1w * h + wi
                # corrector: mean of the start and end slopes
                q = min(max(gx_next - kc * p1, -qmax), qmax)
                k2p = q - dm * w1 - cic * p1
                k2w = ap * p1 - (abs(w1) * aq + ab) * w1
                pi = min(max(pi + (k1p + k2p) * half_h, -pmax), pmax)  # solving step 9
                wi = wi + (k1w + k2w) * half_h
                xi, gx_now = x_next, gx_next
        x[i], p[i], w[i] = xi, pi, wi


def _compile():
    """Return the compiled loop, or None when numba is missing or switched off."""
    if os.environ.get('THRUSTER_SIM_NUMBA', '1').strip().lower() in ('0', 'false', 'no', 'off'):
        return None
    try:
        import numba
    except ImportError:
        return None
    vector, matrix = numba.float64[::1], numba.float64[:, ::1]
    signature = numba.void(vector, vector, vector, matrix, numba.int64, matrix, vector,
                           numba.float64)
    # An explicit signature: compiled (or loaded from numba's cache) at import, and a call
    # with other types raises TypeError instead of compiling a silent specialisation.
    return numba.njit(signature, cache=True, nogil=True)(_step_loop)


step_kernel = _compile()


def available() -> bool:
    """Return True when the compiled kernel is in use (numba installed and not switched off)."""
    return step_kernel is not None


def coefficient_array(values: dict[str, np.ndarray]) -> np.ndarray:
    """Stack the named (N,) coefficients into the (len(COEFFICIENTS), N) array the kernel takes."""
    return np.ascontiguousarray(np.stack([np.asarray(values[name], dtype=float)
                                          for name in COEFFICIENTS]))
