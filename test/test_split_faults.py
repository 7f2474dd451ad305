"""Faults with the thrusters in separate processes: the same settings, effects and events as
``fleet``.

One split fleet per module: the Quantum's HPU with four of its thrusters (hfl, hfr, hrr, vfl:
each of the two types, forward, reverse and idle, as many as the faults need; nine processes
starve each other on two busy cores), a ``thruster`` process each with ``hpu:=true``, then a
``supervisor`` with ``hpu:=true``, a fault scenario and a bag; each thruster at a constant
voltage.  Each fault is set at run time through the parameter service of the node that owns
it; its steady effect (the thrusts and the supply pressure) must be within 2 % of the same
fault in the in-process fleet system (``FleetSystem``, what ``fleet`` runs) under the same
commands.  The last test stops the supervisor and reads its bag with rosbags: every change
is on ``fault_events``, stamped within the time it was asked for, and the scenario's entries
at their times.
"""

import signal
from pathlib import Path
import numpy as np
import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64

from rosutil import Probe, Process, now_s, parameter_client, stamp_s, wait_until
from test_fleet_processes import wait_future
from test_recording import only_bag
from test_startup_settings import run, the_error_line
from thruster_sim.fleet.events import EVENT_MESSAGE
from thruster_sim.fleet.scenario import LayoutChecks, ScenarioError, load_fault_scenario
from thruster_sim.fleet.supply_unit import SupplyUnit
from thruster_sim.fleet.system import FleetSystem, hpu_defaults
from thruster_sim.layout import load_layout

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
QUANTUM = load_layout('quantum')
#: The thrusters run, at docs/HPU.md's voltages for them (V).
VOLTAGE = {'hfl': 4.0, 'hfr': -3.0, 'hrr': 0.0, 'vfl': 3.0}
NAMES = list(VOLTAGE)
VOLTAGES = list(VOLTAGE.values())
RATED_PA = QUANTUM.hpu.rated_pressure_Pa
SUPERVISOR = '/thruster_supervisor'
#: Time a fault is given to settle, and the window its steady effect is averaged over (s).
SETTLE_S, WINDOW_S = 3.0, 0.3
#: A scenario acting before the fault tests (counted from the supervisor's first tick).
SCENARIO = """\
faults:
  - {t_s: 1.0, hpu_pump_flow_loss_pct: 60}
  - {t_s: 1.5, thruster: hfl, fault_valve_gain_loss_pct: 40}
  - {t_s: 2.5, hpu_pump_flow_loss_pct: 0}
  - {t_s: 2.5, thruster: hfl, fault_valve_gain_loss_pct: 0}
"""
#: (id, node, the fault's settings, the settings that clear it); the faults of docs/HPU.md.
FAULTS = [
    ('valve_gain_loss', 'hfl', {'fault_valve_gain_loss_pct': 40.0},
     {'fault_valve_gain_loss_pct': 0.0}),
    ('spool_stuck', 'hrr', {'fault_spool_stuck': True, 'fault_spool_position_mm': 3.0},
     {'fault_spool_stuck': False, 'fault_spool_position_mm': 0.0}),
    ('leakage', 'hfr', {'fault_leakage_factor': 4.0}, {'fault_leakage_factor': 1.0}),
    ('motor_efficiency', 'hfl', {'fault_motor_efficiency_loss_pct': 25.0},
     {'fault_motor_efficiency_loss_pct': 0.0}),
    ('propeller_efficiency', 'vfl', {'fault_propeller_efficiency_loss_pct': 30.0},
     {'fault_propeller_efficiency_loss_pct': 0.0}),
    ('off', 'hfl', {'enabled': False}, {'enabled': True}),
    ('pump_flow_loss', None, {'hpu_pump_flow_loss_pct': 60.0}, {'hpu_pump_flow_loss_pct': 0.0}),
    ('pressure_setpoint', None, {'hpu_pressure_setpoint_Pa': 2.5e7},
     {'hpu_pressure_setpoint_Pa': QUANTUM.hpu.pressure_setpoint_Pa}),
    ('total_loss', None, {'hpu_total_loss': True}, {'hpu_total_loss': False}),
    ('line_leak', None, {'hpu_line_leak_L_per_min': 150.0}, {'hpu_line_leak_L_per_min': 0.0}),
    ('other_demand', None, {'hpu_other_demand_L_per_min': 150.0},
     {'hpu_other_demand_L_per_min': 0.0}),
]


def _layout_file(directory: Path) -> Path:
    """The Quantum with only the thrusters NAMES, its HPU unchanged."""
    tree = yaml.safe_load(Path(QUANTUM.source).read_text())
    tree['thrusters'] = [t for t in tree['thrusters'] if t['name'] in NAMES]
    tree['vehicle'] = 'SMD Quantum, four thrusters'
    path = directory / 'quantum4.yaml'
    path.write_text(yaml.safe_dump(tree))
    return path


def _reference(layout, thruster, changes):
    """(supply Pa, thrusts N) of the in-process fleet system: healthy for 3 s at VOLTAGES,
    then ``changes``, averaged over the window SETTLE_S after them."""
    system = FleetSystem(layout, [{'cmd_timeout_s': 60.0}] * len(NAMES))
    for index, voltage in enumerate(VOLTAGES):
        system.command_voltage(index, voltage, 0)
    change_ns = 3_000_000_000
    system.advance_to(change_ns)
    if thruster is None:
        system.change_hpu_settings(changes, change_ns)
    else:
        system.change_settings(NAMES.index(thruster), changes, change_ns)
    ticks = system.advance_to(change_ns + round(SETTLE_S * 1e9))
    window = [t for t in ticks if t.stamp_ns >= change_ns + round((SETTLE_S - WINDOW_S) * 1e9)]
    return (np.mean([t.hpu[1] for t in window]),
            np.mean([t.thrust_N for t in window], axis=0))


# -- without the split fleet ---------------------------------------------------------------

def test_an_hpu_change_acts_from_the_first_step_at_or_after_its_time():
    """change_at(t) = the change applied by hand at the first 1 ms step at or after t."""
    timed, by_hand = (SupplyUnit(QUANTUM, hpu_defaults(QUANTUM)) for _ in range(2))
    for unit in (timed, by_hand):
        unit.draws[:] = 50 / 60000       # 50 L/min a thruster: 400 L/min, beyond the pump
        unit.advance(0)
    timed.change_at(15_300_000, {'hpu_pump_flow_loss_pct': 50.0})
    timed.advance(10_000_000)
    last = timed.advance(30_000_000)
    by_hand.advance(10_000_000)
    by_hand.advance(16_000_000)
    by_hand.apply_settings({'hpu_pump_flow_loss_pct': 50.0})
    reference = by_hand.advance(30_000_000)
    assert np.array_equal(last.hpu, reference.hpu)
    one_step_late = SupplyUnit(QUANTUM, hpu_defaults(QUANTUM))
    one_step_late.draws[:] = 50 / 60000
    one_step_late.advance(0)
    one_step_late.change_at(16_000_001, {'hpu_pump_flow_loss_pct': 50.0})
    assert not np.array_equal(one_step_late.advance(30_000_000).hpu, reference.hpu)


def test_a_supervisor_scenario_is_checked_against_the_layout(tmp_path):
    path = tmp_path / 'scenario.yaml'
    path.write_text('faults:\n  - {t_s: 1, hpu_pump_flow_loss_pct: 60}\n'
                    '  - {t_s: 2, thruster: hfl, fault_spool_position_mm: 2}\n')
    events = load_fault_scenario(str(path), LayoutChecks(QUANTUM, hpu=True))
    assert [(e.t_s, e.thruster) for e in events] == [(1.0, None), (2.0, 'hfl')]
    with pytest.raises(ScenarioError, match='entry 1.*hpu_pump_flow_loss_pct.*hpu:=true'):
        load_fault_scenario(str(path), LayoutChecks(QUANTUM, hpu=False))
    path.write_text('faults:\n  - {t_s: 2, thruster: hfl, fault_spool_position_mm: 7.5}\n')
    with pytest.raises(ScenarioError, match='entry 1.*fault_spool_position_mm.*-5 to 5'):
        load_fault_scenario(str(path), LayoutChecks(QUANTUM, hpu=True))


def test_a_thruster_fault_without_the_supervisors_hpu_is_one_line(ros):
    line = the_error_line(run('thruster', '-p', 'thruster_name:=hfl', '-p', 'layout:=quantum',
                              '-p', 'fault_valve_gain_loss_pct:=40'))
    for word in ('thruster', 'fault_valve_gain_loss_pct', '40', 'HPU model'):
        assert word in line, (word, line)


# -- the split fleet ----------------------------------------------------------------------

class SplitFleet:
    """The module's split fleet: processes, a probe, parameter clients, what was set."""

    def __init__(self, tmp_path) -> None:
        self.tmp_path, self.bags = tmp_path, tmp_path / 'bags'
        self.layout_file = _layout_file(tmp_path)
        self.layout = load_layout(str(self.layout_file))
        assert self.layout.names == NAMES
        self.probe = Probe('split_faults_probe')
        self.processes: list[Process] = []
        self.started: list[Process] = []    # every process, to kill whatever outlives a failure
        self.clients = {}
        #: (node, settings, system time before the request, after its answer) of every change
        self.changes: list[tuple[str, dict, float, float]] = []
        self.first_supply_s: float | None = None
        self.supervisor: Process | None = None

    def start(self) -> None:
        probe = self.probe
        for name in NAMES:
            probe.listen(WrenchStamped, f'thrusters/{name}/thrust_wrench')
            self.processes.append(self._start(
                'thruster', '-r', f'__node:=thruster_{name}', '-p', f'thruster_name:={name}',
                '-p', f'layout:={self.layout_file}', '-p', 'hpu:=true', '-p',
                'cmd_timeout_s:=60'))
        for name in NAMES:
            probe.wait_for(f'thrusters/{name}/thrust_wrench', 1, timeout=120)
            self.clients[name] = parameter_client(probe, f'thruster_{name}', timeout=60)
        scenario = self.tmp_path / 'scenario.yaml'
        scenario.write_text(SCENARIO)
        probe.listen(FluidPressure, 'hpu/supply_pressure')
        probe.listen(DiagnosticArray, '/diagnostics')
        probe.listen(DiagnosticArray, '/fault_events')
        # What the test reads back, so that recording does not add to the load.
        self.supervisor = self._start(
            'supervisor', '-p', f'layout:={self.layout_file}', '-p', 'hpu:=true', '-p',
            f'record_directory:={self.bags}', '-p', "record_topics:=['/fault_events']",
            '-p', f'fault_scenario:={scenario}')
        self.processes.append(self.supervisor)
        first = probe.wait_for('hpu/supply_pressure', 1, timeout=60)[0]
        self.first_supply_s = stamp_s(first)
        self.clients[None] = parameter_client(probe, 'thruster_supervisor', timeout=60)
        self.command()
        # The scenario is over (its last entries on fault_events: it starts once the
        # supervisor reaches every thruster it names, seconds later under load) and the
        # thrusters back at the healthy steady state before the first fault of the tests.
        ends = wait_until(self._scenario_ends, 90, "the scenario's last entries on fault_events")
        probe.wait_for_stamp('hpu/supply_pressure', max(ends) + 2.0, timeout=60)

    def _scenario_ends(self) -> list[float] | None:
        """The stamps of the scenario's last HPU and hfl entries on fault_events, once both
        are there."""
        last = {SUPERVISOR: {'hpu_pump_flow_loss_pct': '0.0'},
                '/thruster_hfl': {'fault_valve_gain_loss_pct': '0.0'}}
        found = {}
        for message in self.probe.messages('/fault_events'):
            for status in message.status:
                values = {v.key: v.value for v in status.values}
                if status.message == EVENT_MESSAGE and last.get(status.name) == values:
                    found[status.name] = stamp_s(message)
        return list(found.values()) if len(found) == len(last) else None

    def _start(self, name: str, *args: str) -> Process:
        process = Process(name, *args, log_dir=self.tmp_path)
        self.started.append(process)
        return process

    def command(self) -> None:
        """Each thruster's voltage, once more (the watchdog's 60 s start again)."""
        for name, voltage in zip(NAMES, VOLTAGES):
            topic = f'thrusters/{name}/cmd_voltage'
            self.probe.publish(Float64, topic, Float64(data=voltage))
            self.probe.wait_for_matched(topic)
            self.probe.publish(Float64, topic, Float64(data=voltage))

    def set(self, thruster, changes: dict) -> float:
        """Set ``changes`` on the node of ``thruster`` (None: the supervisor); the time asked."""
        before = now_s()
        result = wait_future(self.clients[thruster].set_parameters_atomically(
            [Parameter(name, value=value) for name, value in changes.items()])).result
        assert result.successful, (thruster, changes, result.reason)
        node = SUPERVISOR if thruster is None else f'/thruster_{thruster}'
        self.changes.append((node, changes, before, now_s()))
        return before

    def steady(self, start_s: float, end_s: float) -> tuple[float, np.ndarray]:
        """(mean supply Pa, mean thrusts N) stamped within [start_s, end_s]."""
        probe = self.probe
        supply = [m.fluid_pressure for m in probe.window('hpu/supply_pressure', start_s, end_s,
                                                           timeout=60)]
        thrusts = [np.mean([m.wrench.force.x for m in probe.window(
            f'thrusters/{name}/thrust_wrench', start_s, end_s, timeout=60)]) for name in NAMES]
        return float(np.mean(supply)), np.array(thrusts)

    def recorded_messages(self) -> int:
        """What the supervisor's diagnostics last said its bag holds."""
        for message in reversed(self.probe.messages('/diagnostics')):
            for status in message.status:
                values = {v.key: v.value for v in status.values}
                if status.name == 'thruster_sim: fleet' and 'recorded_messages' in values:
                    return int(values['recorded_messages'])
        return 0

    def stop(self) -> list[int]:
        """Stop the supervisor first (its bag closes), then the thrusters; their exit codes."""
        order = [p for p in self.processes if p is self.supervisor] + [
            p for p in self.processes if p is not self.supervisor]
        self.processes = []
        return [process.stop(signal.SIGINT, timeout=30) for process in order]

    def close(self) -> None:
        try:
            self.stop()
        finally:
            for process in self.started:
                if process in Process.running:
                    process.kill()
            self.probe.close()


@pytest.fixture(scope='module')
def split(ros, tmp_path_factory):
    fleet = SplitFleet(tmp_path_factory.mktemp('split_faults'))
    try:
        fleet.start()
        yield fleet
    finally:
        fleet.close()


@pytest.mark.parametrize('thruster, fault, clear', [f[1:] for f in FAULTS],
                         ids=[f[0] for f in FAULTS])
def test_each_fault_in_the_split_fleet_is_the_fleets(split, thruster, fault, clear):
    healthy_supply, healthy_thrust = _reference(split.layout, None, {})
    supply_ref, thrust_ref = _reference(split.layout, thruster, fault)
    split.command()
    asked = split.set(thruster, fault)
    try:
        end = asked + SETTLE_S
        supply, thrust = split.steady(end - WINDOW_S, end)
    finally:
        split.set(thruster, clear)
    print(f'{thruster or "HPU"} {fault}: supply {supply / 1e5:.2f} bar (fleet '
          f'{supply_ref / 1e5:.2f}, healthy {healthy_supply / 1e5:.2f}); thrusts '
          f'{np.round(thrust, 1).tolist()} (fleet {np.round(thrust_ref, 1).tolist()})')
    # The fault does something the tolerance cannot hide.
    scale = np.maximum(np.abs(thrust_ref), np.abs(healthy_thrust))
    moved = (abs(supply_ref - healthy_supply) > 0.05 * healthy_supply
             or np.any(np.abs(thrust_ref - healthy_thrust) > 0.05 * scale + 10.0))
    assert moved, (supply_ref, healthy_supply, thrust_ref, healthy_thrust)
    assert abs(supply - supply_ref) <= 0.02 * max(supply_ref, 0.02 * RATED_PA), (
        supply, supply_ref)
    if 'hpu_total_loss' in fault:
        return      # the motors coast down over seconds: no steady thrust yet to compare
    assert np.all(np.abs(thrust - thrust_ref) <= 0.02 * scale + 1.0), (thrust, thrust_ref)


def _events(bag):
    """[(stamp s, node, {key: text})] of the 'settings changed' statuses on fault_events."""
    found = []
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if c.topic == '/fault_events']
        for connection, _, raw in reader.messages(connections=connections):
            message = reader.deserialize(raw, connection.msgtype)
            for status in message.status:
                if status.message == EVENT_MESSAGE:
                    found.append((message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec,
                                  status.name, {v.key: v.value for v in status.values}))
    return found


def _text(value) -> str:
    return ('true' if value else 'false') if isinstance(value, bool) else repr(float(value))


def test_the_faults_and_the_scenario_are_in_the_supervisors_bag(split):
    assert split.changes, 'run with the fault tests before it'
    # The bag holds fault_events only: stop once it has every change, the scenario's four and
    # each thruster's start-up cmd_timeout_s (sent before the supervisor started: latched)
    # (its diagnostics say how many it holds); a message still on its way when the
    # supervisor stops would be lost, as with rosbag2.
    expected = len(split.changes) + 4 + len(NAMES)
    wait_until(lambda: split.recorded_messages() >= expected, 30,
               lambda: f'{split.recorded_messages()} of {expected} events recorded')
    codes = split.stop()
    assert codes == [0] * (len(NAMES) + 1), codes
    events = _events(only_bag(split.bags))
    # Each thruster's run-time setting given at start-up, at its own grid's origin: sent
    # before the supervisor's recorder existed, recorded all the same.
    for name in NAMES:
        started = [e for e in events if e[1] == f'/thruster_{name}'
                   and e[2] == {'cmd_timeout_s': '60.0'}]
        assert len(started) == 1 and started[0][0] < split.first_supply_s, (name, started)
    # Every change set through a parameter service: its node, its values, stamped with a
    # time within its request and the answer.
    by_tests = []
    for node, changes, before, after in split.changes:
        wanted = {k: _text(v) for k, v in changes.items()}
        matches = [e for e in events if e[1] == node and e[2] == wanted
                   and before - 0.001 <= e[0] <= after + 0.001]
        assert len(matches) == 1, (node, wanted, before, after,
                                   [e for e in events if e[1] == node])
        by_tests += matches
    # The scenario (every other event): the HPU's entries exactly 1.5 s apart on the
    # supervisor's grid, hfl's at the first supervisor tick at or after its time, plus the
    # DDS latency.
    scenario = [e for e in events if e not in by_tests and 'cmd_timeout_s' not in e[2]]
    hpu = [e for e in scenario if e[1] == SUPERVISOR]
    hfl = [e for e in scenario if e[1] == '/thruster_hfl']
    assert [e[2] for e in hpu] == [{'hpu_pump_flow_loss_pct': '60.0'},
                                   {'hpu_pump_flow_loss_pct': '0.0'}], hpu
    assert hpu[1][0] - hpu[0][0] == pytest.approx(1.5, abs=1e-6)
    assert [e[2] for e in hfl] == [{'fault_valve_gain_loss_pct': '40.0'},
                                   {'fault_valve_gain_loss_pct': '0.0'}], hfl
    for event, t_s in zip(hfl, (1.5, 2.5)):
        late = event[0] - (hpu[0][0] + t_s - 1.0)
        assert -0.001 <= late <= 0.25, (t_s, late)
