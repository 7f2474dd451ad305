"""The fleet's own clock (clock:=true) and the thruster telemetry rate, over real DDS.

Expectations come from the settings themselves: a 100 Hz publish rate is one /clock
and one body wrench per 10 ms of simulated time; a telemetry rate of 10 Hz is one
hydraulics row per 100 ms; a real-time factor k is k simulated seconds per wall
second (measured from /clock's stamps against the middleware's receive times, loosely:
the machine is shared); lock-step is judged by two runs giving identical outputs, with a controller in the
test's process and with the shipped ``controller`` in its own.
"""

from __future__ import annotations

import math
import signal
import subprocess
import threading

import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from installed import executable
from rosutil import Process, stamp_s, wait_until

PERIOD_S = 0.01


def _on_grid(stamps, step_s):
    return all(abs(s / step_s - round(s / step_s)) < 1e-6 for s in stamps)


def test_clock_publishes_every_period_and_telemetry_at_its_own_rate(probe, tmp_path):
    fleet = Process('fleet', '-p', 'clock:=true', '-p', 'real_time_factor:=2',
                    '-p', 'thruster_telemetry_rate_hz:=10', '-p', 'record:=false',
                    log_dir=tmp_path)
    try:
        probe.listen(Clock, '/clock')
        probe.listen(WrenchStamped, 'body_wrench')
        probe.listen(Float64MultiArray, 'thrusters/hfl/hydraulics')
        probe.listen(WrenchStamped, 'thrusters/vrr/thrust_wrench')
        # A window of one simulated second, away from the start (discovery).
        probe.wait_for_stamp('/clock', 1.0, timeout=60)
        start = math.floor(stamp_s(probe.messages('/clock')[-1])) + 1.0
        end = start + 1.0
        clocks = [stamp_s(m) for m in probe.window('/clock', start + 1e-6, end, timeout=60)]
        body = [stamp_s(m) for m in probe.window('body_wrench', start + 1e-6, end, timeout=60)]
        rows = [stamp_s(m) for m in probe.window('thrusters/hfl/hydraulics', start + 1e-6,
                                                  end, timeout=60)]
        wrenches = [stamp_s(m) for m in probe.window('thrusters/vrr/thrust_wrench',
                                                      start + 1e-6, end, timeout=60)]
    finally:
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    # /clock and body_wrench: every 10 ms of sim time, on the grid from 0, none twice.
    assert len(clocks) == 100 and len(set(clocks)) == 100, clocks
    assert _on_grid(clocks, PERIOD_S)
    assert sorted(body) == sorted(clocks)
    # Thruster telemetry: 10 Hz, on the 100 ms grid.
    assert len(rows) == 10 and _on_grid(rows, 0.1), rows
    assert len(wrenches) == 10 and _on_grid(wrenches, 0.1), wrenches


def _real_time_factor(probe, topic, wall_s):
    """Simulated seconds per wall second between two /clock messages ``wall_s`` apart."""
    probe.wait_for(topic, 5, timeout=60)
    first_wall, first = probe.received[topic][-1][0], stamp_s(probe.received[topic][-1][1])
    wait_until(lambda: probe.received[topic][-1][0] - first_wall >= wall_s, wall_s + 30,
               'the clock running')
    last_wall, last = probe.received[topic][-1][0], stamp_s(probe.received[topic][-1][1])
    return (last - first) / (last_wall - first_wall)


def test_real_time_factor_4_runs_about_four_times_faster_than_the_wall(probe, tmp_path):
    fleet = Process('fleet', '-p', 'clock:=true', '-p', 'real_time_factor:=4',
                    '-p', 'record:=false', log_dir=tmp_path)
    try:
        probe.listen(Clock, '/clock')
        factor = _real_time_factor(probe, '/clock', 3.0)
    finally:
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    # At most 4 (the schedule), at least 2 on a shared 2-core machine.
    assert 2.0 <= factor <= 4.5, factor


class _Answerer:
    """A controller in the probe's process: answers each body wrench stamped t with a
    request stamped t that depends on it, until ``until_s`` of sim time."""

    def __init__(self, probe, until_s: float) -> None:
        self.probe, self.until_s = probe, until_s
        self.answers = []
        self.done = threading.Event()
        self.publisher = probe.create_publisher(WrenchStamped, 'cmd_wrench_stamped', 10)
        probe.create_subscription(WrenchStamped, 'body_wrench', self._on_body,
                                  QoSProfile(depth=5000))

    def _on_body(self, message) -> None:
        t = stamp_s(message)
        if t > self.until_s:
            self.done.set()
            return
        request = WrenchStamped()
        request.header.stamp = message.header.stamp
        request.header.frame_id = 'base_link'
        # Surge and yaw that change with time and with what the thrusters delivered.
        request.wrench.force.x = 3000.0 * math.sin(2 * math.pi * t / 1.5)
        request.wrench.force.z = 0.5 * message.wrench.force.x
        request.wrench.torque.z = 2000.0 * math.cos(2 * math.pi * t / 0.7)
        self.answers.append(t)
        self.publisher.publish(request)


def _lockstep_run(probe, tmp_path, until_s):
    probe.listen(WrenchStamped, 'achieved_wrench')
    probe.listen(Float64MultiArray, 'thrusters/hfl/hydraulics')
    answerer = _Answerer(probe, until_s)
    fleet = Process('fleet', '-p', 'clock:=true', '-p', 'real_time_factor:=0',
                    '-p', 'allocator:=true', '-p', 'record:=false', log_dir=tmp_path)
    try:
        assert answerer.done.wait(120), fleet.output()
        rows = probe.window('thrusters/hfl/hydraulics', 0.0, until_s, timeout=60)
    finally:
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    return answerer.answers, [tuple(m.data) for m in rows], fleet.output()


def test_lockstep_is_deterministic_and_closes_the_loop(ros, tmp_path):
    from rosutil import Probe
    runs = []
    for run in range(2):
        probe = Probe(f'test_lockstep_{run}')
        try:
            probe.listen(WrenchStamped, 'body_wrench')
            answers, rows, output = _lockstep_run(probe, tmp_path, until_s=2.0)
            body = [(stamp_s(m), m.wrench.force.x, m.wrench.force.z, m.wrench.torque.z)
                    for m in probe.stamped('body_wrench', 0.0, 2.0)]
        finally:
            probe.close()
        # The first outputs may be offered more than once (until the controller answers):
        # one of each stamp.
        answers = sorted(set(answers))
        body = list({b[0]: b for b in body}.values())
        rows = list({r[0]: r for r in rows}.values())
        # Every period of the first 2 s answered, from the first one: lock-step, no timeout.
        assert answers == pytest.approx([PERIOD_S * k for k in range(1, 201)]), output
        assert 'within' not in output, output       # no "no answer ... within" warning
        assert len(body) == 200
        runs.append((body, rows))
    (body_a, rows_a), (body_b, rows_b) = runs
    assert body_a == body_b
    assert rows_a == rows_b and len(rows_a) == 200
    # The requests reached the thrusters: surge follows the asked sine.
    assert max(abs(b[1]) for b in body_a) > 1000.0


def _odom_values(message) -> tuple:
    pose, twist = message.pose.pose, message.twist.twist
    return (message.header.frame_id, message.child_frame_id,
            pose.position.x, pose.position.y, pose.position.z, pose.orientation.x,
            pose.orientation.y, pose.orientation.z, pose.orientation.w,
            twist.linear.x, twist.linear.y, twist.linear.z,
            twist.angular.x, twist.angular.y, twist.angular.z)


def _wrench_values(message) -> tuple:
    f, t = message.wrench.force, message.wrench.torque
    return (message.header.frame_id, f.x, f.y, f.z, t.x, t.y, t.z)


def _one_per_stamp(messages, values) -> dict:
    """stamp -> values; a stamp offered more than once (before the controller's first
    answer) must carry the same values every time."""
    by_stamp = {}
    for message in messages:
        stamp, value = stamp_s(message), values(message)
        assert by_stamp.setdefault(stamp, value) == value, (stamp, by_stamp[stamp], value)
    return by_stamp


def _vehicle_run(probe, tmp_path, until_s):
    """The fleet with the vehicle and the shipped controller (its own process, sim time)."""
    probe.listen(Odometry, 'odom')
    probe.listen(WrenchStamped, 'body_wrench')
    probe.listen(Clock, '/clock')
    fleet = Process('fleet', '-p', 'clock:=true', '-p', 'real_time_factor:=0',
                    '-p', 'vehicle:=true', '-p', 'allocator:=true', '-p', 'record:=false',
                    '-p', 'thruster_telemetry_rate_hz:=10', log_dir=tmp_path)
    controller = None
    try:
        # /clock at 0 reached the probe: the fleet has matched its subscriptions.
        probe.wait_for('/clock', 1, timeout=60)
        controller = Process('controller', '-p', 'use_sim_time:=true', '-p', 'setpoint_x_m:=3.0',
                             '-p', 'setpoint_z_m:=-2.0', '-p', 'setpoint_yaw_deg:=45.0',
                             log_dir=tmp_path)
        odom = probe.window('odom', 0.0, until_s, timeout=120)
        body = probe.window('body_wrench', 0.0, until_s, timeout=60)
    finally:
        if controller is not None:
            assert controller.stop(signal.SIGINT) == 0, controller.output()
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    return (_one_per_stamp(odom, _odom_values), _one_per_stamp(body, _wrench_values),
            fleet.output())


def test_lockstep_with_the_vehicle_and_the_controller_process_is_deterministic(ros, tmp_path):
    from rosutil import Probe
    until_s = 3.0
    runs = []
    for run in range(2):
        probe = Probe(f'test_vehicle_lockstep_{run}')
        try:
            odom, body, output = _vehicle_run(probe, tmp_path, until_s)
        finally:
            probe.close()
        assert 'within' not in output, output       # no lock-step wait timed out
        # every period of simulated time, none lost (100 Hz)
        for stamps in (sorted(odom), sorted(body)):
            assert len(stamps) >= round(until_s / PERIOD_S), stamps[:3]
            assert all(abs(b - a - PERIOD_S) < 1e-9 for a, b in zip(stamps, stamps[1:])), stamps
        runs.append((odom, body))
    (odom_a, body_a), (odom_b, body_b) = runs
    # the fleet's side bit for bit, stamp by stamp
    assert sorted(odom_a) == sorted(odom_b) and sorted(body_a) == sorted(body_b)
    assert [t for t in sorted(odom_a) if odom_a[t] != odom_b[t]] == []
    assert [t for t in sorted(body_a) if body_a[t] != body_b[t]] == []
    # the loop is closed: the controller's requests moved the vehicle towards the setpoint
    # (3 m ahead, 2 m down, 45 degrees) through the thrusters
    last = odom_a[max(odom_a)]
    assert last[2] > 0.05 and last[4] < -0.05, last
    assert max(abs(values[1]) for values in body_a.values()) > 1000.0


@pytest.mark.parametrize('args, words', [
    (['-p', 'clock:=true', '-p', 'use_sim_time:=true'], ['use_sim_time', 'clock:=true']),
    (['-p', 'clock:=true', '-p', 'real_time_factor:=-1.0'], ['real_time_factor', '-1']),
    (['-p', 'thruster_telemetry_rate_hz:=30.0'], ['thruster_telemetry_rate_hz', '30',
                                                  'divisor']),
    (['-p', 'clock:=true', '-p', 'allocator:=true', '-p', 'rate_hz:=50.0'],
     ['rate_hz', '50', 'publish_rate_hz']),
])
def test_bad_clock_settings_are_one_line_and_exit_2(ros, args, words):
    result = subprocess.run([str(executable('fleet')), '--ros-args', '-p', 'record:=false',
                             *args], capture_output=True, text=True, timeout=60)
    output = result.stdout + result.stderr
    assert result.returncode == 2, output
    assert 'Traceback' not in output
    lines = [line for line in result.stderr.splitlines() if 'ERROR' in line or 'error' in line]
    assert len(lines) == 1, output
    for word in words:
        assert word in lines[0], output
