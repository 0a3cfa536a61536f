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
The replay's two output message kinds in CDR bytes, without building message objects.

A generic serializer walks a message object field by field; the replay writes about six
messages per wrench of only two fixed types, so it encodes them directly:
``std_msgs/Float64MultiArray`` of a fixed layout is a constant prefix and the data, and
``diagnostic_msgs/DiagnosticArray`` is strings and counts. Both are checked byte for byte
against the rosbags serializer (test_cdr).

CDR little endian (what rosbag2 records): a 4-byte encapsulation header, then every value
aligned to its own size counted from the end of that header; a string is its uint32 length
including the NUL, the UTF-8 bytes and the NUL; a sequence its uint32 count, then the items.
"""

from __future__ import annotations

import functools
import math
import struct
from typing import List, Sequence, Tuple

import numpy as np

from .health import Status
from .outputs import Layout

HEADER = b'\x00\x01\x00\x00'            # CDR_LE encapsulation, options 0
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_NULS = [b'\x00' * k for k in range(4)]     # padding before a uint32


class _Buffer:
    """CDR bytes being appended: offsets count from the end of the encapsulation header."""

    __slots__ = ('parts', 'size')

    def __init__(self):
        self.parts: List[bytes] = [HEADER]
        self.size = 0

    def raw(self, data: bytes) -> None:
        """Append bytes that need no alignment (a byte, or what is aligned already)."""
        self.parts.append(data)
        self.size += len(data)

    def count(self, n: int, text: bytes = b'') -> None:
        """Append a uint32 aligned to 4, then ``text``."""
        pad = -self.size % 4
        self.parts.append(_NULS[pad] + _U32.pack(n) + text)
        self.size += pad + 4 + len(text)

    def string(self, text: str) -> None:
        data = text.encode() + b'\x00'
        self.count(len(data), data)

    def joined(self) -> bytes:
        return b''.join(self.parts)


class ArrayEncoder:
    """``std_msgs/Float64MultiArray`` of one layout: a constant prefix + the data."""

    def __init__(self, layout: Layout):
        length = math.prod(size for _, size, _ in layout)
        buf = _Buffer()
        buf.count(len(layout))                          # layout.dim
        for label, size, stride in layout:
            buf.string(label)
            buf.count(size)
            buf.count(stride)
        buf.count(0)                                    # layout.data_offset
        buf.count(length)                               # data: count, then float64 aligned 8
        buf.raw(b'\x00' * (-buf.size % 8))
        self.prefix = buf.joined()
        self.length = length

    def encode(self, values: np.ndarray) -> bytes:
        """Return the message bytes of ``values`` (flattened row-major, ``length`` of them)."""
        flat = np.ascontiguousarray(values, dtype='<f8').reshape(-1)
        if flat.size != self.length:
            raise ValueError(f'{flat.size} values for a layout of {self.length}')
        return self.prefix + flat.tobytes()


@functools.lru_cache(maxsize=64)
def _encoder(layout: Tuple[Tuple[str, int, int], ...]) -> ArrayEncoder:
    return ArrayEncoder(list(layout))


def array_cdr(values: np.ndarray, layout: Layout) -> bytes:
    """Return the bytes of a Float64MultiArray (one encoder per layout, kept)."""
    return _encoder(tuple(layout)).encode(values)


def diagnostics_cdr(statuses: Sequence[Status], stamp_ns: int, frame_id: str) -> bytes:
    """Return the bytes of a ``diagnostic_msgs/DiagnosticArray`` of ``statuses``."""
    buf = _Buffer()
    buf.raw(_TIME.pack(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000))   # header.stamp
    buf.string(frame_id)
    buf.count(len(statuses))
    for s in statuses:
        buf.raw(bytes((s.level,)))                      # level: one byte, no alignment
        buf.string(s.name)
        buf.string(s.message)
        buf.string(s.hardware_id)
        buf.count(len(s.values))
        for key, value in s.values:
            buf.string(key)
            buf.string(value)
    return buf.joined()
