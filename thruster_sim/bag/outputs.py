"""The fleet's output messages built from a ``FleetSnapshot`` and written to a bag (rosbags only).

The same conventions as the live nodes, because both take every number from the
snapshot: ``thrust_wrench`` (force.x thrust, torque.x the reaction torque),
``joint_state`` (shaft angle, omega, motor torque), ``hydraulics`` (the row in
``HYDRAULICS_FIELDS`` order) per thruster, then ``body_wrench``; with the HPU model,
``hpu/supply_pressure`` (FluidPressure, Pa) and ``hpu/state`` (``HPU_FIELDS``); with the
vehicle, ``odom`` (Odometry: frame ``odom``, child the layout's frame, pose in odom, twist
in the body) and ``accel`` (AccelStamped in the body), as ``ros/vehicle.py`` publishes them.
"""

from __future__ import annotations

import sys

import numpy as np
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)

from ..fleet.system import FleetSnapshot
from ..fleet.telemetry import (HPU_FIELD_INDEX, HPU_FIELDS, HPU_LABEL, HYDRAULICS_FIELDS,
                               HYDRAULICS_LABEL)
from ..fleet.timing import FLEET_QOS, FleetQos
from ..layout import VehicleLayout
from .writing import BagWriter

__all__ = ['ACCEL_STAMPED', 'FLOAT64', 'FLOAT64_MULTI_ARRAY', 'FLUID_PRESSURE', 'JOINT_STATE',
           'ODOM_FRAME', 'ODOMETRY', 'WRENCH_STAMPED', 'FleetOutputs', 'bag_qos']

FLOAT64 = 'std_msgs/msg/Float64'
JOINT_STATE = 'sensor_msgs/msg/JointState'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
FLOAT64_MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'
FLUID_PRESSURE = 'sensor_msgs/msg/FluidPressure'
ODOMETRY = 'nav_msgs/msg/Odometry'
ACCEL_STAMPED = 'geometry_msgs/msg/AccelStamped'
#: The world frame of ``odom`` (REP-105), as the fleet's ``ros/vehicle.py`` names it.
ODOM_FRAME = 'odom'
#: rmw's "infinite" duration, as rosbag2 records a QoS without deadline or lifespan.
_INFINITE = QosTime(sec=9223372036, nsec=854775807)


def bag_qos(qos: FleetQos = FLEET_QOS) -> Qos:
    """The offered QoS profile a bag records for a publisher with ``qos``."""
    return Qos(QosHistory.KEEP_LAST, qos.depth,
               QosReliability.RELIABLE if qos.reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if qos.transient_local else QosDurability.VOLATILE,
               _INFINITE, _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False)


class _SerializedPeriod:
    """The CDR of a fixed set of messages, serialised again and again into one buffer.

    What ``typestore.serialize_cdr`` does, minus its per-call work: every message keeps
    its size (its strings and arrays keep their lengths, only numbers change), so each has
    a fixed slice of one buffer with the encapsulation header written once, and the
    typestore's own generated serialiser fills the rest.  ``serialize`` returns views of
    the buffer: they hold the data until the next call (the bag writer copies it).
    """

    def __init__(self, typestore, messages) -> None:
        little_endian = sys.byteorder == 'little'
        self._typestore = typestore
        plan, offset = [], 0
        for connection, message in messages:
            msgdef = typestore.get_msgdef(message.__msgtype__)
            size = 4 + msgdef.getsize_cdr(0, message, typestore)
            serializer = msgdef.serialize_cdr_le if little_endian else msgdef.serialize_cdr_be
            plan.append((connection, message, serializer, offset, size))
            offset += size
        self.buffer = bytearray(offset)
        view = memoryview(self.buffer)
        self._jobs = []
        for connection, message, serializer, start, size in plan:
            view[start:start + 2] = bytes((0, little_endian))   # CDR_LE or CDR_BE, options 0
            self._jobs.append((serializer, view[start + 4:start + size], message, connection,
                               view[start:start + size].toreadonly(), size))

    def serialize(self) -> list[tuple[object, memoryview]]:
        """Serialise every message as it stands now: [(connection, CDR bytes)]."""
        typestore = self._typestore
        out = []
        for serializer, body, message, connection, data, size in self._jobs:
            if serializer(body, 0, message, typestore) + 4 != size:
                raise RuntimeError(f'{message.__msgtype__} changed its serialised size')
            out.append((connection, data))
        return out


class FleetOutputs:
    """Builds and writes the messages the fleet's nodes publish for one snapshot.

    The messages of a period are built once, here, and only their numbers change from
    one period to the next: all headers share one stamp, the joint states' and
    hydraulics' arrays are views into two tables filled from the snapshot.  ``hpu``: the
    fleet has the HPU model, so its two topics are written too; ``vehicle``: it has the
    vehicle, so ``odom`` and ``accel`` are.  ``joint_names``, ``frame_ids``: each thruster's
    (default ``<name>_joint``, ``<name>``); ``telemetry_every``: the thrusters' topics only
    on every this many periods of the grid ``telemetry_grid`` (origin ns, period ns), counted
    from its origin, as the fleet publishes them (thruster_telemetry_rate_hz).
    """

    def __init__(self, writer: BagWriter, typestore, layout: VehicleLayout, namespace: str,
                 joint_names: list[str] | None = None, hpu: bool = False,
                 vehicle: bool = False, frame_ids: list[str] | None = None,
                 telemetry_every: int = 1, telemetry_grid: tuple[int, int] = (0, 1)) -> None:
        self.writer, self.typestore, self.layout = writer, typestore, layout
        self.telemetry_every = int(telemetry_every)
        self._telemetry_grid = telemetry_grid
        self.types = types = typestore.types
        self.count = 0
        qos = [bag_qos()]
        self.connections = []
        for name in layout.names:
            base = f'{namespace}thrusters/{name}'
            self.connections.append(tuple(
                writer.add_connection(f'{base}/{topic}', msgtype, typestore=typestore,
                                      offered_qos_profiles=qos)
                for topic, msgtype in (('thrust_wrench', WRENCH_STAMPED),
                                       ('joint_state', JOINT_STATE),
                                       ('hydraulics', FLOAT64_MULTI_ARRAY))))
        self.body_connection = writer.add_connection(
            f'{namespace}body_wrench', WRENCH_STAMPED, typestore=typestore,
            offered_qos_profiles=qos)
        n = len(layout.names)
        joint_names = joint_names or [f'{name}_joint' for name in layout.names]
        self._stamp = types['builtin_interfaces/msg/Time'](sec=0, nanosec=0)
        layout_message = types['std_msgs/msg/MultiArrayLayout'](
            dim=[types['std_msgs/msg/MultiArrayDimension'](
                label=HYDRAULICS_LABEL, size=len(HYDRAULICS_FIELDS),
                stride=len(HYDRAULICS_FIELDS))], data_offset=0)
        #: Rows (position, velocity, effort) of every thruster's one-joint JointState.
        self._joint = np.zeros((3, n))
        #: Row i is thruster i's hydraulics data, in HYDRAULICS_FIELDS order.
        self._hydraulics = np.zeros((n, len(HYDRAULICS_FIELDS)))
        frame_ids = frame_ids or list(layout.names)
        self._wrenches = [self._wrench(frame) for frame in frame_ids]
        header = types['std_msgs/msg/Header']
        self._joint_states = [
            types[JOINT_STATE](header=header(stamp=self._stamp, frame_id=''),
                               name=[joint_names[i]], position=self._joint[0, i:i + 1],
                               velocity=self._joint[1, i:i + 1], effort=self._joint[2, i:i + 1])
            for i in range(n)]
        hydraulics = [types[FLOAT64_MULTI_ARRAY](layout=layout_message,
                                                 data=self._hydraulics[i]) for i in range(n)]
        self._body = self._wrench(layout.frame_id)
        #: (connection, message) in the order the fleet's nodes publish them.
        self._messages = [pair for i, (wrench_c, joint_c, hydraulics_c) in
                          enumerate(self.connections)
                          for pair in ((wrench_c, self._wrenches[i]),
                                       (joint_c, self._joint_states[i]),
                                       (hydraulics_c, hydraulics[i]))]
        #: How many of the messages are the thrusters' (first), the rest the fleet's.
        self._thruster_messages = len(self._messages)
        self._messages.append((self.body_connection, self._body))
        self._hpu_state = np.zeros(len(HPU_FIELDS))
        self._pressure = None
        if hpu:
            self._pressure = types[FLUID_PRESSURE](
                header=header(stamp=self._stamp, frame_id=layout.frame_id), fluid_pressure=0.0,
                variance=0.0)
            state = types[FLOAT64_MULTI_ARRAY](
                layout=types['std_msgs/msg/MultiArrayLayout'](
                    dim=[types['std_msgs/msg/MultiArrayDimension'](
                        label=HPU_LABEL, size=len(HPU_FIELDS), stride=len(HPU_FIELDS))],
                    data_offset=0), data=self._hpu_state)
            for topic, msgtype, message in (('hpu/supply_pressure', FLUID_PRESSURE,
                                             self._pressure),
                                            ('hpu/state', FLOAT64_MULTI_ARRAY, state)):
                self._messages.append((writer.add_connection(
                    f'{namespace}{topic}', msgtype, typestore=typestore,
                    offered_qos_profiles=qos), message))
        self._odom = self._accel = None
        if vehicle:
            self._add_vehicle(namespace, header, qos)
        self._serialized = _SerializedPeriod(typestore, self._messages)
        self._fleet_serialized = _SerializedPeriod(
            typestore, self._messages[self._thruster_messages:])

    def _add_vehicle(self, namespace: str, header, qos) -> None:
        """The ``odom`` and ``accel`` messages on the shared stamp, all zero, and their topics."""
        types, frame = self.types, self.layout.frame_id
        vector = types['geometry_msgs/msg/Vector3']

        def twist(kind: str):
            return types[f'geometry_msgs/msg/{kind}'](
                linear=vector(x=0.0, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0))
        pose = types['geometry_msgs/msg/Pose'](
            position=types['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
            orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
        self._odom = types[ODOMETRY](
            header=header(stamp=self._stamp, frame_id=ODOM_FRAME), child_frame_id=frame,
            pose=types['geometry_msgs/msg/PoseWithCovariance'](pose=pose,
                                                               covariance=np.zeros(36)),
            twist=types['geometry_msgs/msg/TwistWithCovariance'](twist=twist('Twist'),
                                                                 covariance=np.zeros(36)))
        self._accel = types[ACCEL_STAMPED](header=header(stamp=self._stamp, frame_id=frame),
                                           accel=twist('Accel'))
        for topic, msgtype, message in (('odom', ODOMETRY, self._odom),
                                        ('accel', ACCEL_STAMPED, self._accel)):
            self._messages.append((self.writer.add_connection(
                f'{namespace}{topic}', msgtype, typestore=self.typestore,
                offered_qos_profiles=qos), message))

    def _wrench(self, frame_id: str):
        """A WrenchStamped on the shared stamp, all zero."""
        types = self.types
        vector = types['geometry_msgs/msg/Vector3']
        return types[WRENCH_STAMPED](
            header=types['std_msgs/msg/Header'](stamp=self._stamp, frame_id=frame_id),
            wrench=types['geometry_msgs/msg/Wrench'](force=vector(x=0.0, y=0.0, z=0.0),
                                                     torque=vector(x=0.0, y=0.0, z=0.0)))

    def write(self, snapshot: FleetSnapshot, log_time_ns: int) -> None:
        """Write every thruster's wrench, joint state and hydraulics, then the body wrench."""
        self._stamp.sec, self._stamp.nanosec = snapshot.stamp
        for wrench, thrust, torque in zip(self._wrenches, snapshot.thrust_N.tolist(),
                                          snapshot.axial_torque_Nm.tolist()):
            wrench.wrench.force.x, wrench.wrench.torque.x = thrust, torque
        self._joint[:] = snapshot.shaft_angle_rad, snapshot.omega_rads, snapshot.motor_torque_Nm
        self._hydraulics[:] = snapshot.hydraulics
        force, torque = self._body.wrench.force, self._body.wrench.torque
        force.x, force.y, force.z, torque.x, torque.y, torque.z = snapshot.body_wrench.tolist()
        if self._pressure is not None:
            self._hpu_state[:] = snapshot.hpu
            self._pressure.fluid_pressure = float(
                snapshot.hpu[HPU_FIELD_INDEX['supply_pressure_Pa']])
        if self._odom is not None:
            self._write_vehicle(snapshot.vehicle)
        write = self.writer.write
        # The fleet publishes thruster telemetry on its origin's tick and every so many after.
        origin, period = self._telemetry_grid
        serialized = (self._serialized if self.telemetry_every == 1 or
                      (snapshot.stamp_ns - origin) // period % self.telemetry_every == 0
                      else self._fleet_serialized)
        for connection, data in serialized.serialize():
            write(connection, log_time_ns, data)
            self.count += 1

    def _write_vehicle(self, vehicle) -> None:
        """Fill ``odom`` and ``accel`` from the snapshot's ``VehicleOutputs``."""
        pose, twist = self._odom.pose.pose, self._odom.twist.twist
        position, orientation = pose.position, pose.orientation
        position.x, position.y, position.z = vehicle.position_m.tolist()
        (orientation.x, orientation.y, orientation.z,
         orientation.w) = vehicle.quaternion_xyzw.tolist()
        for target, values in ((twist, vehicle.twist), (self._accel.accel,
                                                        vehicle.acceleration)):
            (target.linear.x, target.linear.y, target.linear.z, target.angular.x,
             target.angular.y, target.angular.z) = values.tolist()
