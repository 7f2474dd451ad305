"""The fleet over real DDS on loopback: thrust, limits, watchdog, bad input, body wrench.

One ``fleet`` process (the installed executable, default Quantum layout) serves the
module; each test drives different thrusters or returns them to rest.
"""

import math
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from rosutil import Process, stream
from thruster_sim.layout import load_layout
from thruster_sim.ros.messages import HYDRAULICS_FIELDS, decode_limits

HORIZONTAL = ['hfl', 'hfr', 'hrl', 'hrr']
VERTICAL = ['vfl', 'vfr', 'vrl', 'vrr']
FIELD = {name: i for i, name in enumerate(HYDRAULICS_FIELDS)}


def stamp_s(message) -> float:
    return message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec


@pytest.fixture(scope='module')
def fleet(tmp_path_factory, ros):
    process = Process('fleet', '-p', 'record:=false', log_dir=tmp_path_factory.mktemp('fleet'))
    yield process
    assert process.stop(signal.SIGTERM) == 0, process.output()


@pytest.fixture
def quantum(fleet, probe):
    for name in HORIZONTAL + VERTICAL:
        probe.listen(WrenchStamped, f'thrusters/{name}/thrust_wrench')
        probe.listen(Float64MultiArray, f'thrusters/{name}/hydraulics')
    probe.listen(WrenchStamped, 'body_wrench')
    probe.listen(DiagnosticArray, '/diagnostics')
    probe.wait_for('body_wrench', 5, timeout=30)
    probe.wait_for_subscribers('thrusters/vrr/cmd_thrust')
    return probe


def thrust_command(names, value):
    return {f'thrusters/{name}/cmd_thrust': Float64(data=float(value)) for name in names}


def diagnostics(probe, name, since):
    return [s for array in probe.messages('/diagnostics', since) for s in array.status
            if s.name == f'thruster_sim: {name}']


def test_6000_N_step_settles_with_the_papers_rise_and_the_rate_limit(quantum):
    start = time.monotonic()
    stream(quantum, Float64, thrust_command(['hfl'], 6000.0), duration_s=1.5)
    wrenches = quantum.messages('thrusters/hfl/thrust_wrench', start)
    hydraulics = quantum.messages('thrusters/hfl/hydraulics', start)
    thrust = np.array([w.wrench.force.x for w in wrenches])
    times = np.array([stamp_s(w) for w in wrenches])
    assert len(wrenches) >= 140                                    # 100 Hz publishing
    assert np.all(np.diff(times) > 0)
    assert thrust[-1] == pytest.approx(6000.0, rel=0.03)           # Fig. 8, eq. (12)
    rate = np.diff(thrust) / np.diff(times)
    assert rate.max() <= 40000.0 * 1.02                            # eq. (15) at the output
    assert rate.max() >= 0.7 * 40000.0                             # and the hydraulics follow
    # The desired thrust ramps at the rate limit: 6000 N takes 0.15 s.
    desired = np.array([h.data[FIELD['desired_thrust_N']] for h in hydraulics])
    t_h = np.array([h.data[FIELD['t_s']] for h in hydraulics])
    ramp = t_h[(desired > 100) & (desired < 5900)]
    assert 0.12 <= ramp.max() - ramp.min() <= 0.16
    assert 'rate_limited' in decode_limits(hydraulics[np.flatnonzero(desired > 100)[0]].data[
        FIELD['limits']])
    # The S-shaped rise of Figs. 6-8: the thrust lags the ramp, then catches up.
    first = np.flatnonzero(desired > 0)[0]
    assert hydraulics[first + 3].data[FIELD['thrust_N']] < 0.3 * desired[first + 3]
    # Torque reacts about the thruster axis (right-handed propeller: negative).
    assert wrenches[-1].wrench.torque.x == pytest.approx(-150.0, rel=0.03)


def test_watchdog_ramps_to_zero_and_diagnostics_say_so(quantum):
    stream(quantum, Float64, thrust_command(['vfl'], 3000.0), duration_s=1.0)
    stopped = time.monotonic()
    time.sleep(2.0)
    hydraulics = quantum.messages('thrusters/vfl/hydraulics', stopped)
    desired = np.array([h.data[FIELD['desired_thrust_N']] for h in hydraulics])
    t_h = np.array([h.data[FIELD['t_s']] for h in hydraulics])
    assert desired[0] == pytest.approx(3000.0)
    assert desired[-1] == 0.0
    start_ramp = t_h[np.flatnonzero(desired < 3000.0)[0]]
    assert 0.4 <= start_ramp - t_h[0] <= 0.65                       # cmd_timeout_s = 0.5
    # Down within the HTE300BA-23's rate limit: never faster than 50 kN/s between samples.
    slope = np.diff(desired) / np.diff(t_h)
    assert slope.min() >= -50000.0 * (1 + 1e-4)   # float seconds since 1970: ~1e-7 s
    assert 'command_stale' in decode_limits(hydraulics[-1].data[FIELD['limits']])
    status = diagnostics(quantum, 'vfl', stopped)
    assert any(s.level == b'\x01' and 'command stale' in s.message for s in status)


def test_nan_and_inf_are_rejected_and_the_last_command_holds(quantum):
    stream(quantum, Float64, thrust_command(['hfr'], 2000.0), duration_s=1.0)
    since = time.monotonic()
    sent = sum(stream(quantum, Float64, thrust_command(['hfr'], bad), duration_s=0.1)
               for bad in (math.nan, math.inf, -math.inf))   # 0.3 s: within cmd_timeout_s
    hydraulics = quantum.messages('thrusters/hfr/hydraulics', since)
    assert all(h.data[FIELD['desired_thrust_N']] == 2000.0 for h in hydraulics)
    assert all(math.isfinite(v) for h in hydraulics for v in h.data)
    time.sleep(1.1)
    status = diagnostics(quantum, 'hfr', since)[-1]
    rejected = int({kv.key: kv.value for kv in status.values}['rejected_commands'])
    assert sent >= 15 and rejected == sent       # every bad command counted (reliable QoS)
    stream(quantum, Float64, thrust_command(['hfr'], 0.0), duration_s=0.3)


def test_out_of_range_command_is_saturated_and_flagged(quantum):
    since = time.monotonic()
    stream(quantum, Float64, thrust_command(['hrl'], 9000.0), duration_s=1.2)
    hydraulics = quantum.messages('thrusters/hrl/hydraulics', since)
    assert max(h.data[FIELD['desired_thrust_N']] for h in hydraulics) == 6000.0
    assert 'command_saturated' in decode_limits(hydraulics[-1].data[FIELD['limits']])
    assert hydraulics[-1].data[FIELD['thrust_N']] < 6000.0 * 1.03
    stream(quantum, Float64, thrust_command(['hrl'], 0.0), duration_s=0.3)


def settle_body(probe, commands, duration_s=1.6):
    since = time.monotonic()
    stream(probe, Float64, commands, duration_s=duration_s)
    body = probe.messages('body_wrench', since)[-1].wrench
    return np.array([body.force.x, body.force.y, body.force.z,
                     body.torque.x, body.torque.y, body.torque.z])


def test_body_wrench_matches_a_hand_calculation(quantum):
    time.sleep(0.6)  # earlier tests' commands have timed out
    # All four horizontals forward: pure surge, 4 T cos 45 deg.
    forward = settle_body(quantum, {**thrust_command(HORIZONTAL, 4000.0),
                                    **thrust_command(VERTICAL, 0.0)})
    thrust = quantum.messages('thrusters/hfl/thrust_wrench')[-1].wrench.force.x
    assert thrust == pytest.approx(4000.0, rel=0.02)
    assert forward[0] == pytest.approx(4 * thrust * math.cos(math.pi / 4), rel=1e-3)
    assert np.abs(forward[1:]).max() < 1.0
    # Front pair forward, rear pair astern... here: hfl, hrr astern, hfr, hrl ahead is pure
    # sway to the left; its moment about z cancels because the pairs are symmetric.
    sway = settle_body(quantum, {**thrust_command(['hfl', 'hrr'], -3000.0),
                                 **thrust_command(['hfr', 'hrl'], 3000.0),
                                 **thrust_command(VERTICAL, 0.0)})
    assert sway[1] == pytest.approx(4 * 3000.0 * math.cos(math.pi / 4), rel=0.03)
    assert abs(sway[0]) < 1.0 and abs(sway[5]) < 1.0
    # All verticals up: pure heave; front up, rear down: pitch (nose up is -My).
    heave = settle_body(quantum, {**thrust_command(HORIZONTAL, 0.0),
                                  **thrust_command(VERTICAL, 2000.0)})
    assert heave[2] == pytest.approx(4 * 2000.0, rel=0.03)
    assert np.abs(heave[[0, 1, 3, 4, 5]]).max() < 1.0
    pitch = settle_body(quantum, {**thrust_command(['vfl', 'vfr'], 2000.0),
                                  **thrust_command(['vrl', 'vrr'], -2000.0)})
    vertical_thrust = quantum.messages('thrusters/vfl/thrust_wrench')[-1].wrench.force.x
    assert pitch[4] == pytest.approx(-4 * 0.75 * vertical_thrust, rel=1e-3)
    assert abs(pitch[2]) < 1.0
    # And in general: B T + torques, with B from the layout file.
    layout = load_layout('quantum')
    thrusts = [quantum.messages(f'thrusters/{n}/thrust_wrench')[-1].wrench
               for n in layout.names]
    expected = layout.body_wrench([w.force.x for w in thrusts], [w.torque.x for w in thrusts])
    np.testing.assert_allclose(pitch, expected, atol=1.0)
    stream(quantum, Float64, thrust_command(VERTICAL, 0.0), duration_s=0.3)


def test_joint_state_commands_drive_the_fleet(quantum):
    time.sleep(0.6)
    since = time.monotonic()
    command = JointState(name=['hfl', 'hrr_joint'], effort=[1500.0, -2500.0])
    stream(quantum, JointState, {'cmd_thrust': command}, duration_s=1.5)
    hfl = quantum.messages('thrusters/hfl/thrust_wrench', since)[-1].wrench.force.x
    hrr = quantum.messages('thrusters/hrr/thrust_wrench', since)[-1].wrench.force.x
    hfr = quantum.messages('thrusters/hfr/thrust_wrench', since)[-1].wrench.force.x
    assert hfl == pytest.approx(1500.0, rel=0.03)
    assert hrr == pytest.approx(-2500.0, rel=0.03)
    assert abs(hfr) < 50.0


def test_fleet_diagnostics(quantum):
    since = time.monotonic()
    time.sleep(1.2)
    fleet = [s for array in quantum.messages('/diagnostics', since) for s in array.status
             if s.name == 'thruster_sim: fleet']
    assert fleet and fleet[-1].level == b'\x00'
    assert {kv.key: kv.value for kv in fleet[-1].values}['reporting'] == '8/8'
