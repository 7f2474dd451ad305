"""The closed loop out of the box: fleet (vehicle, own clock, allocator) + example controller.

Two processes over real DDS, both on the fleet's simulated time, in lock-step at
real-time factor 0.  The expectation is the issue's: the example controller brings the
vehicle to a setpoint 3 m ahead, 2 m down and at heading 45 degrees, within 1 cm and
0.5 degrees, and holds it; also with one horizontal thruster failed (enabled:=false),
which the allocator leaves out: it sends hfl nothing and the other horizontal thrusters
carry the surge and the yaw.  Judged on odom's own stamps (simulated seconds).
"""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from rosutil import Process, stamp_s

SETPOINT = np.array([3.0, 0.0, -2.0])
HEADING_DEG = 45.0
HOLD_FROM_S, HOLD_TO_S = 25.0, 30.0
HORIZONTAL = ('hfl', 'hfr', 'hrl', 'hrr')


def _heading_deg(q) -> float:
    return math.degrees(math.atan2(2.0 * (q.w * q.z + q.x * q.y),
                                   1.0 - 2.0 * (q.y * q.y + q.z * q.z)))


def _assert_the_horizontal_thrusters_carry_it(probe, failed):
    """The allocator sends the failed thruster exactly nothing and the others carry the
    surge and the yaw; its diagnostics name the failed one.

    All four healthy, each takes more than 1 kN on the way (the controller asks up to
    8 kN).  With hfl out, hrr, the only one left on hfl's axis (the diagonal pairs are
    parallel), and hrl take more than 1 kN, and hfr a share (the three are the only
    solution for Fx, Fy, Mz)."""
    sent = {name: [m.data for m in probe.messages(f'thrusters/{name}/cmd_thrust')]
            for name in HORIZONTAL}
    assert all(len(values) > 100 for values in sent.values()), {
        n: len(v) for n, v in sent.items()}
    for name, values in sent.items():
        if name == failed:
            assert max(abs(v) for v in values) == 0.0, (name, max(values), min(values))
        else:
            least = 100.0 if (failed, name) == ('hfl', 'hfr') else 1000.0
            assert max(abs(v) for v in values) > least, (name, max(values), min(values))
    allocator = [status.message for array in probe.messages('/diagnostics')
                 for status in array.status if status.name == 'thruster_sim: allocator'
                 and status.message != 'no cycle yet']
    assert allocator, 'no allocator status on /diagnostics'
    if failed:
        assert all(f'disabled: {failed}' in message for message in allocator), allocator
    else:
        assert not any('disabled' in message for message in allocator), allocator


@pytest.mark.parametrize('failure', [[], ['-p', 'thruster_hfl:enabled:=false']],
                         ids=['all thrusters', 'hfl failed'])
def test_the_example_controller_reaches_and_holds_the_setpoint(probe, tmp_path, failure):
    probe.listen(Odometry, 'odom')
    probe.listen(Clock, '/clock')
    probe.listen(DiagnosticArray, '/diagnostics')
    # The allocator's thrusts: the fleet publishes them for a subscriber outside its process.
    for name in HORIZONTAL:
        probe.listen(Float64, f'thrusters/{name}/cmd_thrust')
    fleet = Process('fleet', '-p', 'clock:=true', '-p', 'real_time_factor:=0',
                    '-p', 'vehicle:=true', '-p', 'allocator:=true', '-p', 'record:=false',
                    '-p', 'thruster_telemetry_rate_hz:=10', *failure, log_dir=tmp_path)
    # The fleet holds /clock at 0 until a controller is there, publishing it: once it has
    # reached the probe, the fleet has matched the probe's subscriptions, odom among them.
    probe.wait_for('/clock', 1, timeout=120)
    controller = Process('controller', '-p', 'use_sim_time:=true',
                         '-p', f'setpoint_x_m:={SETPOINT[0]}',
                         '-p', f'setpoint_y_m:={SETPOINT[1]}',
                         '-p', f'setpoint_z_m:={SETPOINT[2]}',
                         '-p', f'setpoint_yaw_deg:={HEADING_DEG}', log_dir=tmp_path)
    try:
        held = probe.window('odom', HOLD_FROM_S, HOLD_TO_S, timeout=240)
    finally:
        assert controller.stop(signal.SIGINT) == 0, controller.output()
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    _assert_the_horizontal_thrusters_carry_it(probe, failed='hfl' if failure else None)
    # Every period of the hold window (100 Hz of simulated time), none lost.
    assert len(held) == round((HOLD_TO_S - HOLD_FROM_S) * 100) + 1
    # It started far away: at the origin (3.6 m off), seen within its first simulated second.
    start = probe.stamped('odom', 0.0, 1.0)[0].pose.pose.position
    assert np.linalg.norm(np.array([start.x, start.y, start.z]) - SETPOINT) > 3.0
    position = np.array([[m.pose.pose.position.x, m.pose.pose.position.y,
                          m.pose.pose.position.z] for m in held])
    heading = np.array([_heading_deg(m.pose.pose.orientation) for m in held])
    error = np.linalg.norm(position - SETPOINT, axis=1)
    assert error.max() < 0.01, (error.max(), position[error.argmax()])
    assert np.abs(heading - HEADING_DEG).max() < 0.5, heading
    assert 'within' not in fleet.output()           # no lock-step wait timed out
    assert [stamp_s(m) for m in held] == pytest.approx(
        np.arange(HOLD_FROM_S, HOLD_TO_S + 1e-9, 0.01))
