# Copyright 2026 The tdirb_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
``tdirb play``: publish a bag's topics over DDS with the recorded timing (no ``ros2 bag``).

Messages are published as the recorded serialized bytes; header stamps are not rewritten
(the monitor pairs by header stamp, as ``ros2 bag play`` leaves them too).
"""

from __future__ import annotations

import importlib
from pathlib import Path
import time
from typing import Optional, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader

# Time the publisher stays up after the last message (best-effort subscribers send no acks).
LINGER_S = 0.5
# Time given to the subscribers once every publisher sees one: a subscriber sees the
# publisher later than the publisher sees it, and what is sent in between reaches it only while
# it is among the last 10 (a busy machine lost the first of 20 messages at 200 per second).
SETTLE_S = 0.5
RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)


def message_class(msgtype: str):
    """Return the rclpy class of 'pkg/msg/Type'."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def play(bag: Path, topics: Sequence[str], rate: float = 1.0, loop: bool = False,
         wait_for_subscribers: float = 2.0, args: Optional[Sequence[str]] = None,
         log=print) -> int:
    """Publish ``topics`` of ``bag`` at ``rate`` x recorded speed; return messages published."""
    if not rate > 0:
        raise ValueError(f'--rate must be > 0, not {rate}')
    try:
        reader = Reader(Path(bag))
        reader.open()
    except Exception as err:      # rosbags' ReaderError, and raw errors of damaged files
        raise ValueError(f'{bag}: cannot open bag: {type(err).__name__}: {err}') from err
    try:
        return _play(reader, bag, topics, rate, loop, wait_for_subscribers, args, log)
    finally:
        reader.close()


def _play(reader, bag, topics, rate, loop, wait_for_subscribers, args, log) -> int:
    """Publish the bag open in ``reader`` (see :func:`play`)."""
    conns = [c for c in reader.connections if c.topic in topics]
    missing = sorted(set(topics) - {c.topic for c in conns})
    if missing:
        raise ValueError(f'{bag}: no topic {", ".join(missing)}')
    rclpy.init(args=args)
    node = Node('tdirb_play')
    published = 0
    try:
        pubs = {c.id: node.create_publisher(message_class(c.msgtype), c.topic, RELIABLE_10)
                for c in conns}
        deadline = time.monotonic() + wait_for_subscribers
        while time.monotonic() < deadline and any(
                p.get_subscription_count() == 0 for p in pubs.values()):
            time.sleep(0.05)
        if all(p.get_subscription_count() > 0 for p in pubs.values()):
            time.sleep(SETTLE_S)
        while True:
            start_wall = time.monotonic()
            first = None
            for conn, t, raw in reader.messages(connections=conns):
                first = t if first is None else first
                due = start_wall + (t - first) * 1e-9 / rate
                pause = due - time.monotonic()
                if pause > 0:
                    time.sleep(pause)
                pubs[conn.id].publish(bytes(raw))
                published += 1
            if not loop:
                break
        # Let the last messages reach the subscribers before the participant goes away.
        time.sleep(LINGER_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    log(f'tdirb play: {published} messages published from {bag}')
    return published
