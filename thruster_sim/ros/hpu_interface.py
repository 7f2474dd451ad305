"""The fleet's hydraulic power unit on ROS: telemetry, diagnostics, faults and fault scenarios.

Part of the supervisor of ``fleet`` (the HPU lives in the fleet system of that process):

- out ``hpu/supply_pressure``  sensor_msgs/FluidPressure, the supply pressure p_s in Pa
- out ``hpu/state``            std_msgs/Float64MultiArray, its one dimension labelled with
                               ``telemetry.HPU_FIELDS`` (self-describing, like ``hydraulics``)
- out ``fault_events``         diagnostic_msgs/DiagnosticArray: every run-time change the
                               fleet system takes (a thruster's settings and faults, the
                               HPU's): header.stamp the time it acts from, one status named
                               after the node whose parameters changed, a KeyValue per
                               parameter (``fleet.events``); recorded with that time as log
                               time, so that ``resim`` applies it where the live fleet did
- out ``/diagnostics``         ``thruster_sim: hpu``: OK, WARN when the supply sags below
                               ``SUPPLY_WARN_FRACTION`` of the set point, ERROR below
                               ``SUPPLY_LOST_FRACTION`` of the rated pressure; the active faults

The HPU's settings (``hpu_*``, schema in settings.py) are the supervisor's parameters; a
fault scenario (``fault_scenario``: YAML, docs/HPU.md) sets the same parameters at its times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .. import settings as schema
from .local_publisher import LocalPublisher
from ..fleet.events import (EVENT_MESSAGE, RESET_MESSAGE, START_MESSAGE, START_SETTINGS,
                            THRUSTER_START_SETTINGS, event_text)
from ..fleet.system import (FAULT_SETTINGS, HPU_SETTINGS, RUNTIME_SETTINGS, FleetSystem,
                            check_hpu_settings, hpu_defaults, thruster_defaults)
from ..fleet.telemetry import (FIELD_INDEX, HPU_FIELD_INDEX, HPU_FIELDS, HPU_LABEL,
                               HPU_LIMIT_BITS, SUPPLY_LOST_FRACTION, SUPPLY_WARN_FRACTION,
                               hpu_row)
from ..physics.hpu import HpuOutputs, SuppliedThrusterModel
from .diagnostics import DiagnosticsPublisher
from .guard import guarded_callback
from .interfaces import fleet_qos

__all__ = ['FaultEvent', 'HpuInterface', 'RemoteHpu', 'ScenarioError', 'load_fault_scenario',
           'settings_event']

QOS = fleet_qos()
#: The settings a scenario may set on a thruster (faults, and the others of the system).
THRUSTER_SCENARIO_SETTINGS = RUNTIME_SETTINGS + tuple(FAULT_SETTINGS)
_TYPES = {s.name: s.type for s in schema.SETTINGS}


class ScenarioError(ValueError):
    """A fault scenario file that cannot be used; the message names the file and the entry."""


@dataclass(frozen=True)
class FaultEvent:
    """One entry of a fault scenario: at ``t_s`` after the start, these settings change."""

    t_s: float
    thruster: str | None       #: None: the HPU (the supervisor's settings)
    changes: dict


def load_fault_scenario(path: str, system: FleetSystem) -> list[FaultEvent]:
    """Read and check a scenario file (docs/HPU.md); ScenarioError naming the entry if bad."""
    try:
        tree = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ScenarioError(f'fault_scenario = {path!r}: cannot read it: '
                            f'{" ".join(str(error).split())}') from None
    if not isinstance(tree, dict) or not isinstance(tree.get('faults'), list):
        raise ScenarioError(f'fault_scenario = {path!r}: expected a mapping with a list '
                            '"faults" of entries {t_s: seconds, [thruster: name], '
                            'setting: value, ...}')
    events = []
    for number, entry in enumerate(tree['faults'], 1):
        where = f'fault_scenario {path}, entry {number}'
        if not isinstance(entry, dict) or 't_s' not in entry:
            raise ScenarioError(f'{where}: needs t_s (seconds after the start) and settings')
        entry = dict(entry)
        t_s = entry.pop('t_s')
        if isinstance(t_s, bool) or not isinstance(t_s, (int, float)) or not (
                math.isfinite(t_s) and t_s >= 0):
            raise ScenarioError(f'{where}: t_s = {t_s!r} must be a number >= 0')
        thruster = entry.pop('thruster', None)
        entry = {key: _number(key, value) for key, value in entry.items()}
        if not entry:
            raise ScenarioError(f'{where}: no setting to change')
        if thruster is None:
            unknown = [k for k in entry if k not in HPU_SETTINGS]
            reason = (f'{unknown[0]}: not an HPU setting ({", ".join(HPU_SETTINGS)}); a '
                      "thruster's needs thruster: NAME" if unknown
                      else system.check_hpu_settings(entry))
        else:
            if thruster not in system.names:
                raise ScenarioError(f'{where}: thruster = {thruster!r}: the layout has '
                                    f'{", ".join(system.names)}')
            unknown = [k for k in entry if k not in THRUSTER_SCENARIO_SETTINGS]
            reason = (f'{unknown[0]}: not a run-time setting of a thruster '
                      f'({", ".join(THRUSTER_SCENARIO_SETTINGS)})' if unknown
                      else system.check_settings(system.names.index(thruster), entry))
        if reason:
            raise ScenarioError(f'{where}: {reason}')
        events.append(FaultEvent(float(t_s), thruster, entry))
    return sorted(events, key=lambda event: event.t_s)


def _number(key: str, value: Any) -> Any:
    """YAML 1.1 reads 2.5e7 (no dot) as text: a number for a decimal setting, as rcl reads it."""
    if isinstance(value, str) and _TYPES.get(key) == schema.FLOAT:
        try:
            return float(value)
        except ValueError:
            return value
    return value


def settings_event(node_name: str, changes: dict, time_ns: int,
                   message: str = EVENT_MESSAGE) -> DiagnosticArray:
    """The ``fault_events`` message saying that ``node_name``'s ``changes`` act from ``time_ns``
    (``message``: the kind of status, ``fleet.events``)."""
    event = DiagnosticArray()
    event.header.stamp.sec, event.header.stamp.nanosec = divmod(int(time_ns), 1_000_000_000)
    event.status = [DiagnosticStatus(
        level=DiagnosticStatus.OK, name=node_name, message=message,
        values=[KeyValue(key=name, value=event_text(value)) for name, value in changes.items()])]
    return event


class HpuInterface:
    """The supervisor's HPU topics, diagnostics, settings and fault scenario (module doc)."""

    def __init__(self, supervisor, system: FleetSystem, thrusters: list) -> None:
        """Declare the HPU settings on ``supervisor``; StartupError for a bad one or scenario."""
        self.node, self.system = supervisor, system
        self.thrusters = {node.thruster_name: node for node in thrusters}
        settings = supervisor.settings
        self.scenario_path = settings.declare(['fault_scenario'])['fault_scenario']
        try:
            self.scenario = (load_fault_scenario(self.scenario_path, system)
                             if self.scenario_path else [])
        except ScenarioError as error:
            raise settings.fail(str(error)) from None
        self._next_event = 0
        self._start_ns: int | None = None
        self._change_time_ns: int | None = None
        # The HPU topics only where there is an HPU model to report (not with hpu:=false).
        self._hpu_topics = system.supply is not None and not system.external_supply
        if self._hpu_topics:
            self._pressure_pub = LocalPublisher(supervisor.create_publisher(
                FluidPressure, 'hpu/supply_pressure', QOS), None)
            self._state_pub = LocalPublisher(supervisor.create_publisher(
                Float64MultiArray, 'hpu/state', QOS), None)
        self._events_pub = LocalPublisher(supervisor.create_publisher(
            DiagnosticArray, 'fault_events', QOS), None)
        self._pressure = FluidPressure(variance=0.0)
        self._pressure.header.frame_id = supervisor.layout.frame_id
        self._state = Float64MultiArray()
        self._state.layout.dim = [MultiArrayDimension(label=HPU_LABEL, size=len(HPU_FIELDS),
                                                      stride=len(HPU_FIELDS))]
        self._last = None
        for node in thrusters:
            node.settings_listener = self._on_thruster_change
        self.diagnostics = DiagnosticsPublisher(supervisor, self.status)
        supervisor.settings.watch(self._apply_settings, self._check_settings)

    # -- recording ------------------------------------------------------------------------

    def record(self, recorder) -> None:
        """Record the HPU topics and fault events from the bytes published (fleet's recorder)."""
        node = self.node
        if self._hpu_topics:
            self._pressure_pub = recorder.record_local(node, self._pressure_pub.publisher)
            self._state_pub = recorder.record_local(node, self._state_pub.publisher)
        self._events_pub = recorder.record_local(node, self._events_pub.publisher)

    def _publish_event(self, node_name: str, changes: dict, time_ns: int,
                       message: str = EVENT_MESSAGE) -> None:
        self._events_pub.publish(settings_event(node_name, changes, time_ns, message), time_ns)

    def publish_vehicle_reset(self, time_ns: int) -> None:
        """Say on ``fault_events`` that the vehicle is reset from ``time_ns`` (resim repeats it)."""
        self._publish_event(self.node.get_fully_qualified_name(), {}, time_ns, RESET_MESSAGE)

    def _on_thruster_change(self, node, changes: dict, time_ns: int) -> None:
        self._publish_event(node.get_fully_qualified_name(), changes, time_ns)

    # -- the HPU's settings ---------------------------------------------------------------

    def _hpu_values(self, values: dict) -> dict:
        return {name: values[name] for name in HPU_SETTINGS if name in values}

    def _check_settings(self, values: dict) -> str | None:
        return self.system.check_hpu_settings(self._hpu_values(values))

    def _apply_settings(self, changes: dict) -> None:
        hpu = self._hpu_values(changes)
        if not hpu:
            return
        time_ns = (self.node.get_clock().now().nanoseconds if self._change_time_ns is None
                   else self._change_time_ns)
        self.system.change_hpu_settings(hpu, time_ns)
        self._publish_event(self.node.get_fully_qualified_name(), hpu, time_ns)

    def _change_hpu_at(self, time_ns: int, changes: dict) -> str | None:
        self._change_time_ns = int(time_ns)
        try:
            result = self.node.set_parameters_atomically(
                [Parameter(name, value=value) for name, value in changes.items()])
        finally:
            self._change_time_ns = None
        return None if result.successful else result.reason

    # -- each physics tick ----------------------------------------------------------------

    def on_physics(self, snapshot, stamp, now: int | None = None) -> None:
        """Publish the HPU state of a ``FleetSnapshot``; apply the scenario's events now due."""
        system = self.system
        if self._start_ns is None:
            self._start_ns = system.origin_ns
            self._record_start(snapshot)
        self._run_scenario()
        if snapshot.hpu is None:
            return
        self._last = snapshot
        self._pressure.header.stamp = stamp
        self._pressure.fluid_pressure = float(snapshot.hpu[HPU_FIELD_INDEX['supply_pressure_Pa']])
        self._pressure_pub.publish(self._pressure, now)
        self._state.data = snapshot.hpu.tolist()
        self._state_pub.publish(self._state, now)

    def _record_start(self, snapshot) -> None:
        """At the start: the supervisor's ``START_SETTINGS`` (layout, rates, HPU model, vehicle),
        each thruster's ``THRUSTER_START_SETTINGS`` that differ from the defaults, then as
        events the run-time settings given at start-up that differ from the schema's.

        So that resim, which starts from the defaults, builds and starts the system the live
        fleet did.
        """
        system, origin = self.system, self.system.origin_ns
        values = self.node.settings.values
        self._publish_event(self.node.get_fully_qualified_name(),
                            {name: values[name] for name in START_SETTINGS if name in values},
                            origin, START_MESSAGE)
        for node in self.thrusters.values():
            names = {name: getattr(node, name) for name in THRUSTER_START_SETTINGS}
            defaults = {'joint_name': f'{node.thruster_name}_joint',
                        'frame_id': node.thruster_name}
            names = {k: v for k, v in names.items() if v != defaults[k]}
            if names:
                self._publish_event(node.get_fully_qualified_name(), names, origin,
                                    START_MESSAGE)
        default_hpu = hpu_defaults(system.layout)
        hpu = {k: v for k, v in system.hpu_settings.items() if v != default_hpu[k]}
        if hpu:
            self._publish_event(self.node.get_fully_qualified_name(), hpu, origin)
        for index, mount in enumerate(system.mounts):
            node = self.thrusters.get(mount.name)
            if node is None:
                continue
            defaults = {**thruster_defaults(mount),
                        **{name: node.settings.settings[name].default
                           for name in FAULT_SETTINGS if name in node.settings.settings}}
            changed = {k: v for k, v in system.settings[index].items()
                       if k in defaults and v != defaults[k]}
            if changed:
                self._publish_event(node.get_fully_qualified_name(), changed, origin)

    def _run_scenario(self) -> None:
        """Set the parameters of the events due before the next tick, at their own times."""
        system = self.system
        horizon = system.time_ns + system.grid.period_ns
        while self._next_event < len(self.scenario):
            event = self.scenario[self._next_event]
            time_ns = self._start_ns + round(event.t_s * 1e9)
            if time_ns >= horizon:
                break
            self._next_event += 1
            time_ns = max(time_ns, system.time_ns)   # never in the physics' past
            if event.thruster is None:
                reason = self._change_hpu_at(time_ns, event.changes)
            else:
                reason = self.thrusters[event.thruster].change_at(time_ns, event.changes)
            where = 'HPU' if event.thruster is None else event.thruster
            if reason:
                self.node.get_logger().error(f'fault scenario at {event.t_s:g} s, {where}: '
                                             f'refused: {reason}')
            else:
                self.node.get_logger().info(f'fault scenario at {event.t_s:g} s, {where}: '
                                            f'{event.changes}')

    # -- diagnostics ----------------------------------------------------------------------

    def status(self) -> DiagnosticStatus:
        """OK, WARN (supply sags), ERROR (supply lost); the active faults and the HPU state."""
        status = DiagnosticStatus(name='thruster_sim: hpu', hardware_id=(
            self.system.layout.hpu.name if self.system.supply is not None else 'ideal supply'))
        faults = self.system.active_faults()
        if self.system.supply is None:
            status.level = DiagnosticStatus.OK
            status.message = 'ideal supply (no HPU model)'
        elif self._last is None:
            status.level, status.message = DiagnosticStatus.STALE, 'not running yet'
            return status
        else:
            row = self._last.hpu
            pressure = row[HPU_FIELD_INDEX['supply_pressure_Pa']]
            setpoint = row[HPU_FIELD_INDEX['pressure_setpoint_Pa']]
            limits = int(row[HPU_FIELD_INDEX['limits']])
            text = f'supply {pressure / 1e5:.1f} bar'
            if limits & HPU_LIMIT_BITS['supply_lost']:
                status.level = DiagnosticStatus.ERROR
                status.message = (f'loss of supply: {text} (< {SUPPLY_LOST_FRACTION:.0%} of '
                                  'the rated pressure)')
            elif limits & HPU_LIMIT_BITS['supply_low']:
                status.level = DiagnosticStatus.WARN
                status.message = (f'supply sags: {text} (< {SUPPLY_WARN_FRACTION:.0%} of the '
                                  f'{setpoint / 1e5:.0f} bar set point)')
            else:
                status.level, status.message = DiagnosticStatus.OK, text
            if limits & HPU_LIMIT_BITS['pump_saturated']:
                status.message += '; pump at its flow limit'
            status.values = [KeyValue(key=name, value=f'{row[i]:.6g}')
                             for i, name in enumerate(HPU_FIELDS)]
        if faults:
            status.message += '; faults: ' + ', '.join(faults)
        status.values.append(KeyValue(key='faults', value=', '.join(faults)))
        return status


class RemoteHpu:
    """The layout's HPU in the ``supervisor`` for thrusters in other processes (hpu:=true).

    Each ``thrusters/<name>/hydraulics`` gives that thruster's draw, sign(x_v) Q_L (H3);
    every publish period (10 ms, on the node clock) the supply line and pump, (H1)-(H2), are
    stepped at 1 ms with the latest draws held, and ``hpu/supply_pressure`` and ``hpu/state``
    are published; the thrusters (``thruster -p hpu:=true``) take the pressure from their
    next step on.  So each side sees the other at most one publish period (plus the DDS
    latency) late.  The HPU settings (``hpu_*``) act from the next period.
    """

    STEP_S = 1e-3
    PERIOD_S = 0.01
    #: A clock jump beyond this is not simulated step by step.
    MAX_CATCH_UP_S = 1.0

    def __init__(self, supervisor) -> None:
        """Build the HPU of ``supervisor.layout``; StartupError if it has none."""
        self.node = supervisor
        layout = supervisor.layout
        if layout.hpu is None:
            raise supervisor.settings.fail(f'hpu = true: the layout {layout.vehicle} has no '
                                           'hpu: section')
        self.model = SuppliedThrusterModel([m.parameters for m in layout.thrusters], layout.hpu)
        values = supervisor.settings.values
        try:
            self._apply_settings(check_hpu_settings(layout, {
                name: values[name] for name in HPU_SETTINGS}))
        except schema.SettingError as error:
            raise supervisor.settings.fail(str(error)) from None
        self.state = self.model.initial_state()
        self.draws = np.zeros(len(layout.thrusters))
        self._x, self._q = FIELD_INDEX['x_v_m'], FIELD_INDEX['q_valve_m3s']
        for index, name in enumerate(layout.names):
            supervisor.create_subscription(
                Float64MultiArray, f'thrusters/{name}/hydraulics', guarded_callback(
                    supervisor, lambda message, i=index: self._on_hydraulics(i, message),
                    'RemoteHpu._on_hydraulics'), QOS)
        self._pressure_pub = LocalPublisher(supervisor.create_publisher(
            FluidPressure, 'hpu/supply_pressure', QOS), None)
        self._state_pub = LocalPublisher(supervisor.create_publisher(
            Float64MultiArray, 'hpu/state', QOS), None)
        if supervisor.recorder is not None:
            self._pressure_pub = supervisor.recorder.record_local(
                supervisor, self._pressure_pub.publisher)
            self._state_pub = supervisor.recorder.record_local(
                supervisor, self._state_pub.publisher)
        self._pressure = FluidPressure(variance=0.0)
        self._pressure.header.frame_id = layout.frame_id
        self._state = Float64MultiArray()
        self._state.layout.dim = [MultiArrayDimension(label=HPU_LABEL, size=len(HPU_FIELDS),
                                                      stride=len(HPU_FIELDS))]
        self._last_ns: int | None = None
        supervisor.settings.watch(self._apply_changes, self._check)
        supervisor.create_timer(self.PERIOD_S, guarded_callback(supervisor, self._tick,
                                                                'RemoteHpu._tick'))

    def _on_hydraulics(self, index: int, message) -> None:
        data = message.data
        self.draws[index] = math.copysign(1.0, data[self._x]) * data[self._q] if data[
            self._x] else 0.0

    def _check(self, values: dict) -> str | None:
        try:
            check_hpu_settings(self.node.layout,
                                     {n: values[n] for n in HPU_SETTINGS if n in values})
        except schema.SettingError as error:
            return str(error)
        return None

    def _apply_changes(self, changes: dict) -> None:
        self._apply_settings({n: v for n, v in changes.items() if n in HPU_SETTINGS})

    def _apply_settings(self, values: dict) -> None:
        for name, value in values.items():
            kind, factor = HPU_SETTINGS[name]
            if kind == 'other_demand':
                self.model.set_other_demand(0, float(value) * factor)
            else:
                self.model.set_hpu_fault(0, kind, float(value) * factor)

    def _tick(self) -> None:
        now = self.node.get_clock().now().nanoseconds
        if self._last_ns is None or now < self._last_ns:
            self._last_ns = now
            return
        step_ns = round(self.STEP_S * 1e9)
        steps = (now - self._last_ns) // step_ns
        if steps <= 0:
            return
        limit = int(self.MAX_CATCH_UP_S / self.STEP_S)
        self._last_ns = now if steps > limit else self._last_ns + steps * step_ns
        steps = min(steps, limit)
        draw = float(self.draws.sum())
        self.model.step_supply(self.state, [draw], self.STEP_S, steps)
        ps, qc = self.state.supply_pressure_Pa, self.state.pump_flow_m3_s
        flows = self.model.hpu_flows(ps, qc)
        hpu = self.model.hpus[0]
        outputs = HpuOutputs(
            supply_pressure_Pa=ps.copy(), pump_flow_m3s=flows['pump'],
            thruster_flow_m3s=np.array([draw]), other_flow_m3s=flows['other'],
            leak_flow_m3s=flows['leak'], relief_flow_m3s=flows['relief'],
            pump_power_W=ps * flows['pump'],
            pump_saturated=flows['target'] >= self.model.hpu_controls[1],
            relief_open=ps > hpu.relief_pressure_Pa)
        row = hpu_row(self.model, self.state, outputs, now * 1e-9)
        self._pressure.header.stamp.sec, self._pressure.header.stamp.nanosec = divmod(
            now, 1_000_000_000)
        self._pressure.fluid_pressure = float(ps[0])
        self._pressure_pub.publish(self._pressure, now)
        self._state.data = row.tolist()
        self._state_pub.publish(self._state, now)
