"""The standalone ``allocator`` executable: its settings at start-up and at run time, its inputs.

The allocator needs no fleet: ``achieved_wrench`` is B T of the thrusts it sends.
"""

import signal
import statistics

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Wrench, WrenchStamped
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from rosutil import Process, now_s, parameter_client, stamp_s, stream, wait_until
from test_fleet_processes import wait_future


def of_allocator(array):
    """Selects the /diagnostics arrays of the allocator."""
    return any(s.name == 'thruster_sim: allocator' for s in array.status)


def allocator_status(array):
    return next(s for s in array.status if s.name == 'thruster_sim: allocator')


def surge(value, frame=None):
    message = Wrench() if frame is None else WrenchStamped()
    (message.wrench if frame is not None else message).force.x = float(value)
    if frame is not None:
        message.header.frame_id = frame
    return message


@pytest.fixture(scope='module')
def allocator(tmp_path_factory, ros):
    process = Process('allocator', '-p', 'rate_hz:=50', '-p', 'disabled_thrusters:=[hfl]',
                      log_dir=tmp_path_factory.mktemp('allocator'))
    yield process
    assert process.stop(signal.SIGINT) == 0, process.output()
    assert 'Traceback' not in process.output()


@pytest.fixture
def live(allocator, probe):
    probe.listen(WrenchStamped, 'achieved_wrench')
    probe.listen(Float64, 'thrusters/hfl/cmd_thrust')
    probe.listen(DiagnosticArray, '/diagnostics')
    probe.wait_for('achieved_wrench', 5, timeout=30)
    probe.wait_for_subscribers('cmd_wrench')
    probe.wait_for_subscribers('cmd_wrench_stamped')
    client = parameter_client(probe, 'thrust_allocator')
    return probe, client


def test_rate_and_disabled_thrusters_from_the_command_line(live):
    probe, _ = live
    start = now_s()
    stream(probe, Wrench, {'cmd_wrench': surge(2000.0)}, 1.0)
    achieved = probe.window('achieved_wrench', start, probe.published_s['cmd_wrench'])
    # rate_hz:=50 (an integer): cycles 20 ms apart by the stamps.  The median interval, not
    # the count over the window: on a busy machine a timer that is late by more than a
    # period skips the cycles it missed, which is no change of the rate asked.
    stamps = [stamp_s(m) for m in achieved]
    assert len(stamps) > 20
    assert statistics.median(np.diff(stamps)) == pytest.approx(1 / 50.0, rel=0.05)
    # 2000 N of surge is in reach of the other seven thrusters: delivered exactly, hfl idle.
    assert achieved[-1].wrench.force.x == pytest.approx(2000.0, abs=1e-3)
    # Each cycle sends hfl's thrust before its achieved wrench: (at least) one per cycle.
    hfl = wait_until(lambda: len(probe.messages('thrusters/hfl/cmd_thrust')) >= len(achieved)
                     and probe.messages('thrusters/hfl/cmd_thrust'), 10.0,
                     lambda: f'hfl: {len(probe.messages("thrusters/hfl/cmd_thrust"))} of '
                     f'{len(achieved)} thrust commands')
    assert all(m.data == 0.0 for m in hfl)


def test_cmd_wrench_stamped_in_base_link_is_allocated_and_another_frame_refused(live):
    probe, _ = live
    start = now_s()
    stream(probe, WrenchStamped, {'cmd_wrench_stamped': surge(1500.0, 'base_link')}, 0.6)
    accepted_at = probe.published_s['cmd_wrench_stamped']
    accepted = probe.window('achieved_wrench', start, accepted_at)
    assert accepted[-1].wrench.force.x == pytest.approx(1500.0, abs=1e-3)
    refused_from = now_s()
    stream(probe, WrenchStamped, {'cmd_wrench_stamped': surge(3000.0, 'odom')}, 0.3)
    refused_at = now_s()
    # While the odom requests came, the allocator held 1500 N, to the last cycle within
    # wrench_timeout_s (0.5 s) of the last accepted request: it arrived after accepted_at.
    held = probe.window('achieved_wrench', refused_from, min(refused_at, accepted_at + 0.49))
    assert held
    assert all(m.wrench.force.x == pytest.approx(1500.0, abs=1e-3) for m in held)
    assert held[-1].wrench.force.x == pytest.approx(1500.0, abs=1e-3)

    def reported():
        reports = [allocator_status(a) for a in probe.stamped('/diagnostics', refused_at,
                                                              where=of_allocator)]
        return reports and int({kv.key: kv.value for kv in reports[-1].values}[
            'rejected_requests']) >= 1 and reports[-1]
    wait_until(reported, 15.0, 'a report stamped after the refused requests counting them')


def test_wrench_timeout_set_at_run_time(live):
    probe, client = live
    result = wait_future(client.set_parameters([Parameter('wrench_timeout_s',
                                                          value=0.2)])).results[0]
    assert result.successful, result.reason
    try:
        start = now_s()
        stream(probe, Wrench, {'cmd_wrench': surge(200.0)}, 0.5)
        last_sent = probe.published_s['cmd_wrench']     # just before the last request went out
        # 40 cycles on from the last request (50 Hz): long after any timeout.
        achieved = probe.window('achieved_wrench', start, last_sent + 0.8)
        pushing = [stamp_s(m) for m in achieved if m.wrench.force.x > 100.0]
        # 200 N asked: a few tens of N per thruster, far inside one cycle's rate limit, so the
        # surge ends one cycle after the 0.2 s timeout (the default would hold it 0.5 s).
        assert last_sent + 0.2 - 0.05 <= pushing[-1] <= last_sent + 0.2 + 0.1
        assert achieved[-1].wrench.force.x == 0.0
    finally:
        assert wait_future(client.set_parameters([Parameter('wrench_timeout_s', value=0.5)])
                           ).results[0].successful


def test_disabling_every_thruster_is_refused_and_changes_nothing(live, allocator):
    probe, client = live
    names = ['hfl', 'hfr', 'hrl', 'hrr', 'vfl', 'vfr', 'vrl', 'vrr']
    result = wait_future(client.set_parameters([Parameter('disabled_thrusters',
                                                          value=names)])).results[0]
    assert not result.successful and 'at least one' in result.reason
    value = wait_future(client.get_parameters(['disabled_thrusters'])).values[0]
    assert list(value.string_array_value) == ['hfl']
    # The allocator goes on allocating with the seven it had.
    start = now_s()
    stream(probe, Wrench, {'cmd_wrench': surge(2000.0)}, 0.6)
    assert probe.window('achieved_wrench', start, probe.published_s['cmd_wrench'])[
        -1].wrench.force.x == pytest.approx(2000.0, abs=1e-3)
    assert allocator.popen.poll() is None
