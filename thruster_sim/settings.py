"""Every setting of the package's ROS nodes, declared once, and its validation (no ROS here).

A setting has a name, a type, a unit, a range or a list of choices, a default (or
how the default follows from the node, e.g. the thruster type's eq. (12) limit),
whether it can change at run time, the node(s) it belongs to and one line of doc.
The ROS layer (``thruster_sim/ros/parameters.py``) derives the parameter descriptors
from it and checks every value with ``validate``; the executables' ``--help``,
docs/PARAMETERS.md's tables (``thruster_sim/docs_gen.py``) and ``config/fleet_params.yaml`` are
generated from it.

Nodes: ``thruster`` (``thruster_<name>`` in the fleet, ``thruster`` on its own),
``supervisor`` (``thruster_supervisor``), ``allocator`` (``thrust_allocator``),
``controller`` (``pose_controller``), ``manoeuvre`` (``thruster_manoeuvre``).
A setting's ``nodes`` entry ``kind`` means that node in every executable,
``kind@exe`` only in executable ``exe`` (e.g. the physics rates are the
supervisor's in ``fleet`` and the thruster's own in ``thruster``).
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from .topics import CLOCK, HPU_STATE, MARKERS, SUPPLY_PRESSURE, TF, TF_STATIC

__all__ = ['BOOL', 'EXECUTABLE_NODES', 'FLOAT', 'FromContext', 'INT', 'MAX_FLEET_THRUSTERS',
           'NODE_NAMES', 'SETTINGS', 'STRING', 'STRING_ARRAY', 'Setting', 'SettingError',
           'help_text', 'hpu_context', 'layout_available_flow_m3_s',
           'params_file_text', 'readme_tables', 'settings_of', 'validate']

FLOAT, INT, BOOL, STRING, STRING_ARRAY = 'float', 'int', 'bool', 'string', 'string[]'

#: The node kinds each executable runs.
EXECUTABLE_NODES = {'fleet': ('supervisor', 'thruster', 'allocator'),
                    'thruster': ('thruster',), 'supervisor': ('supervisor',),
                    'allocator': ('allocator',), 'controller': ('controller',),
                    'manoeuvre': ('manoeuvre',)}

#: The most thrusters ``fleet`` starts: one node each, in one process.  Start-up time grows
#: faster than the count (every node's DDS endpoints discover every other's: about 11 s for
#: 100, 30 s for 200 on a shared 2-core machine, docs/BENCHMARKS.md "Start-up").
MAX_FLEET_THRUSTERS = 100

#: Node names (``{name}``: the thruster's name in the layout).
NODE_NAMES = {'thruster': 'thruster_{name}', 'supervisor': 'thruster_supervisor',
              'allocator': 'thrust_allocator', 'controller': 'pose_controller',
              'manoeuvre': 'thruster_manoeuvre'}


class SettingError(ValueError):
    """A value a setting does not allow; the message names the setting, value and range."""


@dataclass(frozen=True)
class FromContext:
    """A default or bound that follows from the node: ``context[key]``, described by ``text``."""

    key: str
    text: str
    template: str = ''

    def resolve(self, context: Mapping[str, Any]) -> Any:
        """Return the value for this node's ``context``."""
        value = context[self.key]
        return self.template.format(value) if self.template else value


TYPE_THRUST_LIMIT = FromContext('type_max_thrust_N', "the thruster type's eq. (12) limit")
TYPE_RATE_LIMIT = FromContext('type_max_thrust_rate_N_per_s', "the thruster type's eq. (15) "
                              'limit')
def layout_available_flow_m3_s(layout) -> float:
    """The default of ``available_flow_m3_s``: the layout's HPU pump flow minus other consumers."""
    hpu = layout.hpu
    if hpu is None:
        return 1.0
    return max(hpu.pump_max_flow_m3_per_s - hpu.other_demand_m3_per_s, 0.0)


LAYOUT_AVAILABLE_FLOW = FromContext('layout_available_flow_m3_s', "the layout's HPU: pump "
                                    'flow limit minus other consumers (1.0 without an HPU)')


@dataclass(frozen=True)
class Setting:
    """One setting of one or more nodes (see the module docstring for ``nodes``)."""

    name: str
    type: str
    default: Any
    doc: str
    nodes: tuple[str, ...]
    unit: str = ''
    minimum: float | FromContext | None = None
    maximum: float | FromContext | None = None
    choices: tuple = ()
    read_only: bool = False
    declared_by_rclpy: bool = False   #: rclpy declares it on every node (use_sim_time)

    def belongs_to(self, kind: str, executable: str) -> bool:
        """Whether node ``kind`` has this setting in ``executable``."""
        return kind in self.nodes or f'{kind}@{executable}' in self.nodes

    def default_for(self, context: Mapping[str, Any]) -> Any:
        """The default for a node with ``context``."""
        if isinstance(self.default, FromContext):
            return self.default.resolve(context)
        return list(self.default) if isinstance(self.default, (list, tuple)) else self.default

    def bounds(self, context: Mapping[str, Any] | None = None) -> tuple[float | None, float | None]:
        """The range (minimum, maximum) for a node with ``context``; None: unbounded."""
        def resolve(bound):
            if isinstance(bound, FromContext):
                return None if context is None else float(bound.resolve(context))
            return bound
        return resolve(self.minimum), resolve(self.maximum)

    def allowed(self, context: Mapping[str, Any] | None = None) -> str:
        """What the setting allows, in words (for errors, help and docs)."""
        if self.choices:
            return 'one of ' + ', '.join(_text(c) for c in self.choices)
        if self.type in (FLOAT, INT):
            low, high = self.bounds(context)
            unit = f' {self.unit}' if self.unit else ''
            low_text = _bound_text(low, self.minimum)
            high_text = _bound_text(high, self.maximum)
            kind = 'a number' if self.type == FLOAT else 'an integer'
            if low_text and high_text:
                return f'{kind} from {low_text} to {high_text}{unit}'
            return kind
        return {BOOL: 'true or false', STRING: 'a string',
                STRING_ARRAY: 'a list of strings'}[self.type]


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:g}'
    return str(value)


def _bound_text(value, declared) -> str:
    if value is not None:
        return f'{value:g}'
    if isinstance(declared, FromContext):
        return declared.text
    return ''


def validate(setting: Setting, value: Any, context: Mapping[str, Any] | None = None) -> Any:
    """Return ``value`` coerced to the setting's type, or raise ``SettingError``.

    Integers are accepted for decimal settings (``4000`` for 4000.0); ``None`` (a
    parameter without a value, as ROS reads ``[]``) is the empty list of a list
    setting.  ``context`` resolves bounds that depend on the node. No side effects.
    """
    def fail(why: str = '') -> SettingError:
        return SettingError(f'{setting.name} = {value!r}{why}: must be {setting.allowed(context)}')

    kind = setting.type
    if kind == FLOAT:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise fail()
        coerced = float(value)
        if not math.isfinite(coerced):
            raise fail()
    elif kind == INT:
        if isinstance(value, bool) or not isinstance(value, int):
            raise fail()
        coerced = int(value)
    elif kind == BOOL:
        if not isinstance(value, bool):
            raise fail()
        coerced = value
    elif kind == STRING:
        if not isinstance(value, str):
            raise fail()
        coerced = value
    elif kind == STRING_ARRAY:
        if value is None:
            value = []
        if (not isinstance(value, (list, tuple))
                or not all(isinstance(item, str) for item in value)):
            raise fail()
        coerced = list(value)
    else:  # pragma: no cover - the schema below uses only the kinds above
        raise AssertionError(f'unknown setting type {kind!r}')
    if setting.choices and coerced not in setting.choices:
        raise fail()
    if kind in (FLOAT, INT):
        low, high = setting.bounds(context)
        if (low is not None and coerced < low) or (high is not None and coerced > high):
            raise fail()
    return coerced


_THRUSTER = ('thruster',)
HPU_OTHER_DEMAND = FromContext('hpu_other_demand_L_per_min',
                               "the layout's hpu.other_demand_m3_per_s (0 without an HPU)")
HPU_SETPOINT = FromContext('hpu_pressure_setpoint_Pa',
                           "the layout's hpu.pressure_setpoint_Pa (3.2e7 without an HPU)")
_STANDALONE_THRUSTER = ('thruster@thruster',)
_PHYSICS = ('supervisor@fleet', 'thruster@thruster')
_VEHICLE = ('supervisor@fleet',)

#: Every setting of the package's nodes, in the order they are declared and documented.
SETTINGS: tuple[Setting, ...] = (
    # thruster nodes
    Setting('thruster_name', STRING,
            FromContext('default_name', 'from the layout (fleet); thruster (standalone)'),
            'Name of the thruster: its topics are thrusters/<name>/...', _THRUSTER,
            read_only=True),
    Setting('layout', STRING, '', "Vehicle layout (name in config/ or a YAML path) to take "
            "this thruster's type and handedness from; empty: use thruster_type.",
            _STANDALONE_THRUSTER, read_only=True),
    Setting('thruster_type', STRING, 'hte380ba_32', 'Thruster parameter set (name in '
            'config/thrusters or a YAML path), when no layout is given.',
            _STANDALONE_THRUSTER, read_only=True),
    Setting('propeller_handedness', INT, 1, 'Propeller handedness: 1 right-handed, -1 '
            'left-handed (sign of the reaction torque), when no layout is given.',
            _STANDALONE_THRUSTER, choices=(1, -1), read_only=True),
    Setting('frame_id', STRING, FromContext('thruster_name', '<name>'),
            'Frame of thrust_wrench; thrust acts along its +x axis.', _THRUSTER,
            read_only=True),
    Setting('joint_name', STRING, FromContext('thruster_name', '<name>_joint', '{}_joint'),
            'Name of this thruster in JointState commands and output.', _THRUSTER,
            read_only=True),
    Setting('cmd_timeout_s', FLOAT, 0.5, 'Watchdog: with no command for this long the '
            'desired thrust ramps to zero.', _THRUSTER, unit='s', minimum=0.01, maximum=60.0),
    Setting('max_thrust_N', FLOAT, TYPE_THRUST_LIMIT, 'Saturation of the desired thrust, '
            'eq. (12); applies at once, also to a held command.', _THRUSTER, unit='N',
            minimum=1.0, maximum=TYPE_THRUST_LIMIT),
    Setting('max_thrust_rate_N_per_s', FLOAT, TYPE_RATE_LIMIT, 'Rate limit of the desired '
            'thrust, eq. (15).', _THRUSTER, unit='N/s', minimum=1.0, maximum=1e7),
    Setting('control_curve', STRING, 'refit', 'u_v = f(T): refit (the exact inverse of this '
            "model's steady thrust) or paper (eq. 16, HTE380BA-32 only).", _THRUSTER,
            choices=('refit', 'paper')),
    Setting('enabled', BOOL, True, 'false: the valve is closed and the thruster gives no '
            'thrust (fault injection).', _THRUSTER),
    # faults of a thruster fed by an HPU (the fleet's, or a supervisor's with hpu:=true: docs/HPU.md)
    Setting('fault_valve_gain_loss_pct', FLOAT, 0.0, 'Fault: this share of the servo-valve '
            'gain K_sv (eq. 1) is lost (needs the HPU model, hpu:=true).', _THRUSTER,
            unit='%', minimum=0.0, maximum=100.0),
    Setting('fault_spool_stuck', BOOL, False, 'Fault: the spool stays at '
            'fault_spool_position_mm whatever the command (needs hpu:=true).', _THRUSTER),
    Setting('fault_spool_position_mm', FLOAT, 0.0, 'Where a stuck spool stays (eq. 1 '
            "opening), within the type's spool travel.", _THRUSTER, unit='mm',
            minimum=-5.0, maximum=5.0),
    Setting('fault_leakage_factor', FLOAT, 1.0, 'Fault: internal leakage K_c + C_ic (eqs. '
            '2-3) times this; 1: healthy, no less (needs hpu:=true).', _THRUSTER, minimum=1.0,
            maximum=1000.0),
    Setting('fault_motor_efficiency_loss_pct', FLOAT, 0.0, 'Fault: this share of the motor '
            'torque D_M p_L (eq. 5) is lost (needs hpu:=true).', _THRUSTER, unit='%',
            minimum=0.0, maximum=100.0),
    Setting('fault_propeller_efficiency_loss_pct', FLOAT, 0.0, 'Fault: this share of the '
            'thrust (eq. 7) is lost at the same torque, a fouled propeller (needs hpu:=true).',
            _THRUSTER, unit='%', minimum=0.0, maximum=100.0),
    Setting('hpu', BOOL, False, 'Follow the supply pressure a supervisor with hpu:=true '
            f'publishes on {SUPPLY_PRESSURE.name} (one publish period late); false: the '
            "paper's constant supply.", _STANDALONE_THRUSTER, read_only=True),
    # the physics of a process
    Setting('physics_rate_hz', FLOAT, 1000.0, 'Rate of the hydraulic model; a whole multiple '
            'of publish_rate_hz.', _PHYSICS, unit='Hz', minimum=10.0, maximum=20000.0,
            read_only=True),
    Setting('publish_rate_hz', FLOAT, 100.0, 'Rate of thrust_wrench, joint_state, hydraulics '
            'and body_wrench.', _PHYSICS, unit='Hz', minimum=1.0, maximum=1000.0,
            read_only=True),
    # the supervisor
    Setting('layout', STRING, 'quantum', "Vehicle layout: a name in the package's config/ "
            '(quantum: the SMD Quantum) or a YAML path. fleet runs a node per thruster, '
            f'{MAX_FLEET_THRUSTERS} at most.', ('supervisor',), read_only=True),
    Setting('allocator', BOOL, False, 'Also run the thrust allocator (cmd_wrench in, '
            'cmd_thrust out).', ('supervisor@fleet',), read_only=True),
    Setting('record', BOOL, True, 'Record every fleet topic to a rosbag2 MCAP bag.',
            ('supervisor',), read_only=True),
    Setting('record_directory', STRING, 'bags', 'Directory the bag directory '
            'fleet_<date-time> is created in.', ('supervisor',), read_only=True),
    Setting('record_topics', STRING_ARRAY, (), 'Topics (names or fnmatch patterns) to '
            "record; empty: all of the fleet's.", ('supervisor',), read_only=True),
    Setting('record_compression', STRING, 'zstd', 'MCAP chunk compression; none: about 3x '
            'larger.', ('supervisor',), choices=('none', 'zstd'), read_only=True),
    Setting('record_flush_interval_s', FLOAT, 1.0, 'Close an MCAP chunk at least this often: '
            'the most that SIGKILL can lose.', ('supervisor',), unit='s', minimum=0.05,
            maximum=60.0, read_only=True),
    Setting('markers_rate_hz', FLOAT, 20.0, f'Rate of {MARKERS.name} (physics time); 0: '
            'no markers topic.', ('supervisor@fleet',), unit='Hz', minimum=0.0, maximum=100.0,
            read_only=True),
    Setting('markers_scale_m_per_kN', FLOAT, 0.1, f'Arrow length in {MARKERS.name} per kN '
            'of thrust or body force.', ('supervisor@fleet',), unit='m/kN', minimum=0.001,
            maximum=10.0),
    # the robot model: TF and the URDF (thruster_sim/robot_model.py)
    Setting('publish_robot_model', BOOL, True, 'Publish the robot model: robot_description '
            f'(the URDF), the thruster mounts on {TF_STATIC.name} and the propeller joints on '
            f'{TF.name}; false when robot_state_publisher publishes them from the URDF and the '
            'joint_state topics (docs/ROBOT_MODEL.md). odom -> base_link comes from the fleet either way.',
            ('supervisor@fleet',), read_only=True),
    Setting('joint_tf_rate_hz', FLOAT, 20.0, f"Rate of the propeller joints' TF on {TF.name} "
            '(physics time, at most the publish rate).', ('supervisor@fleet',), unit='Hz',
            minimum=0.1, maximum=1000.0, read_only=True),
    Setting('thruster_telemetry_rate_hz', FLOAT, 0.0, "Rate of each thruster's thrust_wrench, "
            'joint_state and hydraulics (physics time), a whole divisor of publish_rate_hz; 0: '
            'the publish rate. body_wrench stays at the publish rate.', ('supervisor@fleet',),
            unit='Hz', minimum=0.0, maximum=1000.0, read_only=True),
    # the fleet's own clock (thruster_sim/ros/fleet_clock.py)
    Setting('clock', BOOL, False, f'The fleet owns time: it publishes {CLOCK.name} and steps at '
            'real_time_factor; its nodes follow it (leave use_sim_time false on them).',
            ('supervisor@fleet',), read_only=True),
    Setting('real_time_factor', FLOAT, 1.0, 'With clock: simulated seconds per wall second '
            '(1 real time, k k times faster); 0: as fast as the CPU allows.',
            ('supervisor@fleet',), minimum=0.0, maximum=1000.0, read_only=True),
    Setting('lockstep', BOOL, True, 'With clock and allocator: hold each period until the '
            'controller answers it on cmd_wrench_stamped (stamped with that time), or with an '
            'unstamped command (cmd_wrench, a JointState on cmd_thrust, a Float64 on a '
            "thruster's cmd_thrust or cmd_voltage), which answers the period pending when it "
            f'arrives; at most lockstep_timeout_s; {CLOCK.name} starts once a controller is '
            'there.', ('supervisor@fleet',), read_only=True),
    Setting('lockstep_timeout_s', FLOAT, 0.5, 'Wall time the lock-step waits for the '
            "controller's answer before stepping without it.", ('supervisor@fleet',), unit='s',
            minimum=0.001, maximum=60.0, read_only=True),
    # the vehicle (fleet/vehicle_part.py, docs/VEHICLE.md)
    Setting('vehicle', BOOL, True, 'Simulate the vehicle the thrusters push (Fossen 6-DOF): '
            f'odom, accel, odom -> base_link on {TF.name} and the reset_vehicle service; '
            'false: the open-ended fleet (your simulator moves the vehicle), propellers at '
            'zero advance speed.', _VEHICLE, read_only=True),
    Setting('vehicle_type', STRING, 'quantum', 'Vehicle parameter set: a name in '
            'config/vehicles or a YAML path (SNAME coefficients). A layout of your own moves '
            "the Quantum's hull unless this names its vehicle's file (or vehicle:=false).",
            _VEHICLE, read_only=True),
    Setting('propeller_model', STRING, 'four_quadrant', 'With the vehicle: four_quadrant '
            '(K_T, K_Q with the advance ratio J and the quadrant, Ka 4-70 in nozzle 19A) or '
            'paper (eqs. 6-7, J = 0).', _VEHICLE, choices=('four_quadrant', 'paper'),
            read_only=True),
    Setting('vehicle_step_s', FLOAT, 0.01, "The vehicle's RK4 step: a whole multiple of the "
            'physics step and a whole divisor of the publish period; the advance speed is held '
            "and the thrusters' wrench averaged over it (docs/VEHICLE.md).", _VEHICLE, unit='s',
            minimum=5e-5, maximum=0.01, read_only=True),
    *(Setting(f'initial_{axis}_m', FLOAT, 0.0, f'Initial {axis} of base_link in odom (ENU: x '
              'east, y north, z up); also where reset_vehicle puts it.', _VEHICLE, unit='m',
              minimum=-1e5, maximum=1e5, read_only=True) for axis in 'xyz'),
    *(Setting(f'initial_{angle}_rad', FLOAT, 0.0, f'Initial {angle} of base_link in odom '
              '(REP-103: Z-Y-X, yaw about z up from east).', _VEHICLE, unit='rad',
              minimum=-math.pi, maximum=math.pi, read_only=True)
      for angle in ('roll', 'pitch', 'yaw')),
    # the hydraulic power unit (the fleet's supervisor; docs/HPU.md)
    Setting('hpu', BOOL, True, "Feed the thrusters from the layout's hydraulic power unit "
            '(pump, supply line, relief: docs/HPU.md); false, or a layout without hpu:, gives '
            "every valve the paper's constant supply.", ('supervisor@fleet',), read_only=True),
    Setting('hpu', BOOL, False, "Run the layout's hydraulic power unit here for thrusters in "
            f'other processes: publish {SUPPLY_PRESSURE.name}, take their draw from their '
            'hydraulics (docs/HPU.md).', ('supervisor@supervisor',), read_only=True),
    Setting('fault_scenario', STRING, '', 'YAML file of time-tagged faults (docs/HPU.md), '
            "applied from the fleet's start (supervisor: from when it reaches every thruster "
            "the file names; a thruster's entries go to the node thruster_<name>); empty: "
            'none.', ('supervisor',), read_only=True),
    Setting('hpu_other_demand_L_per_min', FLOAT, HPU_OTHER_DEMAND, 'Flow the other consumers '
            '(manipulators, tools) take at rated pressure, an orifice (needs hpu:=true).',
            ('supervisor',), unit='L/min', minimum=0.0, maximum=10000.0),
    Setting('hpu_pump_flow_loss_pct', FLOAT, 0.0, "Fault: this share of the pump's flow "
            'limit is lost (needs hpu:=true).', ('supervisor',), unit='%', minimum=0.0,
            maximum=100.0),
    Setting('hpu_pressure_setpoint_Pa', FLOAT, HPU_SETPOINT, "The pump compensator's "
            'working-pressure set point; another value is a fault (needs hpu:=true).',
            ('supervisor',), unit='Pa', minimum=1e6, maximum=1e8),
    Setting('hpu_total_loss', BOOL, False, 'Fault: the pump delivers nothing (its flow '
            'decays with the compensator lag; needs hpu:=true).', ('supervisor',)),
    Setting('hpu_line_leak_L_per_min', FLOAT, 0.0, 'Fault: a leak from the supply line to '
            'the return, this flow at rated pressure, an orifice (needs hpu:=true).',
            ('supervisor',), unit='L/min', minimum=0.0, maximum=10000.0),
    # the allocator
    Setting('layout', STRING, 'quantum', 'Vehicle layout: a name in config/ or a YAML path '
            "(in the fleet: the supervisor's).", ('allocator@allocator',), read_only=True),
    Setting('rate_hz', FLOAT, 100.0, 'Allocation rate; the rate limits use it.',
            ('allocator',), unit='Hz', minimum=1.0, maximum=1000.0, read_only=True),
    Setting('wrench_timeout_s', FLOAT, 0.5, 'With no request for this long, allocate zero.',
            ('allocator',), unit='s', minimum=0.01, maximum=60.0),
    Setting('disabled_thrusters', STRING_ARRAY, (), 'Thrusters to leave out (failed); the '
            'others take over. At least one must stay enabled.', ('allocator',)),
    Setting('flow_budget', BOOL, True, 'Keep the thrusts within the flow the HPU has for '
            f'the thrusters ({HPU_STATE.name}, else available_flow_m3_s): the request is scaled '
            'down along its direction.', ('allocator',)),
    Setting('available_flow_m3_s', FLOAT, LAYOUT_AVAILABLE_FLOW, 'The flow for the thrusters '
            f'while no {HPU_STATE.name} arrives (1 m^3/s = 60 000 L/min).', ('allocator',),
            unit='m^3/s', minimum=0.0, maximum=1.0),
    # the example controller (thruster_sim/ros/pose_controller.py)
    Setting('vehicle_type', STRING, 'quantum', 'Vehicle parameter set (name in config/vehicles '
            'or a YAML path) whose mass, added mass, linear damping and restoring set the '
            'gains.', ('controller',), read_only=True),
    Setting('setpoint_x_m', FLOAT, 0.0, 'Setpoint: x of base_link in odom (REP-105: east).',
            ('controller',), unit='m', minimum=-1e4, maximum=1e4),
    Setting('setpoint_y_m', FLOAT, 0.0, 'Setpoint: y of base_link in odom (north).',
            ('controller',), unit='m', minimum=-1e4, maximum=1e4),
    Setting('setpoint_z_m', FLOAT, 0.0, 'Setpoint: z of base_link in odom (up: -2 is 2 m down).',
            ('controller',), unit='m', minimum=-1e4, maximum=1e4),
    Setting('setpoint_yaw_deg', FLOAT, 0.0, 'Setpoint: heading, about the z axis of odom from '
            'its x axis.', ('controller',), unit='deg', minimum=-360.0, maximum=360.0),
    Setting('bandwidth_rad_s', FLOAT, 0.5, "Each axis is a PID loop on the axis's mass, added "
            'mass, linear damping and restoring, its three poles at -bandwidth (roll and pitch: '
            'one there, two at their own natural frequency, docs/VEHICLE.md).', ('controller',),
            unit='rad/s', minimum=0.01, maximum=10.0, read_only=True),
    Setting('max_force_N', FLOAT, 8000.0, 'Largest force the controller asks per axis.',
            ('controller',), unit='N', minimum=1.0, maximum=1e6, read_only=True),
    Setting('max_torque_Nm', FLOAT, 6000.0, 'Largest moment the controller asks per axis.',
            ('controller',), unit='N m', minimum=1.0, maximum=1e6, read_only=True),
    # the scripted manoeuvre (thruster_sim/ros/manoeuvre.py); it runs on wall time
    Setting('layout', STRING, 'quantum', 'Vehicle layout the fleet runs (a name in config/ or '
            'a YAML path): the thrusters it commands and the B T it prints as asked.',
            ('manoeuvre',), read_only=True),
    # every node
    Setting('use_sim_time', BOOL, False, f'true: the node clock follows {CLOCK.name} (set it on '
            'every node of the fleet).', ('thruster', 'supervisor', 'allocator', 'controller'),
            declared_by_rclpy=True),
)


def settings_of(kind: str, executable: str) -> tuple[Setting, ...]:
    """The settings node ``kind`` has in ``executable``, in declaration order."""
    return tuple(s for s in SETTINGS if s.belongs_to(kind, executable))


def _default_text(setting: Setting) -> str:
    if isinstance(setting.default, FromContext):
        return setting.default.text
    if setting.type == STRING_ARRAY:
        return '[]'
    if setting.type == STRING:
        return setting.default or '(empty)'
    return _text(setting.default)


def _range_text(setting: Setting, unit: bool = False) -> str:
    if setting.choices:
        return ', '.join(_text(c) for c in setting.choices)
    if setting.type in (FLOAT, INT):
        low = _bound_text(setting.bounds()[0], setting.minimum)
        high = _bound_text(setting.bounds()[1], setting.maximum)
        if unit and setting.unit:
            if isinstance(setting.maximum, FromContext):
                return f'{low} {setting.unit} – {high}'
            return f'{low} – {high} {setting.unit}'
        return f'{low} – {high}'
    return ''


def _title(kind: str, executable: str) -> str:
    if kind == 'thruster':
        return 'thruster_<name>' if executable == 'fleet' else 'thruster'
    return NODE_NAMES[kind]


def help_text(executable: str) -> str:
    """The parameter part of ``executable --help``: every setting of its nodes."""
    lines = []
    for kind in EXECUTABLE_NODES[executable]:
        lines.append(f'parameters of {_title(kind, executable)}'
                     + (' (-p thruster_<name>:NAME:=VALUE for one of them):'
                        if kind == 'thruster' and executable == 'fleet' else ':'))
        for setting in settings_of(kind, executable):
            details = [f'default {_default_text(setting)}']
            allowed = _range_text(setting, unit=True)
            if allowed:
                details.append(allowed)
            elif setting.unit:
                details.append(setting.unit)
            if setting.read_only:
                details.append('read-only')
            lines.append(textwrap.fill(f'{setting.doc} ({"; ".join(details)})', width=98,
                                       initial_indent=f'  {setting.name:<24} ',
                                       subsequent_indent=' ' * 27,
                                       break_on_hyphens=False))
    return '\n'.join(lines) + '\n'


def readme_tables() -> str:
    """The parameter tables of docs/PARAMETERS.md (markdown), one per node (docs_gen.py)."""
    parts = []
    for kind, heading in (('thruster', 'Thruster nodes (`thruster_<name>` in `fleet`, '
                                       '`thruster` standalone)'),
                          ('supervisor', 'Supervisor (`thruster_supervisor`)'),
                          ('allocator', 'Allocator (`thrust_allocator`)'),
                          ('controller', 'Example controller (`pose_controller`, executable '
                                         '`controller`)'),
                          ('manoeuvre', 'Scripted manoeuvre (`thruster_manoeuvre`, executable '
                                        '`manoeuvre`)')):
        rows = [f'{heading}:', '', '| parameter | default | range | unit | run time | node in | '
                'meaning |', '|---|---|---|---|---|---|---|']
        for setting in SETTINGS:
            where = [exe for exe in EXECUTABLE_NODES if kind in EXECUTABLE_NODES[exe]
                     and setting.belongs_to(kind, exe)]
            if not where:
                continue
            rows.append('| `{}` | {} | {} | {} | {} | {} | {} |'.format(
                setting.name, _default_text(setting), _range_text(setting), setting.unit,
                'read-only' if setting.read_only else 'yes',
                ', '.join(f'`{exe}`' for exe in where), setting.doc))
        parts.append('\n'.join(rows))
    return '\n\n'.join(parts) + '\n'


def _yaml_scalar(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        text = repr(value)
        return text if ('.' in text or 'e' in text or 'inf' in text) else f'{text}.0'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_yaml_scalar(v) for v in value) + ']'
    if isinstance(value, str):
        return f'"{value}"'
    return str(value)


def _node_block(node_name: str, kind: str, context: Mapping[str, Any],
                skip: Iterable[str] = ()) -> list[str]:
    lines = [f'{node_name}:', '  ros__parameters:']
    for setting in settings_of(kind, 'fleet'):
        if setting.declared_by_rclpy or setting.name in skip:
            continue
        allowed = _range_text(setting, unit=True)
        notes = [allowed] if allowed else []
        if setting.read_only:
            notes.append('read-only')
        lines.append(f'    # {setting.doc}' + (f' ({"; ".join(notes)})' if notes else ''))
        lines.append(f'    {setting.name}: {_yaml_scalar(setting.default_for(context))}')
    return lines


def hpu_context(layout) -> dict[str, float]:
    """What the supervisor's HPU settings' defaults follow from: the layout's ``hpu:``."""
    hpu = getattr(layout, 'hpu', None)
    if hpu is None:
        return {'hpu_other_demand_L_per_min': 0.0, 'hpu_pressure_setpoint_Pa': 3.2e7}
    return {'hpu_other_demand_L_per_min': hpu.other_demand_m3_per_s * 60000.0,
            'hpu_pressure_setpoint_Pa': hpu.pressure_setpoint_Pa}


def params_file_text(layout) -> str:
    """``config/fleet_params.yaml``: every setting of the fleet's nodes at its default.

    ``layout`` is a ``thruster_sim.layout.VehicleLayout``; the thruster nodes' defaults
    that follow from their type (eqs. 12, 15) are written with its values.
    """
    lines = ['# Every setting of the fleet\'s nodes at its default, for',
             '#   ros2 run thruster_sim fleet --ros-args --params-file \\',
             '#     $(ros2 pkg prefix thruster_sim)/share/thruster_sim/config/fleet_params.yaml',
             f'# (the {layout.vehicle} layout; generated from thruster_sim/settings.py by',
             '#  python -m thruster_sim.settings params-file).',
             '# Edit what you need and delete the rest. Integers are accepted for decimal values.',
             '']
    sim_time = next(s for s in SETTINGS if s.name == 'use_sim_time')
    lines += ['/**:', '  ros__parameters:', f'    # {sim_time.doc}',
              f'    use_sim_time: {_yaml_scalar(sim_time.default)}', '']
    lines += _node_block('thruster_supervisor', 'supervisor', hpu_context(layout))
    lines.append('')
    lines += _node_block('thrust_allocator', 'allocator', {
        'layout_available_flow_m3_s': layout_available_flow_m3_s(layout)})
    for mount in layout.thrusters:
        limits = mount.parameters.constraints
        lines.append('')
        lines.append(f'# {mount.name}: {mount.parameters.model_name}')
        lines += _node_block(NODE_NAMES['thruster'].format(name=mount.name), 'thruster', {
            'default_name': mount.name, 'thruster_name': mount.name,
            'type_max_thrust_N': limits.max_thrust_N,
            'type_max_thrust_rate_N_per_s': limits.max_thrust_rate_N_per_s})
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    """``python -m thruster_sim.settings params-file|readme|help EXE``: print generated text."""
    import sys
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ['params-file']:
        from .layout import load_layout
        sys.stdout.write(params_file_text(load_layout(args[1] if len(args) > 1 else 'quantum')))
    elif args[:1] == ['readme']:
        sys.stdout.write(readme_tables())
    elif args[:1] == ['help'] and len(args) == 2 and args[1] in EXECUTABLE_NODES:
        sys.stdout.write(help_text(args[1]))
    else:
        sys.stderr.write('usage: python -m thruster_sim.settings '
                         'params-file [LAYOUT] | readme | help EXECUTABLE\n')
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
