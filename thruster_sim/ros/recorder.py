"""Recording the fleet's topics to a rosbag2 bag (a directory with metadata.yaml and an MCAP file).

The format is that of Jazzy's ``ros2 bag record`` (``writing.BagWriter``: version 9,
``<bag>_0.mcap``, ros2msg schemas, CDR messages, offered QoS profiles and type
hashes in the channels and the metadata, CRCs).  Messages are recorded as the
serialized bytes the subscription receives (``raw=True``): nothing is
deserialised to be written.  New topics are discovered on the ROS graph, polled
every ``DISCOVERY_INTERVAL_S`` (rosbag2's ``topic_polling_interval``), so
publishers in other processes are recorded too.

Topics published and taken in the recorder's own process skip DDS (``local_topics``): the
recorder takes every node's ``LocalTopics`` when it is created, before it looks at the graph.
A ``LocalPublisher`` serialises each message once, publishes the bytes and the recorder
writes the same bytes, with the publishing time as log time (lossless by construction, and
the process does not receive what it sends); such a topic gets no subscription.  Should a
publisher in another node appear on it, the recorder subscribes to it from then on like to
any other topic, and the local publisher publishes plainly, so nothing is recorded twice
(on a latched topic the new subscription is handed the local publishers' history too: what
was written from their bytes already is not written again).
A ``ReceivedTap`` puts the bytes a node of the process received in the bag with the time the
node hands the command to the fleet system, so that a re-simulation sees each command at the
very time the live system applied it; such a topic gets no subscription of the recorder's.

Crash safety: the MCAP writer keeps the current chunk in memory; the recorder
closes a chunk at least every ``flush_interval_s`` of wall time (1 s by default;
a paused simulation clock does not stop it), so after SIGKILL the file is
readable up to the last closed chunk and at most that interval of messages
(plus what the OS had not written) is lost.  A clean close (Ctrl-C, SIGTERM)
writes the MCAP summary and metadata.yaml.
"""

from __future__ import annotations

import fnmatch
import shutil
from collections import Counter, deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.outputs import bag_qos
from ..bag.recording import (CLOSE_ERRORS, DEFAULT_TOPICS, RecorderSettings, check_directory,
                             message_definition, open_recording, qos_of)
from .interfaces import message_class
from .local_topics import LocalPublisher, LocalTopics, ReceivedTap

__all__ = ['BagRecorder', 'RecorderSettings', 'DEFAULT_TOPICS', 'check_directory']

#: How often the graph is searched for new topics: rosbag2's default topic_polling_interval
#: (100 ms), so a new publisher loses no more of its first messages than under rosbag2.
DISCOVERY_INTERVAL_S = 0.1


@dataclass
class _Topic:
    connection: object
    local: bool = False                 #: written by LocalPublisher, not received through DDS
    received: bool = False              #: written by a ReceivedTap of a subscribing node
    #: a latched local topic: the bytes its LocalPublishers wrote, as many as their histories
    #: keep (what a DDS subscription made later is handed again)
    written_locally: deque | None = None


@dataclass
class BagRecorder:
    """Records matching topics of ``node``'s graph into one bag until ``close``; ``local``:
    the ``LocalTopics`` of the nodes of this process, recorded without DDS."""

    node: object
    settings: RecorderSettings = field(default_factory=RecorderSettings)
    local: Sequence[LocalTopics] = ()

    def __post_init__(self) -> None:
        namespace = self.node.get_namespace().rstrip('/') + '/'
        patterns = self.settings.topics or DEFAULT_TOPICS
        self.patterns = [p.format(ns=namespace) if p.startswith('{ns}') else
                         (p if p.startswith('/') else namespace + p) for p in patterns]
        self.path = self._open()
        self._clock = self.node.get_clock()
        self.topics: dict[str, _Topic] = {}
        self.failed: str | None = None
        self._subscriptions = {}
        #: topic -> (the nodes of this process that publish it, their LocalPublishers)
        self._local: dict[str, tuple[set, list[LocalPublisher]]] = {}
        #: topics whose received messages nodes of this process record (their taps)
        self._received: set[str] = set()
        self._rejected_types: set[str] = set()
        self._unwanted: set[str] = set()        # topics on the graph no pattern matches
        for topics in self.local:
            for publisher in topics.publishers:
                self._take_publisher(publisher)
            for tap in topics.taps:
                self._take_tap(tap)
        self.discover()
        # On the steady clock: with use_sim_time a paused /clock must stop neither the
        # discovery of new publishers nor the flushing.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.node.create_timer(DISCOVERY_INTERVAL_S, self.discover,
                                                       clock=steady)
        self._flush_timer = self.node.create_timer(self.settings.flush_interval_s, self.flush,
                                                   clock=steady)

    # -- opening --------------------------------------------------------------------------

    def _open(self) -> Path:
        path, self.writer = open_recording(self.settings)
        self._closed = False
        return path

    # -- topics ---------------------------------------------------------------------------

    def _wanted(self, topic: str) -> bool:
        return any(fnmatch.fnmatchcase(topic, pattern) for pattern in self.patterns)

    def _take_publisher(self, local: LocalPublisher) -> None:
        """Record ``local``'s messages directly (a topic the recorder does not record: not)."""
        topic = local.publisher.topic_name
        if self.failed or not self._wanted(topic):
            return
        local.recorder = self
        nodes, publishers = self._local.setdefault(topic, (set(), []))
        nodes.add((local.node.get_name(), local.node.get_namespace()))
        publishers.append(local)
        entry = self.topics.get(topic)
        if entry is None:
            infos = self.node.get_publishers_info_by_topic(topic)
            if infos:       # else discovery adds it once the graph lists the publisher
                self._add(topic, infos[0].topic_type)
        elif entry.local:
            local.entry = entry

    def _take_tap(self, tap: ReceivedTap) -> None:
        """Have the subscribing node write what it receives on ``tap``'s topic, with its time."""
        if self.failed or not self._wanted(tap.topic):
            return
        tap.recorder = self
        self._received.add(tap.topic)

    def write_received(self, tap: ReceivedTap, data: bytes, log_time_ns: int) -> None:
        """Write bytes a node received on a tapped topic."""
        if self.failed or self._closed:
            return
        entry = self.topics.get(tap.topic)
        if entry is None:
            # The first message, before discovery listed the topic: add it now (its
            # publisher is known, it sent this) so that no command is missing.
            self._add(tap.topic, tap.type_name)
            entry = self.topics.get(tap.topic)
            if entry is None:
                entry = self._add_received(tap.topic, tap.type_name)
                if entry is None:
                    return
        self.write(entry, data, log_time_ns)

    def _add_received(self, topic: str, type_name: str) -> _Topic | None:
        """A received topic whose publisher the graph does not list yet: the fleet's QoS."""
        try:
            msgdef, rihs01 = message_definition(type_name)
        except Exception:  # noqa: BLE001 - a type the typestore lacks is not recorded
            return None
        connection = self.writer.add_connection(
            topic, type_name, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=[bag_qos()])
        entry = self.topics[topic] = _Topic(connection, received=True)
        return entry

    def _foreign_publishers(self, topic: str) -> bool:
        nodes = self._local[topic][0]
        return any((info.node_name, info.node_namespace) not in nodes
                   for info in self.node.get_publishers_info_by_topic(topic))

    def discover(self) -> None:
        """Subscribe to every matching topic that has appeared on the graph."""
        if self.failed:
            return
        for topic, types in self.node.get_topic_names_and_types():
            entry = self.topics.get(topic)
            if entry is not None:
                if (entry.local and topic in self._local
                        and self.node.count_publishers(topic) > len(self._local[topic][0])
                        and self._foreign_publishers(topic)):
                    # Another process publishes here too: from now on record it through DDS.
                    entry.local = False
                    self._subscribe(topic, entry, message_class(entry.connection.msgtype))
                    self.node.get_logger().info(
                        f'recording {topic} through DDS: it has publishers in other processes')
                continue
            if topic in self._unwanted:
                continue
            if not self._wanted(topic):
                self._unwanted.add(topic)       # the patterns are fixed: never wanted
                continue
            if len(types) != 1:
                continue
            self._add(topic, types[0])

    def _add(self, topic: str, type_name: str) -> None:
        publishers = self.node.get_publishers_info_by_topic(topic)
        if not publishers:
            return  # only subscribers so far: nothing to record, and no offered QoS yet
        try:
            msgdef, known_rihs01 = message_definition(type_name)
            cls = message_class(type_name)
        except Exception as error:  # unknown to the typestore or not importable
            if type_name not in self._rejected_types:
                self._rejected_types.add(type_name)
                self.node.get_logger().warning(f'not recording {topic}: type {type_name} '
                                               f'unknown ({error})')
            return
        digest = publishers[0].topic_type_hash
        rihs01 = (f'RIHS01_{bytes(digest.value).hex()}' if digest.version == 1
                  else known_rihs01)
        connection = self.writer.add_connection(
            topic, type_name, msgdef=msgdef, rihs01=rihs01,
            offered_qos_profiles=[qos_of(p.qos_profile) for p in publishers])
        entry = self.topics[topic] = _Topic(connection)
        if topic in self._received:
            entry.received = True       # the subscribing node writes it
            return
        local = self._local.get(topic)
        if local is not None and not self._foreign_publishers(topic):
            entry.local = True
            qos = [publisher.publisher.qos_profile for publisher in local[1]]
            if all(int(q.durability) == int(DurabilityPolicy.TRANSIENT_LOCAL) for q in qos):
                entry.written_locally = deque(maxlen=sum(q.depth for q in qos))
            for publisher in local[1]:
                publisher.entry = entry
            return
        self._subscribe(topic, entry, cls, publishers)

    def _subscribe(self, topic: str, entry: _Topic, cls, publishers=None) -> None:
        if publishers is None:
            publishers = self.node.get_publishers_info_by_topic(topic)
        # Keep-all history: a burst never overwrites a message before it is written.  As
        # rosbag2 does: reliable and transient local where every publisher offers it, so a
        # latched topic's messages sent before this subscription matched are recorded too.
        reliable = all(int(p.qos_profile.reliability) == int(ReliabilityPolicy.RELIABLE)
                       for p in publishers)
        latched = all(int(p.qos_profile.durability) == int(DurabilityPolicy.TRANSIENT_LOCAL)
                      for p in publishers)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                         reliability=(ReliabilityPolicy.RELIABLE if reliable
                                      else ReliabilityPolicy.BEST_EFFORT),
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                     else DurabilityPolicy.VOLATILE))
        written = Counter(entry.written_locally or ()) if latched else Counter()
        entry.written_locally = None

        def take(data: bytes) -> None:
            if written and data in written:     # handed again from a local history
                written[data] -= 1
                if not written[data]:
                    del written[data]
                return
            self.write(entry, data)
        self._subscriptions[topic] = self.node.create_subscription(cls, topic, take, qos,
                                                                   raw=True)

    def write(self, entry: _Topic, data: bytes, log_time_ns: int | None = None) -> None:
        """Write one serialized message of ``entry``'s topic (log time default: now)."""
        if self.failed:
            return
        if log_time_ns is None:
            log_time_ns = self._clock.now().nanoseconds
        if entry.written_locally is not None:
            entry.written_locally.append(data)
        try:
            self.writer.write(entry.connection, log_time_ns, data)
        except OSError as error:
            self._fail(f'writing {self.path} failed: {error.strerror or error}')

    def _fail(self, reason: str) -> None:
        self.failed = reason
        self.node.get_logger().error(f'recording stopped: {reason}')

    def flush(self) -> None:
        """Close the MCAP chunk in memory so that a crash loses at most one interval."""
        if self.failed or self._closed:
            return
        try:
            self.writer.flush()
        except OSError as error:
            self._fail(f'writing {self.path} failed: {error.strerror or error}')

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self.writer.message_count

    def _stop_recording(self) -> None:
        for timer in (self._discovery_timer, self._flush_timer):
            self.node.destroy_timer(timer)
        for subscription in self._subscriptions.values():
            self.node.destroy_subscription(subscription)
        self._subscriptions.clear()
        for entry in self.topics.values():
            entry.local = False         # local publishers publish plainly from now on

    def close(self) -> None:
        """Write the summary and metadata.yaml; the bag is complete afterwards."""
        if self._closed:
            return
        self._closed = True
        self._stop_recording()
        logger = self.node.get_logger()
        try:
            self.writer.close()
        except CLOSE_ERRORS as error:
            logger.error(f'closing {self.path} failed: {error}')
            return
        logger.info(f'recorded {self.message_count} messages on {len(self.topics)} topics to '
                    f'{self.path}')

    def discard(self) -> None:
        """Remove the bag: the process failed to start, so it holds nothing of a run."""
        if self._closed:
            return
        self._closed = True
        self._stop_recording()
        self.writer.abort()
        shutil.rmtree(self.path, ignore_errors=True)

