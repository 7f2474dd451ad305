"""The fleet's HPU over real loopback DDS: topics, diagnostics, faults, scenarios, the bag, resim.

One fleet run with a fault scenario (docs/HPU.md) and a fault set at run time through the
parameter service; what it publishes is checked by a probe, what it records is read back
with rosbags, and resim of its bag must reproduce every output exactly.
"""

import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64, Float64MultiArray

from rosutil import Process, parameter_client, stream, wait_until
from test_fleet_processes import wait_future
from test_live_resim import outputs as thruster_outputs
from test_recording import only_bag
from test_startup_settings import run, the_error_line
from thruster_sim.bag.resim_cli import main as resim_main
from thruster_sim.fleet.events import EVENT_MESSAGE, START_MESSAGE

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
#: The fields issue 11 asks of hpu/state, by name (the message labels its own order).
REQUIRED_FIELDS = ('t_s', 'supply_pressure_Pa', 'pump_flow_m3_s', 'pump_flow_limit_m3_s',
                   'total_demand_m3_s', 'other_demand_m3_s', 'relief_flow_m3_s',
                   'hydraulic_power_W', 'pump_flow_target_m3_s', 'limits')
SCENARIO = """\
faults:
  - {t_s: 1.0, hpu_pressure_setpoint_Pa: 2.5e7, hpu_pump_flow_loss_pct: 80,
     hpu_other_demand_L_per_min: 60}
  - {t_s: 2.0, thruster: hfl, fault_valve_gain_loss_pct: 40}
  - {t_s: 4.0, hpu_total_loss: true, hpu_line_leak_L_per_min: 60}
"""
#: When each scenario entry acts (s after the start) and what it sets.
TIMES = {1.0: ('/thruster_supervisor', {'hpu_pressure_setpoint_Pa': '25000000.0',
                                        'hpu_pump_flow_loss_pct': '80.0',
                                        'hpu_other_demand_L_per_min': '60.0'}),
         2.0: ('/thruster_hfl', {'fault_valve_gain_loss_pct': '40.0'}),
         4.0: ('/thruster_supervisor', {'hpu_total_loss': 'true',
                                        'hpu_line_leak_L_per_min': '60.0'})}


def _read(bag):
    """{topic: [(log ns, message)]} of the HPU topics, the settings events and diagnostics."""
    wanted = {'/hpu/state', '/hpu/supply_pressure', '/fault_events', '/diagnostics'}
    found = {topic: [] for topic in wanted}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        for connection, log_ns, raw in reader.messages(connections=connections):
            found[connection.topic].append((log_ns, reader.deserialize(raw, connection.msgtype)))
    return found


def _stamp_ns(message) -> int:
    return message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec


def _hpu_states(bag):
    """{stamp us: hpu/state data} of a bag."""
    table = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if c.topic == '/hpu/state']
        for connection, _, raw in reader.messages(connections=connections):
            data = np.array(reader.deserialize(raw, connection.msgtype).data)
            table[round(data[0] * 1e6)] = data
    return table


def test_fleet_hpu_topics_diagnostics_scenario_and_resim(tmp_path, probe):
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text(SCENARIO)
    bags = tmp_path / 'bags'
    probe.listen(FluidPressure, 'hpu/supply_pressure')
    probe.listen(Float64MultiArray, 'hpu/state')
    probe.listen(DiagnosticArray, '/diagnostics')
    # A fault from the start too: recorded at the grid's origin for resim.
    fleet = Process('fleet', '-p', f'record_directory:={bags}', '-p',
                    f'fault_scenario:={scenario}', '-p',
                    'thruster_vrr:fault_motor_efficiency_loss_pct:=20', log_dir=tmp_path)

    def hpu_status(level, *texts):
        def found():
            return any(s.level == level and all(text in s.message for text in texts)
                       for m in probe.messages('/diagnostics') for s in m.status
                       if s.name == 'thruster_sim: hpu')
        return found

    try:
        probe.wait_for('hpu/state', 5, timeout=30)
        client = parameter_client(probe, 'thruster_hrr')
        # A bad value is refused with the reason, nothing changes.
        refused = wait_future(client.set_parameters(
            [Parameter('fault_leakage_factor', value=-2.0)])).results[0]
        assert not refused.successful and 'fault_leakage_factor' in refused.reason
        accepted = wait_future(client.set_parameters(
            [Parameter('fault_leakage_factor', value=3)])).results[0]     # an integer for a float
        assert accepted.successful, accepted.reason
        # From 1 s the pump's 20 % left (42 L/min) feeds other consumers asking 60 L/min at
        # rated pressure (an orifice): the supply settles near 320 bar * (42/60)^2 = 157 bar,
        # below 90 % of the 250 bar set point and far above the 10 % of loss: WARN until the
        # total loss at 4 s. It needs no command from here, so a slow start cannot miss it;
        # the probe has listened to /diagnostics (1 Hz) since before the fleet started.
        wait_until(hpu_status(DiagnosticStatus.WARN, 'supply sags'), timeout=60,
                   what='an hpu WARN status "supply sags"')
        # Then commands (thrust, voltage) so the faults act on the thrusters too.
        commands = {'thrusters/hfl/cmd_thrust': Float64(data=3000.0),
                    'thrusters/hrr/cmd_thrust': Float64(data=-2500.0),
                    'thrusters/vfl/cmd_voltage': Float64(data=3.0),
                    'thrusters/vrr/cmd_thrust': Float64(data=2000.0)}
        deadline = time.monotonic() + 60
        while not hpu_status(DiagnosticStatus.ERROR, 'loss of supply', 'HPU total loss')():
            assert time.monotonic() < deadline, 'no hpu ERROR status "HPU total loss"'
            stream(probe, Float64, commands, 0.2)
        stream(probe, Float64, {'thrusters/hfl/cmd_thrust': Float64(data=2000.0)}, 0.3)
    finally:
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()

    # Over DDS: the supply pressure in Pa, the state labelled with its field names.
    received = {_stamp_ns(m): m.fluid_pressure for m in probe.messages('hpu/supply_pressure')}
    state = probe.messages('hpu/state')[-1]
    labels = state.layout.dim[0].label.split(',')
    assert set(REQUIRED_FIELDS) <= set(labels) and len(labels) == len(state.data)
    statuses = [s for m in probe.messages('/diagnostics') for s in m.status
                if s.name == 'thruster_sim: hpu']
    error = [s for s in statuses if s.level == DiagnosticStatus.ERROR][-1]
    assert 'HPU total loss' in error.message and 'hfl valve gain loss 40 %' in error.message
    assert 'hrr leakage x 3' in error.message

    # In the bag: the HPU topics, and the settings events at their times.
    bag = only_bag(bags)
    recorded = _read(bag)
    states = [m.data for _, m in recorded['/hpu/state']]
    field = {name: i for i, name in enumerate(labels)}
    # The settings events (the topic also says the start-up settings and vehicle resets).
    events = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, log_ns, m.status[0])
              for log_ns, m in recorded['/fault_events'] if m.status[0].message == EVENT_MESSAGE]
    (start_message,) = [m for _, m in recorded['/fault_events']
                        if m.status[0].message == START_MESSAGE]
    start = start_message.status[0]
    # The grid's origin: the start-up status is stamped there (a late first tick under load
    # may publish its first state more than one period in).
    start_s = start_message.header.stamp.sec + 1e-9 * start_message.header.stamp.nanosec
    first_tick = (states[0][field['t_s']] - start_s) * 100          # in publish periods
    assert first_tick >= 0.99 and abs(first_tick - round(first_tick)) < 1e-3, first_tick
    assert {v.key: v.value for v in start.values}['hpu'] == 'true'   # what resim builds
    assert events[0][2].name == '/thruster_vrr' and abs(events[0][0] - start_s) < 1e-6
    assert {v.key: v.value for v in events[0][2].values} == {
        'fault_motor_efficiency_loss_pct': '20.0'}
    scenario_events = [e for e in events[1:] if e[2].name != '/thruster_hrr']
    assert len(scenario_events) == 3
    for (stamp_s, log_ns, status), (t_s, (node, values)) in zip(scenario_events,
                                                               sorted(TIMES.items())):
        assert abs(stamp_s - start_s - t_s) < 1e-6 and abs(log_ns * 1e-9 - stamp_s) < 1e-6
        assert status.name == node and {v.key: v.value for v in status.values} == values
    hrr = [e for e in events if e[2].name == '/thruster_hrr']
    assert len(hrr) == 1 and hrr[0][2].values[0].value == '3.0'
    # The set point acts from the step at start + 1 s: the tick there still shows 320 bar.
    setpoints = {round((row[field['t_s']] - start_s) * 100): row[field['pressure_setpoint_Pa']]
                 for row in states}
    assert setpoints[100] == 3.2e7 and setpoints[101] == 2.5e7
    flow_limits = {round((row[field['t_s']] - start_s) * 100): row[field['pump_flow_limit_m3_s']]
                   for row in states}
    assert flow_limits[100] == 3.5e-3 and abs(flow_limits[101] - 0.2 * 3.5e-3) < 1e-15
    assert len(recorded['/hpu/supply_pressure']) == len(states)
    # Before the faults the supply holds 320 bar, in Pa (not bar); what came over DDS is what
    # the bag has at the same stamps.
    pressures = {_stamp_ns(m): m.fluid_pressure for _, m in recorded['/hpu/supply_pressure']}
    first = pressures[min(pressures)]
    assert 3.1e7 < first <= 3.21e7, first
    assert len(received) > 100 and all(pressures[k] == v for k, v in received.items())

    # resim of the faulted bag reproduces every output, the HPU's included, exactly.
    resimulated = tmp_path / 'resim'
    assert resim_main(['resim', str(bag), '-o', str(resimulated)]) == 0
    live, live_commands = thruster_outputs(bag)
    offline, offline_commands = thruster_outputs(resimulated)
    common = sorted(set(live) & set(offline))
    assert len(common) >= 0.99 * len(live)
    for key in common:
        assert np.all(np.abs(live[key] - offline[key]) <= 1e-9 * np.abs(live[key]) + 1e-15), \
            (key, live[key], offline[key])
    live_hpu, offline_hpu = _hpu_states(bag), _hpu_states(resimulated)
    both = sorted(set(live_hpu) & set(offline_hpu))
    assert len(both) >= 0.99 * len(live_hpu) > 300
    for key in both:
        assert np.all(np.abs(live_hpu[key] - offline_hpu[key])
                      <= 1e-9 * np.abs(live_hpu[key]) + 1e-15), (key, live_hpu[key],
                                                                 offline_hpu[key])
    # The faults did something: hfl's thrust and the supply changed after them.
    supply = np.array([live_hpu[k][field['supply_pressure_Pa']] for k in both])
    assert supply.max() > 3.1e7 and supply.min() < 0.1 * 3.2e7


@pytest.mark.parametrize('args, words', [
    (['-p', 'hpu_pump_flow_loss_pct:=150'],
     ['thruster_supervisor', 'hpu_pump_flow_loss_pct', '150', 'from 0 to 100 %']),
    (['-p', 'hpu:=false', '-p', 'hpu_total_loss:=true'],
     ['thruster_supervisor', 'hpu_total_loss', 'no HPU model']),
    (['-p', 'hpu:=false', '-p', 'thruster_hfl:fault_leakage_factor:=2.0'],
     ['thruster_hfl', 'fault_leakage_factor', 'HPU model']),
    (['-p', 'thruster_hfl:fault_spool_position_mm:=7.5'],
     ['thruster_hfl', 'fault_spool_position_mm', '7.5', 'from -5 to 5 mm']),
    (['-p', 'fault_scenario:=SCENARIO'],
     ['thruster_supervisor', 'fault_scenario', 'entry 2', 'thruster', "'hxx'"]),
])
def test_bad_hpu_settings_at_start_up_are_one_line(tmp_path, args, words, ros):
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text('faults:\n  - {t_s: 1, hpu_total_loss: true}\n'
                        '  - {t_s: 2, thruster: hxx, fault_leakage_factor: 2}\n')
    args = [a.replace('SCENARIO', str(scenario)) for a in args]
    line = the_error_line(run('fleet', '-p', 'record:=false', *args))
    for word in words:
        assert word in line, (word, line)


def test_thrusters_in_other_processes_share_the_supervisors_hpu(tmp_path, probe):
    """Steady supply and thrusts within 2 % of the in-process fleet (one period of delay)."""
    from geometry_msgs.msg import WrenchStamped
    from rosutil import now_s, stamp_s
    from thruster_sim.fleet.system import FleetSystem
    from thruster_sim.layout import load_layout

    # The pump with 60 % of its flow lost (84 L/min) cannot feed two thrusters at +5 V.
    quantum = load_layout('quantum')
    reference = FleetSystem(quantum, [{'cmd_timeout_s': 60.0}] * 8,
                            hpu_settings={'hpu_pump_flow_loss_pct': 60})
    for index in (0, 4):
        reference.command_voltage(index, 5.0, 0)
    steady = reference.advance_to(4_000_000_000)[-1]
    processes = [Process('supervisor', '-p', 'hpu:=true', '-p', 'hpu_pump_flow_loss_pct:=60',
                         '-p', 'record:=false', log_dir=tmp_path)]
    for name in ('hfl', 'vfl'):
        probe.listen(WrenchStamped, f'thrusters/{name}/thrust_wrench')
        processes.append(Process('thruster', '-p', f'thruster_name:={name}', '-p',
                                 'layout:=quantum', '-p', 'hpu:=true', '-p',
                                 'cmd_timeout_s:=60', log_dir=tmp_path))
    probe.listen(FluidPressure, 'hpu/supply_pressure')
    try:
        probe.wait_for('hpu/supply_pressure', 5, timeout=30)
        for name in ('hfl', 'vfl'):
            probe.wait_for(f'thrusters/{name}/thrust_wrench', 5, timeout=30)
        stream(probe, Float64, {'thrusters/hfl/cmd_voltage': Float64(data=5.0),
                                'thrusters/vfl/cmd_voltage': Float64(data=5.0)}, 0.3)
        settled = now_s() + 4.0
        for topic in ('hpu/supply_pressure', 'thrusters/hfl/thrust_wrench',
                      'thrusters/vfl/thrust_wrench'):
            probe.wait_for_stamp(topic, settled, timeout=60)
    finally:
        for process in processes:
            assert process.stop(signal.SIGINT) == 0, process.output()
    supply = [m.fluid_pressure for m in probe.messages('hpu/supply_pressure')
              if stamp_s(m) >= settled - 0.5]
    expected = steady.hpu[1]
    assert 0.2 * 3.2e7 < expected < 0.8 * 3.2e7        # the pump is the limit
    print(f'separate processes: supply {np.mean(supply):.0f} Pa, in-process {expected:.0f} Pa')
    assert abs(np.mean(supply) - expected) <= 0.02 * expected, (np.mean(supply), expected)
    for index, name in ((0, 'hfl'), (4, 'vfl')):
        thrust = [m.wrench.force.x for m in probe.messages(f'thrusters/{name}/thrust_wrench')
                  if stamp_s(m) >= settled - 0.5]
        print(f'{name}: {np.mean(thrust):.1f} N, in-process {steady.thrust_N[index]:.1f} N')
        assert abs(np.mean(thrust) - steady.thrust_N[index]) <= 0.02 * steady.thrust_N[index], (
            name, np.mean(thrust), steady.thrust_N[index])
