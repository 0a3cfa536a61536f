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

"""What the benchmarks report about the machine they ran on; the CPU dispatch they hold."""

import os
from pathlib import Path
import platform

# numpy's and OpenBLAS's CPU dispatch held at their x86-64-v3 (AVX2) kernels for the tests and
# the developer tools: solves near a fold or a stall follow the last digits of the arithmetic,
# which AVX-512 kernels round otherwise, so the tests' cases and the bench's counts are then the
# same on every x86-64 machine with AVX2 (docs/solver.md, "The last digits choose the path").
HELD_DISPATCH = {'NPY_DISABLE_CPU_FEATURES': 'X86_V4 AVX512_ICL AVX512_SPR',
                 'OPENBLAS_CORETYPE': 'Haswell'}


def hold_cpu_dispatch():
    """Set HELD_DISPATCH where the environment does not (x86-64 only); before numpy loads."""
    if platform.machine() == 'x86_64':
        for name, value in HELD_DISPATCH.items():
            os.environ.setdefault(name, value)


class StealMeter:
    """
    Share of CPU time the hypervisor took from this VM ("steal" in /proc/stat) since start.

    The same code has run up to 2.5x slower on this VM from one hour to the next; steal is one
    cause a reader can check (it was 0 % in runs that were slow too), so every section of the
    report says how much was stolen while it ran, beside the reference evaluation cost.
    """

    def __init__(self):
        self.start = self._read()

    @staticmethod
    def _read():
        try:
            fields = Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]
            ticks = [int(v) for v in fields[:8]]        # user .. steal (guest is in user)
            return ticks[7], sum(ticks)
        except (OSError, ValueError, IndexError):
            return None

    def share(self):
        """Stolen share of all CPU time since start [%], or None where /proc/stat is missing."""
        end = self._read()
        if self.start is None or end is None or end[1] <= self.start[1]:
            return None
        return 100.0 * (end[0] - self.start[0]) / (end[1] - self.start[1])

    def line(self):
        share = self.share()
        return 'CPU time stolen by the hypervisor while this section ran: ' + (
            'not available.' if share is None else f'{share:.0f} %.')


def cpu_model():
    """Return the CPU model name of this machine."""
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'
