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

from rosutil import Process, now_s, stamp_s, stream, stream_until, wait_until
from thruster_sim.layout import load_layout
from thruster_sim.fleet.telemetry import HYDRAULICS_FIELDS, decode_limits

HORIZONTAL = ['hfl', 'hfr', 'hrl', 'hrr']
VERTICAL = ['vfl', 'vfr', 'vrl', 'vrr']
FIELD = {name: i for i, name in enumerate(HYDRAULICS_FIELDS)}


@pytest.fixture(scope='module')
def fleet(tmp_path_factory, ros):
    # vehicle:=false: the paper's test stand (zero advance speed), and one fleet for every
    # test here, which a vehicle would carry off with each test's thrusts.
    process = Process('fleet', '-p', 'record:=false', '-p', 'vehicle:=false',
                      log_dir=tmp_path_factory.mktemp('fleet'))
    yield process
    assert process.stop(signal.SIGTERM) == 0, process.output()


@pytest.fixture
def quantum(fleet, probe):
    for name in HORIZONTAL + VERTICAL:
        probe.listen(WrenchStamped, f'thrusters/{name}/thrust_wrench')
    for name in ('hfl', 'hfr', 'hrl', 'vfl'):            # the ones the tests read
        probe.listen(Float64MultiArray, f'thrusters/{name}/hydraulics')
    probe.listen(WrenchStamped, 'body_wrench')
    probe.listen(DiagnosticArray, '/diagnostics')
    probe.wait_for('body_wrench', 5, timeout=30)
    probe.wait_for_subscribers('thrusters/vrr/cmd_thrust')
    return probe


def thrust_command(names, value):
    return {f'thrusters/{name}/cmd_thrust': Float64(data=float(value)) for name in names}


def of(name):
    """Selects the /diagnostics arrays of one node (thruster name, or 'fleet')."""
    return lambda array: bool(array.status) and array.status[0].name == f'thruster_sim: {name}'


def diagnostics(probe, name, start_s, end_s):
    """``name``'s statuses stamped within [start_s, end_s], once all of them arrived."""
    return [a.status[0] for a in probe.window('/diagnostics', start_s, end_s, where=of(name))]


def status_after(probe, name, stamp, timeout=20.0):
    """The first status of ``name`` stamped after ``stamp`` (waits for it)."""
    probe.wait_for_stamp('/diagnostics', stamp, timeout, where=of(name))
    return probe.stamped('/diagnostics', stamp, where=of(name))[0].status[0]


def values(status):
    return {kv.key: kv.value for kv in status.values}


def fell_behind(probe, name, start_s, end_s) -> list[str]:
    """What ``name``'s diagnostics stamped in [start_s, end_s] say of skipped physics steps.

    A fleet starved of CPU for more than a second skips the time it cannot catch up
    (physics_driver.MAX_CATCH_UP_S) and says so in its next status; its telemetry then
    has a gap there, which must be the only kind of gap.
    """
    return [s.message for s in diagnostics(probe, name, start_s, end_s)
            if 'fell behind' in s.message]


def step_to_6000_N(probe):
    """From rest, 6000 N on hfl for 1.5 s: (wrenches, hydraulics, skips reported)."""
    wait_until(lambda: (w := probe.messages('thrusters/hfl/thrust_wrench'))
               and abs(w[-1].wrench.force.x) < 1.0, 20, 'hfl at rest')
    start = now_s()
    stream(probe, Float64, thrust_command(['hfl'], 6000.0), duration_s=1.5)
    end = probe.published_s['thrusters/hfl/cmd_thrust']
    wrenches = probe.window('thrusters/hfl/thrust_wrench', start, end)
    hydraulics = probe.window('thrusters/hfl/hydraulics', start, end)
    # The watchdog (0.5 s) brings hfl back to rest; its diagnostics of the window (1 Hz)
    # have arrived once one stamped 1.5 s after the window did.
    return wrenches, hydraulics, fell_behind(probe, 'hfl', start, end + 1.5)


def test_6000_N_step_settles_with_the_papers_rise_and_the_rate_limit(quantum):
    # A step the fleet could not keep real time for (reported) is tried again, twice.
    skips = []
    for _ in range(3):
        wrenches, hydraulics, skipped = step_to_6000_N(quantum)
        times = np.array([stamp_s(w) for w in wrenches])
        stamps_ns = np.array([w.header.stamp.sec * 10**9 + w.header.stamp.nanosec
                              for w in wrenches])
        gaps, rest = np.divmod(np.diff(stamps_ns), 10_000_000)     # the 100 Hz grid
        assert not rest.any() and gaps.min() >= 1
        if not skipped:
            break
        skips.append('; '.join(skipped))
    else:
        pytest.skip(f'the machine is too busy to tell: the fleet fell behind in 3 tries: '
                    f'{skips}')
    thrust = np.array([w.wrench.force.x for w in wrenches])
    assert len(wrenches) >= 140                                    # 100 Hz publishing
    assert gaps.max() == 1                                         # nothing lost on the way
    assert np.all(np.diff(times) > 0)
    assert thrust[-1] == pytest.approx(6000.0, rel=0.03)           # Fig. 8, eq. (12)
    rate = np.diff(thrust) / np.diff(times)
    assert rate.max() <= 40000.0 * 1.02                            # eq. (15) at the output
    assert rate.max() >= 0.7 * 40000.0                             # and the hydraulics follow
    # The desired thrust ramps at the rate limit: 6000 N takes 0.15 s.
    desired = np.array([h.data[FIELD['desired_thrust_N']] for h in hydraulics])
    t_h = np.array([h.data[FIELD['t_s']] for h in hydraulics])
    ramp = np.flatnonzero((desired > 0) & (desired < 6000))
    assert len(ramp) >= 5
    assert np.diff(desired[ramp]) / np.diff(t_h[ramp]) == pytest.approx(40000.0, rel=1e-3)
    assert 'rate_limited' in decode_limits(hydraulics[np.flatnonzero(desired > 100)[0]].data[
        FIELD['limits']])
    # The S-shaped rise of Figs. 6-8: the thrust lags the ramp, then catches up (30 ms on).
    first = np.flatnonzero(desired > 0)[0]
    later = np.searchsorted(t_h, t_h[first] + 0.03 + 1e-6) - 1
    assert hydraulics[later].data[FIELD['thrust_N']] < 0.3 * desired[later]
    # Torque reacts about the thruster axis (right-handed propeller: negative).
    assert wrenches[-1].wrench.torque.x == pytest.approx(-150.0, rel=0.03)


def test_watchdog_ramps_to_zero_and_diagnostics_say_so(quantum):
    stream(quantum, Float64, thrust_command(['vfl'], 3000.0), duration_s=1.0)
    # The last command went out after this: the fleet received it no earlier.
    stopped = quantum.published_s['thrusters/vfl/cmd_thrust']
    hydraulics = quantum.window('thrusters/vfl/hydraulics', stopped, stopped + 2.0)
    desired = np.array([h.data[FIELD['desired_thrust_N']] for h in hydraulics])
    t_h = np.array([h.data[FIELD['t_s']] for h in hydraulics])
    assert desired[0] == pytest.approx(3000.0)
    assert desired[-1] == 0.0
    start_ramp = t_h[np.flatnonzero(desired < 3000.0)[0]]
    # cmd_timeout_s = 0.5 after the last command's arrival; up to 0.15 s for delivery.
    assert 0.5 <= start_ramp - stopped <= 0.65
    # Down within the HTE300BA-23's rate limit: never faster than 50 kN/s between samples.
    slope = np.diff(desired) / np.diff(t_h)
    assert slope.min() >= -50000.0 * (1 + 1e-4)   # float seconds since 1970: ~1e-7 s
    assert 'command_stale' in decode_limits(hydraulics[-1].data[FIELD['limits']])
    status = diagnostics(quantum, 'vfl', stopped, stopped + 2.0)
    assert any(s.level == b'\x01' and 'command stale' in s.message for s in status)


def test_nan_and_inf_are_rejected_and_the_last_command_holds(quantum):
    start = now_s()
    stream(quantum, Float64, thrust_command(['hfr'], 2000.0), duration_s=1.0)
    before = int(values(status_after(quantum, 'hfr', start))['rejected_commands'])
    # The wait for that 1 Hz status may outlast cmd_timeout_s (0.5 s) on a busy machine:
    # 2000 N again just before the bad ones, so that the hold is the last good command's.
    stream(quantum, Float64, thrust_command(['hfr'], 2000.0), duration_s=0.1)
    since = now_s()
    sent = sum(stream(quantum, Float64, thrust_command(['hfr'], bad), duration_s=0.1)
               for bad in (math.nan, math.inf, -math.inf))   # 0.3 s: within cmd_timeout_s
    end = quantum.published_s['thrusters/hfr/cmd_thrust']
    hydraulics = quantum.window('thrusters/hfr/hydraulics', since, end)
    held = [h.data[FIELD['desired_thrust_N']] for h in hydraulics]
    assert held and all(v == 2000.0 for v in held), held
    assert all(math.isfinite(v) for h in hydraulics for v in h.data)

    def counted():
        status = quantum.messages('/diagnostics', where=of('hfr'))[-1].status[0]
        return int(values(status)['rejected_commands']) - before >= sent and status
    status = wait_until(counted, 10.0, 'every bad command counted')
    assert sent >= 15 and int(values(status)['rejected_commands']) - before == sent  # reliable
    # And diagnostics say so, with the count and the reason, while it goes on.
    assert status.level == b'\x01'
    assert f'{before + sent} commands rejected' in status.message, status.message
    assert 'is not finite' in status.message and 'is not finite' in values(status)['last_rejected']
    stream(quantum, Float64, thrust_command(['hfr'], 0.0), duration_s=0.3)


def test_a_steady_nan_stream_is_reported_as_rejected_while_it_lasts(quantum):
    # No valid command at all for 2.5 s: beyond the watchdog, but the diagnostics must say
    # that commands arrive and are rejected, not only that none came (or that all is idle).
    sent = stream(quantum, Float64, thrust_command(['vrl'], math.nan), duration_s=2.5)
    end = quantum.published_s['thrusters/vrl/cmd_thrust']
    during = diagnostics(quantum, 'vrl', end - 1.8, end)
    assert during and all(s.level == b'\x01' and 'commands rejected' in s.message
                          and 'thrust nan is not finite' in s.message for s in during), during
    # Rejections stop: two seconds after the last (REJECTIONS_REPORTED_S) they are history.
    def first_clean():
        arrays = [a for a in quantum.stamped('/diagnostics', end, where=of('vrl'))
                  if 'rejected' not in a.status[0].message]
        return arrays[0] if arrays else None
    clean = wait_until(first_clean, 10.0, 'a vrl status without rejections')
    assert 2.0 <= stamp_s(clean) - end <= 3.5
    # Every one counted that arrived: under CPU load the depth-10 queues may drop a few of the
    # 250 sent at 100 Hz (a transport matter; the exact count is the paced test's above).
    assert 0.9 * sent <= int(values(clean.status[0])['rejected_commands'])


def test_unusable_joint_state_commands_are_rejected_and_counted(quantum, fleet):
    """Each thruster rejects what names it unusably; names of no thruster are the fleet's."""
    start = now_s()
    named = {'vfr': 'names but', 'vrr': 'names but', 'hrl': 'no effort', 'hrr': 'twice'}
    bad = [JointState(name=['vfr', 'vrr'], effort=[1000.0]),         # which effort is whose?
           JointState(name=['hrl'], position=[0.0]),                 # no effort
           JointState(name=['hrr', 'hrr_joint'], effort=[100.0, 200.0]),   # hrr twice
           JointState(name=['hfl', 'nope'], effort=[500.0, 1.0]),    # nope: no thruster
           JointState(effort=[1.0])]                                 # names nobody
    quantum.publish(JointState, 'cmd_thrust', JointState(name=['hfl'], effort=[500.0]))
    quantum.wait_for_matched('cmd_thrust', 1)          # the supervisor takes it for all 8
    before = {name: int(values(status_after(quantum, name, start))['rejected_commands'])
              for name in [*named, 'vfl', 'hfl', 'fleet']}
    sent = 50
    for _ in range(sent):
        for message in bad:      # 100 Hz on the topic, as a controller (queues of 10)
            quantum.publish(JointState, 'cmd_thrust', message)
            time.sleep(0.01)
    end = quantum.published_s['cmd_thrust']
    # hfl takes its part of the message that also names 'nope'. (The last sample: a fleet
    # that falls behind catches up in one longer tick, so any stretch may hold none.)
    hfl = quantum.window('thrusters/hfl/hydraulics', start, end)[-1]
    assert hfl.data[FIELD['desired_thrust_N']] == 500.0

    def latest(name):
        return quantum.messages('/diagnostics', where=of(name))[-1].status[0]

    def delta(name):
        return int(values(latest(name))['rejected_commands']) - before[name]
    wait_until(lambda: all(delta(name) >= sent for name in named) and delta('fleet') >= 2 * sent,
               10.0,
               lambda: f'rejections counted: { {n: delta(n) for n in [*named, "fleet"]} }')
    assert {name: delta(name) for name in [*named, 'fleet', 'vfl', 'hfl']} == {
        **{name: sent for name in named}, 'fleet': 2 * sent, 'vfl': 0, 'hfl': 0}
    for name, reason in named.items():
        status = latest(name)
        assert status.level == b'\x01' and 'commands rejected' in status.message
        assert reason in status.message, status.message
    status = latest('fleet')
    assert status.level == b'\x01' and 'commands rejected' in status.message, status.message
    assert 'names no thruster' in status.message                    # the last of each round
    assert 'JointState on cmd_thrust names nope: no thruster of' in fleet.output()  # the first
    stream(quantum, Float64, thrust_command(['hfl'], 0.0), duration_s=0.3)


def test_out_of_range_command_is_saturated_and_flagged(quantum):
    since = now_s()
    stream(quantum, Float64, thrust_command(['hrl'], 9000.0), duration_s=1.2)
    hydraulics = quantum.window('thrusters/hrl/hydraulics', since,
                                quantum.published_s['thrusters/hrl/cmd_thrust'])
    assert max(h.data[FIELD['desired_thrust_N']] for h in hydraulics) == 6000.0
    assert 'command_saturated' in decode_limits(hydraulics[-1].data[FIELD['limits']])
    assert hydraulics[-1].data[FIELD['thrust_N']] < 6000.0 * 1.03
    stream(quantum, Float64, thrust_command(['hrl'], 0.0), duration_s=0.3)


#: A thrust has settled when its last SETTLED_TICKS thrust_wrench are within SETTLED_N of each
#: other and within 2 % of the command (each command here is within the thruster's range).
SETTLED_TICKS, SETTLED_N = 10, 1.0


def settle_body(probe, commands, min_s=1.6):
    """Stream ``commands`` (at least ``min_s``) until every commanded thruster's thrust has
    settled at its command (the rate limit and the lags take about a second of the fleet's
    time; a loaded machine may hand it the commands later); the body wrench of a tick after
    that, and each thruster's of that tick."""
    since = now_s()
    targets = {topic.split('/')[1]: message.data for topic, message in commands.items()}

    def settled():
        for name, target in targets.items():
            forces = [m.wrench.force.x for m in
                      probe.messages(f'thrusters/{name}/thrust_wrench')[-SETTLED_TICKS:]
                      if stamp_s(m) >= since]
            if (len(forces) < SETTLED_TICKS or max(forces) - min(forces) > SETTLED_N
                    or abs(forces[-1] - target) > 0.02 * abs(target) + SETTLED_N):
                return False
        return True
    stream_until(probe, Float64, commands, settled, min_s=min_s,
                 what=f'the thrusts {targets} settled')
    last = probe.messages('body_wrench')[-1]
    body = last.wrench
    # The fleet sums one tick's wrenches: the thrusters' of the body wrench's stamp.
    tick = stamp_s(last)
    thrusters = {name: probe.window(f'thrusters/{name}/thrust_wrench', tick, tick)[0].wrench
                 for name in HORIZONTAL + VERTICAL}
    return np.array([body.force.x, body.force.y, body.force.z,
                     body.torque.x, body.torque.y, body.torque.z]), thrusters


def test_body_wrench_matches_a_hand_calculation(quantum):
    # All four horizontals forward: pure surge, 4 T cos 45 deg.
    forward, thrusters = settle_body(quantum, {**thrust_command(HORIZONTAL, 4000.0),
                                               **thrust_command(VERTICAL, 0.0)})
    thrust = thrusters['hfl'].force.x
    assert thrust == pytest.approx(4000.0, rel=0.02)
    assert forward[0] == pytest.approx(4 * thrust * math.cos(math.pi / 4), rel=1e-3)
    assert np.abs(forward[1:]).max() < 1.0
    # Front pair forward, rear pair astern... here: hfl, hrr astern, hfr, hrl ahead is pure
    # sway to the left; its moment about z cancels because the pairs are symmetric.
    sway, _ = settle_body(quantum, {**thrust_command(['hfl', 'hrr'], -3000.0),
                                    **thrust_command(['hfr', 'hrl'], 3000.0),
                                    **thrust_command(VERTICAL, 0.0)})
    assert sway[1] == pytest.approx(4 * 3000.0 * math.cos(math.pi / 4), rel=0.03)
    assert abs(sway[0]) < 1.0 and abs(sway[5]) < 1.0
    # All verticals up: pure heave; front up, rear down: pitch (nose up is -My).
    heave, _ = settle_body(quantum, {**thrust_command(HORIZONTAL, 0.0),
                                     **thrust_command(VERTICAL, 2000.0)})
    assert heave[2] == pytest.approx(4 * 2000.0, rel=0.03)
    assert np.abs(heave[[0, 1, 3, 4, 5]]).max() < 1.0
    pitch, thrusters = settle_body(quantum, {**thrust_command(['vfl', 'vfr'], 2000.0),
                                             **thrust_command(['vrl', 'vrr'], -2000.0)})
    vertical_thrust = thrusters['vfl'].force.x
    assert pitch[4] == pytest.approx(-4 * 0.75 * vertical_thrust, rel=1e-3)
    assert abs(pitch[2]) < 1.0
    # And in general: B T + torques, with B from the layout file.
    layout = load_layout('quantum')
    thrusts = [thrusters[n] for n in layout.names]
    expected = layout.body_wrench([w.force.x for w in thrusts], [w.torque.x for w in thrusts])
    np.testing.assert_allclose(pitch, expected, atol=1.0)
    stream(quantum, Float64, thrust_command(VERTICAL, 0.0), duration_s=0.3)


def test_joint_state_commands_drive_the_fleet(quantum):
    since = now_s()
    command = JointState(name=['hfl', 'hrr_joint'], effort=[1500.0, -2500.0])
    stream(quantum, JointState, {'cmd_thrust': command}, duration_s=1.5)
    end = quantum.published_s['cmd_thrust']

    def thrust(name):
        return quantum.window(f'thrusters/{name}/thrust_wrench', since, end)[-1].wrench.force.x
    hfl, hrr, hfr = thrust('hfl'), thrust('hrr'), thrust('hfr')
    assert hfl == pytest.approx(1500.0, rel=0.03)
    assert hrr == pytest.approx(-2500.0, rel=0.03)
    assert abs(hfr) < 50.0


def test_fleet_diagnostics(quantum):
    # OK once nothing is wrong: an earlier test's rejected commands are reported for 2 s.
    since = now_s()

    def ok():
        statuses = [a.status[0] for a in quantum.stamped('/diagnostics', since, where=of('fleet'))]
        return [s for s in statuses if s.level == b'\x00']
    def last():
        return quantum.messages('/diagnostics', where=of('fleet'))[-1].status[0].message
    fleet = wait_until(ok, 10.0, lambda: f'fleet status OK (last: {last()})')[-1]
    assert values(fleet)['reporting'] == '8/8'
