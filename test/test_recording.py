"""The fleet records itself: a rosbag2 MCAP bag read back by rosbags and by mcap."""

import math
import signal
import struct
import time

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from rosutil import Process, now_s, stream, wait_until

THRUSTERS = ['hfl', 'hfr', 'hrl', 'hrr', 'vfl', 'vfr', 'vrl', 'vrr']


def only_bag(directory):
    bags = [p for p in directory.iterdir() if p.is_dir()]
    assert len(bags) == 1, bags
    return bags[0]


def start_recording_fleet(tmp_path, probe, *extra):
    bags = tmp_path / 'bags'
    fleet = Process('fleet', '-p', f'record_directory:={bags}', *extra, log_dir=tmp_path)
    for name in THRUSTERS:
        probe.listen(WrenchStamped, f'thrusters/{name}/thrust_wrench')
    for name in ('hfl', 'vrr'):
        probe.listen(JointState, f'thrusters/{name}/joint_state')
        probe.listen(Float64MultiArray, f'thrusters/{name}/hydraulics')
    probe.listen(WrenchStamped, 'body_wrench')
    probe.wait_for('body_wrench', 5, timeout=30)
    # The thruster node subscribes, and records what it takes with the time it stores the
    # command with: the recorder has no subscription of its own there.
    probe.publish(Float64, 'thrusters/hfl/cmd_thrust', Float64(data=0.0))
    probe.wait_for_matched('thrusters/hfl/cmd_thrust', count=1)
    return fleet, bags


def let_the_fleet_take_in(probe, topics):
    """Return once the fleet has handled all the probe published on ``topics``.

    Acknowledged: in its subscriptions' queues.  Handled: its executor takes events in
    order, so once it published a body wrench stamped 0.1 s later they are written.
    """
    for topic in topics:
        probe.wait_for_acknowledged(topic)
    probe.wait_for_stamp('body_wrench', now_s() + 0.1,
                         where=lambda m: m.header.frame_id == 'base_link')


def test_bag_of_the_fleet_reads_back_complete(tmp_path, probe):
    fleet, bags = start_recording_fleet(tmp_path, probe)
    published = 300
    for k in range(published):                       # 3 s of a 100 Hz controller
        probe.publish(Float64, 'thrusters/hfl/cmd_thrust', Float64(data=10.0 * k))
        time.sleep(0.01)
    let_the_fleet_take_in(probe, ['thrusters/hfl/cmd_thrust'])
    assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    bag = only_bag(bags)
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['version'] == 9 and metadata['storage_identifier'] == 'mcap'
    topics = {t['topic_metadata']['name']: t for t in metadata['topics_with_message_count']}
    expected = ({f'/thrusters/{n}/{kind}' for n in THRUSTERS
                 for kind in ('thrust_wrench', 'joint_state', 'hydraulics')}
                | {'/body_wrench', '/diagnostics', '/thrusters/hfl/cmd_thrust'})
    assert expected <= set(topics)
    wrench_meta = topics['/thrusters/hfl/thrust_wrench']['topic_metadata']
    assert wrench_meta['type_description_hash'].startswith('RIHS01_')
    assert wrench_meta['offered_qos_profiles'][0]['reliability'] == 'reliable'

    # rosbags: every command published after discovery is there, in order.
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=typestore) as reader:
        by_topic = {}
        for connection, timestamp, raw in reader.messages():
            by_topic.setdefault(connection.topic, []).append(
                (timestamp, reader.deserialize(raw, connection.msgtype)))
    commands = [m.data for _, m in by_topic['/thrusters/hfl/cmd_thrust']]
    assert commands[-published:] == [10.0 * k for k in range(published)]
    for topic, messages in by_topic.items():
        stamps = [t for t, _ in messages]
        assert stamps == sorted(stamps), topic
    # Nothing lost, nothing twice: over the same stretch of time, the bag holds exactly the
    # messages an independent subscriber (the probe, another process) received, and the
    # fleet's own outputs (recorded from the bytes it publishes) from their first message on.
    def stamp(message):
        if not hasattr(message, 'header'):                   # hydraulics: by t_s
            return round(message.data[0] * 1e9)
        return message.header.stamp.sec * 10 ** 9 + message.header.stamp.nanosec
    local = ([f'thrusters/{n}/thrust_wrench' for n in THRUSTERS] + ['body_wrench']
             + [f'thrusters/{n}/{kind}' for n in ('hfl', 'vrr')
                for kind in ('joint_state', 'hydraulics')])
    for topic in local:
        bagged = [stamp(m) for _, m in by_topic['/' + topic]]
        seen = [stamp(m) for m in probe.messages(topic)]
        assert len(set(bagged)) == len(bagged), topic
        assert bagged[0] <= seen[0], topic
        low, high = seen[0], min(bagged[-1], seen[-1])
        window = [t for t in seen if low <= t <= high]
        assert len(window) >= 250, topic
        assert [t for t in bagged if low <= t <= high] == window, topic

    # mcap, independently: ros2 profile, ros2msg schemas with their dependencies, CDR.
    with (bag / f'{bag.name}_0.mcap').open('rb') as stream_:
        reader = make_reader(stream_)
        header_profile = reader.get_header().profile
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        counts = summary.statistics.channel_message_counts
        channels = {c.topic: c for c in summary.channels.values()}
    assert header_profile == 'ros2'
    wrench_schema = schemas['geometry_msgs/msg/WrenchStamped']
    assert wrench_schema.encoding == 'ros2msg'
    text = wrench_schema.data.decode()
    assert text.startswith('std_msgs/Header header') and 'MSG: geometry_msgs/Wrench' in text
    assert all(c.message_encoding == 'cdr' for c in channels.values())
    assert sum(counts.values()) == metadata['message_count']
    assert counts[channels['/thrusters/hfl/cmd_thrust'].id] == len(commands)


def test_a_local_topic_published_from_another_process_too_is_recorded_once(tmp_path, probe):
    # body_wrench is recorded from the supervisor's own bytes until another process publishes
    # on it too; from then on through DDS, still every message once. /diagnostics, which the
    # fleet publishes as well, is always recorded through DDS.
    probe.listen(DiagnosticArray, '/diagnostics')
    fleet, bags = start_recording_fleet(tmp_path, probe)
    probe.publish(WrenchStamped, 'body_wrench', WrenchStamped())
    probe.wait_for_matched('body_wrench', count=2)          # the probe's and the recorder's
    foreign = WrenchStamped()
    foreign.header.frame_id = 'foreign'
    sent = 150
    for k in range(sent):
        foreign.wrench.force.x = float(k)
        probe.publish(WrenchStamped, 'body_wrench', foreign)
        if k % 50 == 0:
            probe.publish(DiagnosticArray, '/diagnostics', DiagnosticArray(
                status=[DiagnosticStatus(name='test: foreign', message=str(k))]))
        time.sleep(0.01)
    let_the_fleet_take_in(probe, ['body_wrench', '/diagnostics'])
    assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    assert 'recording /body_wrench through DDS' in fleet.output()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([only_bag(bags)], default_typestore=typestore) as reader:
        body, diagnostics = [], []
        for connection, _, raw in reader.messages():
            if connection.topic == '/body_wrench':
                body.append(reader.deserialize(raw, connection.msgtype))
            elif connection.topic == '/diagnostics':
                diagnostics.append(reader.deserialize(raw, connection.msgtype))
    forces = [m.wrench.force.x for m in body if m.header.frame_id == 'foreign']
    assert forces == [float(k) for k in range(sent)]

    def stamp(message):
        return message.header.stamp.sec * 10 ** 9 + message.header.stamp.nanosec

    def same_in_window(bagged, seen, at_least):
        assert len(bagged) == len(set(bagged)) >= at_least
        low, high = seen[0], min(bagged[-1], seen[-1])
        assert [t for t in bagged if low <= t <= high] == [t for t in seen if low <= t <= high]
    same_in_window([stamp(m) for m in body if m.header.frame_id == 'base_link'],
                   [stamp(m) for m in probe.messages('body_wrench')
                    if m.header.frame_id == 'base_link'], 200)
    assert [s.message for a in diagnostics for s in a.status
            if s.name == 'test: foreign'] == ['0', '50', '100']

    def of_hfl(arrays):
        return [stamp(a) for a in arrays if a.status[0].name == 'thruster_sim: hfl']
    same_in_window(of_hfl(diagnostics), of_hfl(probe.messages('/diagnostics')), 2)


def test_a_latched_local_topic_another_node_publishes_too_is_recorded_once(tmp_path, ros):
    """fault_events is latched (transient local): the supervisor's own events are written
    from its bytes until a node outside the recorder's LocalTopics (a thruster process)
    publishes on it; the recorder's DDS subscription from then on is handed the latched
    history of both, the supervisor's events it wrote already among them.  Each message in
    the bag once: 3 of the supervisor before and 1 after, 2 of the other node before and 1
    after."""
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    from thruster_sim.ros.fleet_events import settings_event
    from thruster_sim.ros.interfaces import fleet_qos
    from thruster_sim.ros.local_topics import LocalTopics
    from thruster_sim.ros.recorder import BagRecorder, RecorderSettings
    from thruster_sim.topics import FAULT_EVENTS

    supervisor, other = Node('latched_supervisor'), Node('latched_thruster')
    executor = EventsExecutor()
    for node in (supervisor, other):
        executor.add_node(node)
    local = LocalTopics(supervisor)
    events = local.publisher(FAULT_EVENTS)
    bags = tmp_path / 'bags'
    recorder = BagRecorder(supervisor, RecorderSettings(directory=bags,
                                                        topics=['/fault_events']),
                           local=[local])
    try:
        def spin_until(condition, what):
            wait_until(lambda: executor.spin_once(timeout_sec=0.02) or condition(), 30, what)

        spin_until(lambda: '/fault_events' in recorder.topics, 'the recorder took the topic')
        for k in range(3):
            events.publish(settings_event('/latched_supervisor', {'k': k}, (k + 1) * 10 ** 9))
        assert recorder.message_count == 3      # written from the publisher's bytes
        foreign = other.create_publisher(type(settings_event('', {}, 0)), '/fault_events',
                                         fleet_qos(FAULT_EVENTS.qos))
        for k in range(2):
            foreign.publish(settings_event('/latched_thruster', {'k': k}, (k + 1) * 10 ** 9))
        spin_until(lambda: not recorder.topics['/fault_events'].local,
                   'the recorder subscribed through DDS')
        # One more of each: each writer's history comes before its live messages.
        events.publish(settings_event('/latched_supervisor', {'k': 3}, 4 * 10 ** 9))
        foreign.publish(settings_event('/latched_thruster', {'k': 2}, 3 * 10 ** 9))
        spin_until(lambda: recorder.message_count >= 7,
                   lambda: f'{recorder.message_count} of 7 messages recorded')
    finally:
        recorder.close()
        executor.shutdown()
        for node in (supervisor, other):
            node.destroy_node()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    recorded = []
    with AnyReader([only_bag(bags)], default_typestore=typestore) as reader:
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            recorded += [(s.name, s.values[0].value) for s in message.status]
    assert sorted(recorded) == sorted(
        [('/latched_supervisor', str(k)) for k in range(4)]
        + [('/latched_thruster', str(k)) for k in range(3)]), recorded


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGKILL])
def test_signals_close_the_bag_or_leave_it_readable(tmp_path, probe, sig):
    fleet, bags = start_recording_fleet(tmp_path, probe, '-p', 'record_flush_interval_s:=0.5')
    stream(probe, Float64, {'thrusters/hfl/cmd_thrust': Float64(data=2000.0)}, 2.0)
    killed_at_ns = time.time_ns()
    code = fleet.stop(sig)
    bag = only_bag(bags)
    mcap_file = bag / f'{bag.name}_0.mcap'
    if sig == signal.SIGTERM:
        assert code == 0
        assert (bag / 'metadata.yaml').is_file()
        with mcap_file.open('rb') as stream_:
            assert make_reader(stream_).get_summary() is not None
        return
    assert code == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()       # written only on a clean close
    # Readable up to the last chunk written, and that is at most the flush interval old.
    last_log_time, count = 0, 0
    with mcap_file.open('rb') as stream_:
        try:
            for record in StreamReader(stream_, skip_magic=False).records:
                if type(record).__name__ == 'Message':
                    last_log_time = max(last_log_time, record.log_time)
                    count += 1
        except (EndOfFile, struct.error):   # the end: after the last record, or inside it
            pass
        else:
            raise AssertionError('a footer after SIGKILL: the file was closed after all')
    assert count > 2000
    assert killed_at_ns - last_log_time < 0.5e9 + 0.3e9


def test_record_off_and_unwritable_directory(tmp_path, probe):
    fleet = Process('fleet', '-p', 'record:=false', '-p', f'record_directory:={tmp_path}/b',
                    log_dir=tmp_path)
    probe.listen(WrenchStamped, 'body_wrench')
    probe.wait_for('body_wrench', 3, timeout=30)
    assert fleet.stop(signal.SIGINT) == 0
    assert not (tmp_path / 'b').exists()
    blocker = tmp_path / 'file'
    blocker.write_text('not a directory')
    import subprocess
    from installed import executable
    result = subprocess.run([str(executable('fleet')), '--ros-args', '-p',
                             f'record_directory:={blocker}/bags'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'cannot record to' in result.stderr and 'Traceback' not in result.stderr


def test_record_directory_naming_a_regular_file_says_so(tmp_path):
    import subprocess
    from installed import executable
    blocker = tmp_path / 'file'
    blocker.write_text('not a directory')
    result = subprocess.run([str(executable('fleet')), '--ros-args', '-p',
                             f'record_directory:={blocker}'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'record_directory' in result.stderr and 'is a file, not a directory' in result.stderr
    assert 'File exists' not in result.stderr and 'Traceback' not in result.stderr


def test_a_flush_puts_the_open_chunk_on_disk(tmp_path):
    # What the recorder's flush timer relies on: flushed messages are readable before close.
    from thruster_sim.bag.writing import BagWriter
    typestore = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(tmp_path / 'bag')
    writer.open()
    connection = writer.add_connection('/x', 'std_msgs/msg/Float64', typestore=typestore)
    flush = writer.flush
    for k in range(10):
        writer.write(connection, k, typestore.serialize_cdr(
            typestore.types['std_msgs/msg/Float64'](data=float(k)), 'std_msgs/msg/Float64'))
    mcap_file = tmp_path / 'bag' / 'bag_0.mcap'

    def messages_on_disk():
        with mcap_file.open('rb') as stream_:
            count = 0
            try:
                for record in StreamReader(stream_, skip_magic=False).records:
                    count += type(record).__name__ == 'Message'
            except Exception:   # noqa: BLE001 - the unwritten tail of an open file
                pass
        return count
    assert messages_on_disk() == 0          # 10 small messages: still in the open chunk
    flush()
    assert messages_on_disk() == 10
    flush()                                 # nothing new: no empty chunk, no error
    writer.close()
    with Reader(tmp_path / 'bag') as reader:
        assert reader.message_count == 10


def test_the_bag_is_flushed_while_the_sim_clock_is_paused(tmp_path, probe):
    # With use_sim_time, a simulator's paused /clock stops the node clock: the flush must run
    # on wall time, or a SIGKILL then loses everything since the last full 1 MiB chunk.
    from rosgraph_msgs.msg import Clock
    bags = tmp_path / 'bags'
    fleet = Process('fleet', '-p', f'record_directory:={bags}', '-p', 'use_sim_time:=true',
                    '-p', 'record_flush_interval_s:=0.2', log_dir=tmp_path)
    probe.listen(WrenchStamped, 'body_wrench')

    def clock(seconds):
        message = Clock()
        message.clock.sec, message.clock.nanosec = int(seconds), int(seconds % 1 * 1e9)
        probe.publish(Clock, '/clock', message)
    try:
        # The clock runs first, so that the recorder finds and subscribes to /clock ...
        start = time.monotonic()
        paused_at = 1000
        while not probe.messages('body_wrench') or not _paused_clocks(bags, -1):
            assert time.monotonic() - start < 60, fleet.output()
            clock(100 + (time.monotonic() - start))
            time.sleep(0.01)
        # ... then stops at paused_at: a paused simulator keeps publishing the same time.
        for _ in range(100):
            clock(paused_at)
            time.sleep(0.01)
        deadline = time.monotonic() + 10
        while _paused_clocks(bags, paused_at) < 100:
            assert time.monotonic() < deadline, (
                f'{_paused_clocks(bags, paused_at)} of 100 paused /clock messages on disk')
            time.sleep(0.05)
    finally:
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()


def _paused_clocks(bags, sec: int) -> int:
    """The /clock messages at ``sec`` (any, for -1) in the closed chunks on disk of the bag."""
    if not bags.exists() or not any(bags.iterdir()):
        return 0
    typestore = get_typestore(Stores.ROS2_JAZZY)
    (mcap_file,) = only_bag(bags).glob('*.mcap')
    channels, count = {}, 0
    with mcap_file.open('rb') as stream_:
        try:
            for record in StreamReader(stream_, skip_magic=False).records:
                kind = type(record).__name__
                if kind == 'Channel':
                    channels[record.id] = record.topic
                elif kind == 'Message' and channels.get(record.channel_id) == '/clock':
                    message = typestore.deserialize_cdr(record.data, 'rosgraph_msgs/msg/Clock')
                    count += sec < 0 or message.clock.sec == sec
        except Exception:   # noqa: BLE001 - the unwritten tail of an open file
            pass
    return count


def test_record_topics_and_zstd_in_the_fleet(tmp_path, probe):
    fleet, bags = start_recording_fleet(
        tmp_path, probe, '-p', 'record_compression:=zstd',
        '-p', 'record_topics:=["/body_wrench", "/thrusters/hfl/*"]')
    topic = 'thrusters/hfl/cmd_thrust'
    probe.listen(Float64MultiArray, 'thrusters/hfl/hydraulics')
    probe.publish(Float64, topic, Float64(data=0.0))
    probe.wait_for_matched(topic, 1)        # the thruster node (it records what it takes)
    for k in range(100):
        probe.publish(Float64, topic, Float64(data=10.0 * k))
        time.sleep(0.01)                    # a 100 Hz controller
    # The last command handled by the fleet, and a tenth of a second of physics after it.
    sent = now_s()
    probe.wait_for_stamp('thrusters/hfl/hydraulics', sent + 0.1, timeout=30)
    assert fleet.stop(signal.SIGINT) == 0, fleet.output()
    bag = only_bag(bags)
    # What the patterns select, by hand: body_wrench and hfl's topics, nothing else.
    expected = {'/body_wrench', '/thrusters/hfl/cmd_thrust', '/thrusters/hfl/thrust_wrench',
                '/thrusters/hfl/joint_state', '/thrusters/hfl/hydraulics'}
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=typestore) as reader:
        assert {c.topic for c in reader.connections} == expected
        commands = [reader.deserialize(raw, c.msgtype).data for c, _, raw in
                    reader.messages([c for c in reader.connections
                                     if c.topic == '/thrusters/hfl/cmd_thrust'])]
        rosbags_count = reader.message_count
    assert commands[-100:] == [10.0 * k for k in range(100)]
    with (bag / f'{bag.name}_0.mcap').open('rb') as stream_:
        reader = make_reader(stream_)
        summary = reader.get_summary()
        assert {i.compression for i in summary.chunk_indexes} == {'zstd'}
        decoded = [(channel.topic, message.log_time)
                   for _, channel, message in reader.iter_messages()]
    assert len(decoded) == rosbags_count == sum(summary.statistics.channel_message_counts.values())
    assert {topic for topic, _ in decoded} == expected


@pytest.fixture
def small_filesystem(tmp_path):
    """mount(size_mib) -> a directory on a tmpfs of that size, unmounted afterwards."""
    import subprocess
    mounted = []

    def mount(size_mib: int):
        point = tmp_path / f'fs{size_mib}'
        point.mkdir()
        result = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size_mib}m', 'tmpfs',
                                 str(point)], capture_output=True, text=True)
        if result.returncode != 0:
            pytest.skip(f'needs a small filesystem and cannot mount a tmpfs here: '
                        f'{result.stderr.strip()}')
        mounted.append(point)
        return point
    yield mount
    for point in mounted:
        subprocess.run(['umount', '-l', str(point)], capture_output=True)


def test_too_little_free_space_stops_the_fleet_at_start(tmp_path, small_filesystem):
    import os
    import subprocess
    from installed import executable
    directory = small_filesystem(16)
    stat = os.statvfs(directory)
    free_mib = stat.f_bavail * stat.f_frsize / 2 ** 20
    assert free_mib < 64                # docs/BAGS.md's limit, against the filesystem's own count
    result = subprocess.run([str(executable('fleet')), '--ros-args', '-p',
                             f'record_directory:={directory}/bags'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert f'only {free_mib:.0f} MiB free' in result.stderr and '64 MiB' in result.stderr
    assert 'Traceback' not in result.stderr
    assert not any(directory.iterdir())


def test_a_write_error_stops_the_recording_and_turns_the_fleet_status_to_error(
        tmp_path, probe, small_filesystem):
    directory = small_filesystem(72)
    probe.listen(DiagnosticArray, '/diagnostics')
    fleet, bags = start_recording_fleet(tmp_path, probe, '-p',
                                        f'record_directory:={directory}/bags',
                                        '-p', 'record_flush_interval_s:=0.2')
    try:
        _fill_the_disk_under_the_fleet(directory, probe, fleet)
    finally:
        assert fleet.stop(signal.SIGINT) == 0, fleet.output()


def _fill_the_disk_under_the_fleet(directory, probe, fleet) -> None:
    def fleet_status(since_s, level):
        return [s for a in probe.stamped('/diagnostics', since_s) for s in a.status
                if s.name == 'thruster_sim: fleet' and s.level == level]
    wait_until(lambda: fleet_status(-math.inf, DiagnosticStatus.OK), 30, fleet.output)
    # Fill the filesystem: the recorder's next chunk cannot be written.
    with (directory / 'filler').open('wb') as filler:
        try:
            while True:
                filler.write(bytes(1 << 20))
                filler.flush()
        except OSError:
            pass
    filled = now_s()
    errors = wait_until(lambda: fleet_status(filled, DiagnosticStatus.ERROR), 30, fleet.output)
    error = errors[-1]
    assert 'recording stopped' in error.message and 'No space left' in error.message
    # The fleet itself goes on: half a second of body wrenches stamped after the error.
    probe.wait_for_stamp('body_wrench', now_s() + 0.5, timeout=30)
