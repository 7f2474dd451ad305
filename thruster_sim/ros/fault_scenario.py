"""A fault scenario run by the fleet's supervisor: each entry's parameters set at its time.

The file (the supervisor's ``fault_scenario``, ``fleet.scenario``) is read and checked
against the fleet system at start-up (a bad one stops the fleet: one line).  Before the
physics steps (``PhysicsDriver.before_advance``) it sets, as ``ros2 param set`` would, the
parameters of the entries due within that step, acting from their own times after the
fleet's start however many periods one step covers (never in the physics' past): a
thruster's on its node, the HPU's on the supervisor, so they are checked, applied and
recorded on ``fault_events`` as any other change.

``RemoteFaultScenario`` is the same for a ``supervisor`` whose thrusters run in other
processes: the file is checked against the layout's schema (``fleet.scenario.LayoutChecks``);
the entries count from the supervisor's first tick of ``PERIOD_S`` at which the parameter
service of every thruster the scenario names is there (DDS discovery takes seconds under
load; at most ``WAIT_FOR_THRUSTERS_S``, then it starts without those missing).  The HPU's go to its
``RemoteHpu`` ``HPU_LEAD_S`` ahead, acting at their own times on its grid (a late tick does
not move them, unless the HPU has stepped past them); a thruster's go, at the first tick at
or after their time, through the parameter service of the node ``thruster_<name>``, which
checks, applies and publishes them on ``fault_events`` itself, acting when they arrive (the
DDS latency after that tick).
"""

from __future__ import annotations

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from ..fleet.scenario import LayoutChecks, ScenarioError, ScenarioSchedule, load_fault_scenario
from ..fleet.system import FleetSystem
from .guard import guarded_callback

__all__ = ['FaultScenario', 'RemoteFaultScenario']


class FaultScenario:
    """The supervisor ``host``'s fault scenario for ``system``: its thrusters' nodes
    ``thrusters`` and its HPU's settings ``hpu`` (``HpuTelemetry``) take the changes."""

    def __init__(self, host: Node, system: FleetSystem, thrusters: list, hpu) -> None:
        """Read the scenario file; StartupError naming the entry it cannot use."""
        self.host, self.system, self.hpu = host, system, hpu
        self.thrusters = {node.thruster_name: node for node in thrusters}
        path = host.settings.values['fault_scenario']
        try:
            self.schedule = ScenarioSchedule(load_fault_scenario(path, system) if path else [])
        except ScenarioError as error:
            raise host.settings.fail(str(error)) from None

    def on_physics(self, snapshot, stamp, now: int | None = None) -> None:
        """Set the parameters of the events due before the next tick, at their own times."""
        self.schedule_until(self.system.time_ns + self.system.grid.period_ns)

    def schedule_until(self, horizon: int) -> None:
        """Set the parameters of the events due before ``horizon`` (ns), at their own times
        (the physics driver's ``before_advance``: before it steps there)."""
        system, schedule = self.system, self.schedule
        schedule.start(system.origin_ns)
        for time_ns, event in schedule.due(horizon, system.time_ns):
            if event.thruster is None:
                reason = self.hpu.change_at(time_ns, event.changes)
            else:
                reason = self.thrusters[event.thruster].change_at(time_ns, event.changes)
            log_entry(self.host, event, reason)


def log_entry(host: Node, event, reason: str | None) -> None:
    """Say what a scenario entry did: its changes, or why they were refused."""
    where = 'HPU' if event.thruster is None else event.thruster
    if reason:
        host.get_logger().error(f'fault scenario at {event.t_s:g} s, {where}: refused: {reason}')
    else:
        host.get_logger().info(f'fault scenario at {event.t_s:g} s, {where}: {event.changes}')


class RemoteFaultScenario:
    """The fault scenario of the supervisor ``host`` of thrusters in other processes; ``hpu``
    (a ``RemoteHpu``, or None) takes the HPU's entries (module doc)."""

    PERIOD_S = 0.01
    #: The HPU's entries are handed to it this long before they act.
    HPU_LEAD_S = 0.1
    #: How long the start waits for the parameter services of the thrusters it names.
    WAIT_FOR_THRUSTERS_S = 30.0

    def __init__(self, host: Node, hpu=None) -> None:
        """Read the scenario file; StartupError naming the entry it cannot use."""
        self.host, self.hpu = host, hpu
        path = host.settings.values['fault_scenario']
        try:
            events = load_fault_scenario(path, LayoutChecks(host.layout, hpu is not None))
        except ScenarioError as error:
            raise host.settings.fail(str(error)) from None
        self.hpu_schedule = ScenarioSchedule([e for e in events if e.thruster is None])
        self.thruster_schedule = ScenarioSchedule([e for e in events if e.thruster is not None])
        self.clients = {name: AsyncParameterClient(host, f'thruster_{name}')
                        for name in sorted({e.thruster for e in self.thruster_schedule.events})}
        self._first_tick_ns: int | None = None
        self._timer = host.create_timer(self.PERIOD_S, guarded_callback(
            host, self._tick, 'RemoteFaultScenario._tick'))

    def _tick(self) -> None:
        now = self.host.get_clock().now().nanoseconds
        if self.hpu_schedule.start_ns is None and not self._start(now):
            return
        # Never in the HPU's past: where its steps have got to (its ticks may run late too).
        stepped = None if self.hpu is None else self.hpu.unit.time_ns
        for time_ns, event in self.hpu_schedule.due(now + round(self.HPU_LEAD_S * 1e9),
                                                    now if stepped is None else stepped):
            # Without the HPU only its defaults pass the checks: nothing to change.
            reason = None if self.hpu is None else self.hpu.change_at(time_ns, event.changes)
            log_entry(self.host, event, reason)
        for _, event in self.thruster_schedule.due(now + 1):
            self._send(event)
        if self.hpu_schedule.finished and self.thruster_schedule.finished:
            self._timer.cancel()

    def _start(self, now: int) -> bool:
        """Start the entries' clock at ``now`` once every named thruster's parameter service
        is there, or ``WAIT_FOR_THRUSTERS_S`` after the first tick; whether it started."""
        if self._first_tick_ns is None:
            self._first_tick_ns = now
        missing = [name for name, client in self.clients.items()
                   if not client.services_are_ready()]
        if missing and now - self._first_tick_ns < self.WAIT_FOR_THRUSTERS_S * 1e9:
            return False
        for schedule in (self.hpu_schedule, self.thruster_schedule):
            schedule.start(now)
        if not (self.hpu_schedule.events or self.thruster_schedule.events):
            return True
        waited = (now - self._first_tick_ns) * 1e-9
        self.host.get_logger().info(
            f'fault scenario started ({waited:.2f} s after the first tick'
            + (f'; without {", ".join(f"thruster_{n}" for n in missing)}: no parameter '
               f'service after {self.WAIT_FOR_THRUSTERS_S:g} s)' if missing else ')'))
        return True

    def _send(self, event) -> None:
        client = self.clients[event.thruster]
        if not client.services_are_ready():
            log_entry(self.host, event, f'the node thruster_{event.thruster} is not there '
                                        '(its parameter service): run it with '
                                        f'-r __node:=thruster_{event.thruster}')
            return
        future = client.set_parameters_atomically(
            [Parameter(name, value=value) for name, value in event.changes.items()])
        future.add_done_callback(lambda done: self._answered(event, done))

    def _answered(self, event, future) -> None:
        try:
            result = future.result().result
        except Exception as error:  # noqa: BLE001 - the remote node went away: say so
            log_entry(self.host, event, f'no answer from thruster_{event.thruster}: {error}')
            return
        log_entry(self.host, event, None if result.successful else result.reason)
