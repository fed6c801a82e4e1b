"""Shared fixtures: DDS isolation, a private rclpy Context per test, spinning with a deadline."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

# Keep DDS on this machine; the Makefile gives each run its own ROS_DOMAIN_ID.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 200 + 20))

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config'
SCENES = CONFIG / 'scenes'
TEST_SCENES = Path(__file__).resolve().parent / 'scenes'


class RosHarness:
    """A private Context, an executor, and the nodes made in it (all destroyed in teardown)."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context

        from uv_common.ros import make_executor
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.executor = make_executor(self.context)
        self.nodes: list = []

    def add(self, node):
        """Track and spin a node."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str):
        """A plain helper node in the private context."""
        import rclpy
        return self.add(rclpy.create_node(name, context=self.context))

    def spin_until(self, condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
        """Spin until ``condition()`` holds or the wall-clock deadline passes; True if it held."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return condition()

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        from uv_common.ros import destroy_actions
        for n in self.nodes:
            destroy_actions(n)
            n.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    """A private rclpy Context with an executor; everything is destroyed afterwards."""
    h = RosHarness()
    try:
        yield h
    finally:
        h.close()


class StderrLog:
    """What the nodes logged (rclpy's logging writes to stderr), read through pytest's ``capfd``."""

    def __init__(self, capfd) -> None:
        self.capfd = capfd
        self.text = ''

    def read(self) -> str:
        """Everything logged so far in this test."""
        self.text += self.capfd.readouterr().err
        return self.text

    def has(self, *parts: str) -> bool:
        """True when one logged line holds every one of ``parts``."""
        return any(all(p in line for p in parts) for line in self.read().splitlines())

    def count(self, part: str) -> int:
        """How many logged lines hold ``part``."""
        return sum(part in line for line in self.read().splitlines())


@pytest.fixture
def log(capfd) -> StderrLog:
    """The test's stderr, where the nodes' log lines go."""
    return StderrLog(capfd)
