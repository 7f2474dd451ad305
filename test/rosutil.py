"""Real rclpy over loopback DDS for the tests: executables in subprocesses, a probe node here."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections import defaultdict
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from installed import executable


class Process:
    """An installed executable of the package running as its own process."""

    def __init__(self, name: str, *ros_args: str, log_dir: Path) -> None:
        args = [str(executable(name))]
        if ros_args:
            args += ['--ros-args', *ros_args]
        self.log = log_dir / f'{name}-{time.monotonic_ns()}.log'
        self._stream = self.log.open('w')
        self.popen = subprocess.Popen(args, stdout=self._stream, stderr=subprocess.STDOUT,
                                      env=os.environ.copy())

    def stop(self, sig=signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` and return the exit status."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise AssertionError(f'{self.log.name} did not stop on {sig!r}: {self.output()}')
        finally:
            self._stream.close()

    def output(self) -> str:
        """Everything the process printed so far."""
        if not self._stream.closed:
            self._stream.flush()
        return self.log.read_text()


class Probe(Node):
    """Subscribes to topics, records (receive time, message), publishes commands."""

    def __init__(self, name: str = 'test_probe') -> None:
        super().__init__(name)
        self.received = defaultdict(list)
        self._command_publishers = {}
        self._lock = threading.Lock()
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._running = True
        self._thread.start()

    def _spin(self) -> None:
        while self._running and rclpy.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def listen(self, message_type, topic: str) -> None:
        """Start recording ``topic``."""
        def record(message, topic=topic):
            with self._lock:
                self.received[topic].append((time.monotonic(), message))
        self.create_subscription(message_type, topic, record, QoSProfile(depth=100))

    def messages(self, topic: str, since: float = 0.0) -> list:
        """Messages of ``topic`` received after monotonic time ``since``."""
        with self._lock:
            return [m for t, m in self.received[topic] if t >= since]

    def publish(self, message_type, topic: str, message) -> None:
        """Publish on ``topic`` (the publisher is created on first use)."""
        if topic not in self._command_publishers:
            self._command_publishers[topic] = self.create_publisher(message_type, topic, 10)
        self._command_publishers[topic].publish(message)

    def wait_for(self, topic: str, count: int = 1, timeout: float = 20.0, since: float = 0.0):
        """Wait until ``count`` messages of ``topic`` arrived after ``since``; return them."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            messages = self.messages(topic, since)
            if len(messages) >= count:
                return messages
            time.sleep(0.02)
        raise AssertionError(f'{topic}: {len(self.messages(topic, since))} of {count} messages '
                             f'in {timeout} s')

    def wait_for_subscribers(self, topic: str, count: int = 1, timeout: float = 20.0) -> None:
        """Wait until ``topic`` has ``count`` subscribers (discovery done)."""
        deadline = time.monotonic() + timeout
        while self.count_subscribers(topic) < count:
            if time.monotonic() > deadline:
                raise AssertionError(f'{topic}: no subscriber after {timeout} s')
            time.sleep(0.05)

    def wait_for_matched(self, topic: str, count: int = 1, timeout: float = 20.0) -> None:
        """Wait until the probe's publisher on ``topic`` has matched ``count`` subscriptions."""
        publisher = self._command_publishers[topic]
        deadline = time.monotonic() + timeout
        while publisher.get_subscription_count() < count:
            if time.monotonic() > deadline:
                raise AssertionError(f'{topic}: {publisher.get_subscription_count()} of {count} '
                                     f'subscriptions matched after {timeout} s')
            time.sleep(0.05)

    def close(self) -> None:
        """Stop spinning and destroy the node."""
        self._running = False
        self._thread.join(2.0)
        self._executor.shutdown()
        self.destroy_node()


def stream(probe: Probe, message_type, commands: dict, duration_s: float,
           rate_hz: float = 100.0) -> int:
    """Publish each topic's message at ``rate_hz`` for ``duration_s`` (a controller).

    Returns how many messages went out on each topic.
    """
    period = 1.0 / rate_hz
    end = time.monotonic() + duration_s
    next_time = time.monotonic()
    sent = 0
    while time.monotonic() < end:
        for topic, message in commands.items():
            probe.publish(message_type, topic, message)
        sent += 1
        next_time += period
        time.sleep(max(0.0, next_time - time.monotonic()))
    return sent
