"""Settings at start-up, as a ROS user gives them to the installed executables.

A bad one: exit 2 and one line naming node, setting, value and what is allowed, no
traceback. Integers for decimal settings: accepted, and seen over ROS as doubles.
"""

import signal
import subprocess

import pytest
import yaml
from rcl_interfaces.msg import ParameterType

from installed import executable
from rosutil import Process, parameter_client
from test_fleet_processes import wait_future

def run(name, *ros_args, timeout=60):
    return subprocess.run([str(executable(name)), '--ros-args', *ros_args],
                          capture_output=True, text=True, timeout=timeout)


def the_error_line(result):
    """The one line that says what is wrong (stdout and stderr together)."""
    output = result.stdout + result.stderr
    assert result.returncode == 2, output
    assert 'Traceback' not in output, output
    errors = [line for line in output.splitlines() if '[ERROR]' in line]
    assert len(errors) == 1, output
    return errors[0]


@pytest.fixture(scope='module')
def paper_limit(repo):
    """The HTE380BA-32's eq. (12) limit, from its parameter file (the paper: 6000 N)."""
    data = yaml.safe_load((repo / 'config/thrusters/hte380ba_32.yaml').read_text())
    return data['constraints']['max_thrust_N']


def test_out_of_range_is_one_line_naming_node_setting_value_and_range(paper_limit, ros):
    line = the_error_line(run('fleet', '-p', 'record:=false',
                              '-p', 'thruster_hfl:max_thrust_N:=-100.0'))
    assert 'thruster_hfl' in line and 'max_thrust_N' in line and '-100.0' in line
    assert f'from 1 to {paper_limit:g} N' in line


@pytest.mark.parametrize('executable_name, args, words', [
    ('fleet', ['-p', 'thruster_vfl:control_curve:=paper'],
     ['thruster_vfl', 'control_curve', "'paper'", 'HTE300BA-23', 'refit']),
    ('thruster', ['-p', 'thruster_type:=hte300ba_23', '-p', 'control_curve:=paper'],
     ['thruster:', 'control_curve', "'paper'", 'HTE300BA-23', 'refit']),
    ('fleet', ['-p', 'thruster_hfl:max_thrust_N:=abc'],
     ['thruster_hfl', 'max_thrust_N', "'abc'", 'a number from 1 to 6000 N']),
    ('fleet', ['-p', 'thruster_hfl:enabled:=1'], ['thruster_hfl', 'enabled = 1', 'true or false']),
    ('fleet', ['-p', 'physics_rate_hz:=1050'],
     ['thruster_supervisor', 'physics_rate_hz', '1050', 'publish_rate_hz']),
    ('fleet', ['-p', 'physics_rate_hz:=50000'],
     ['thruster_supervisor', 'physics_rate_hz', '50000', 'from 10 to 20000 Hz']),
    ('allocator', ['-p', 'rate_hz:=0'], ['thrust_allocator', 'rate_hz', 'from 1 to 1000 Hz']),
    ('fleet', ['-p', 'vehicle:=true', '-p', 'vehicle_step_s:=0.003'],
     ['thruster_supervisor', 'vehicle_step_s = 0.003', 'physics step (0.001 s)',
      'publish period (0.01 s)']),
    ('fleet', ['-p', 'vehicle:=true', '-p', 'vehicle_step_s:=0.02'],
     ['thruster_supervisor', 'vehicle_step_s', '0.02', 'from 5e-05 to 0.01 s']),
    ('allocator', ['-p', 'disabled_thrusters:=[hfl, nope]'],
     ['thrust_allocator', 'disabled_thrusters', 'nope']),
    ('thruster', ['-p', 'propeller_handedness:=0'],
     ['thruster:', 'propeller_handedness = 0', 'one of 1, -1']),
    # Parameters rclpy would ignore silently: a setting the node does not have, a node the
    # process does not run.
    ('fleet', ['-p', 'thruster_hfl:max_thrust:=4000'],
     ['thruster_hfl', "no setting 'max_thrust'", 'max_thrust_N']),
    ('fleet', ['-p', 'max_thust_N:=4000'], ["'max_thust_N'", 'none of the nodes']),
    ('fleet', ['-p', 'thruster_hfx:enabled:=false'], ['thruster_hfx', 'no node']),
    ('fleet', ['-p', 'thruster_hfl:record:=false'], ['thruster_hfl', "no setting 'record'"]),
    ('fleet', ['--params-file', '/nonexistent/params.yaml'], ['/nonexistent/params.yaml']),
])
def test_bad_settings_are_one_line_and_exit_2(ros, executable_name, args, words):
    line = the_error_line(run(executable_name, '-p', 'record:=false', *args)
                          if executable_name == 'fleet' else run(executable_name, *args))
    for word in words:
        assert word in line, line


def test_a_params_file_entry_for_a_setting_the_node_lacks_is_refused(tmp_path, ros):
    path = tmp_path / 'typo.yaml'
    path.write_text('thruster_hfl:\n  ros__parameters:\n    max_thrust: 4000\n')
    line = the_error_line(run('fleet', '-p', 'record:=false', '--params-file', str(path)))
    assert str(path) in line and 'thruster_hfl' in line and "'max_thrust'" in line


def test_a_bad_value_in_a_params_file_is_one_line(tmp_path, ros):
    path = tmp_path / 'bad.yaml'
    path.write_text('thruster_hrr:\n  ros__parameters:\n    cmd_timeout_s: 100\n')
    line = the_error_line(run('fleet', '-p', 'record:=false', '--params-file', str(path)))
    assert 'thruster_hrr' in line and 'cmd_timeout_s = 100' in line and 'from 0.01 to 60 s' in line


def get(probe, node, names):
    """The ParameterValue messages of ``names`` of ``node``, over ROS (GetParameters)."""
    client = parameter_client(probe, node)
    return dict(zip(names, wait_future(client.get_parameters(names)).values))


def test_integers_for_decimal_settings_on_the_command_line(probe, tmp_path):
    fleet = Process('fleet', '-p', 'record:=false', '-p', 'thruster_hfl:max_thrust_N:=4000',
                    '-p', 'physics_rate_hz:=2000', '-p', 'allocator:=true',
                    '-p', 'thrust_allocator:rate_hz:=50', log_dir=tmp_path)
    try:
        for node, name, expected in (('thruster_hfl', 'max_thrust_N', 4000.0),
                                     ('thruster_supervisor', 'physics_rate_hz', 2000.0),
                                     ('thrust_allocator', 'rate_hz', 50.0)):
            value = get(probe, node, [name])[name]
            assert value.type == ParameterType.PARAMETER_DOUBLE, (node, name, value)
            assert value.double_value == expected
    finally:
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    assert 'Traceback' not in fleet.output() and '[ERROR]' not in fleet.output()


def help_of(name):
    result = subprocess.run([str(executable(name)), '--help'], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_help_lists_each_executables_own_settings():
    thruster = help_of('thruster')
    for own in ('thruster_name', 'layout', 'thruster_type', 'propeller_handedness',
                'max_thrust_N', 'physics_rate_hz'):
        assert f'\n  {own} ' in thruster, own
    for fleet_only in ('record', 'record_directory', 'allocator', 'wrench_timeout_s'):
        assert f'\n  {fleet_only} ' not in thruster, fleet_only
    fleet = help_of('fleet')
    for setting in ('layout', 'allocator', 'record', 'max_thrust_N', 'disabled_thrusters'):
        assert f'\n  {setting} ' in fleet, setting
    assert '\n  thruster_type ' not in fleet
    assert '\n  layout ' in help_of('allocator') and '\n  record ' in help_of('supervisor')
    assert 'parameters of thruster_manoeuvre:\n  layout ' in help_of('manoeuvre')


@pytest.mark.parametrize('args, words', [
    (['-p', 'bogus:=1'], ['thruster_manoeuvre', "no setting 'bogus'", 'layout']),
    (['-p', 'thruster_manoeuvre:layout:=no_such_vehicle'],
     ['thruster_manoeuvre', "layout = 'no_such_vehicle'", 'no_such_vehicle.yaml']),
    (['-p', 'layout:=7'], ['thruster_manoeuvre', 'layout = 7', 'a string']),
])
def test_manoeuvre_refuses_a_bad_setting_at_once(ros, args, words):
    # No fleet runs: a manoeuvre that took the setting would wait 30 s for body_wrench.
    line = the_error_line(run('manoeuvre', *args, timeout=25))
    for word in words:
        assert word in line, line
