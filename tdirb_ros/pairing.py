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

"""Pairing of wrenches with misalignment samples by header stamp (node and replay alike)."""

from __future__ import annotations

import bisect
from collections import deque
from typing import Deque, Optional, Tuple

from .messages import MisalignmentSample, WrenchSample


# A stamp this far [ns] behind the newest one is a restart of the time base (a bag played with
# --loop, a restarted publisher, a simulation reset), not a late message.
BACKWARDS_NS = 1_000_000_000


class Pairer:
    """
    Pair each wrench with the misalignment sample nearest in header stamp (not arrival order).

    The candidates are the samples stamped no later than ``stamp + sync_tolerance``. A wrench
    is decided as soon as a sample stamped at or after it has arrived, or once it has waited
    ``sync_tolerance`` of clock time for one (then the newest earlier sample is the nearest),
    or at :meth:`ready` with ``flush``; with no misalignment received at all (once one wrench
    has waited ``max_pairing_wait`` in vain) or with ``tilt_source=wrench`` at once. So
    pairing adds no latency when the tilt sensor leads the wrench, at most ``sync_tolerance``
    when it trails, and a slower tilt sensor (5 Hz beside 20 Hz wrenches) gives every wrench
    the newest sample; the monitor uses it while it is fresh (``misalignment_timeout``).
    A stamp that jumps back by more than a second restarts the pairing (``restarts`` counts).
    Memory is bounded: ``max_pending`` wrenches (older ones are dropped and counted) and the
    misalignment samples of the last few seconds.
    """

    def __init__(self, settings, max_pending: int = 64, max_samples: int = 4096):
        self.settings = settings
        self.samples: Deque[MisalignmentSample] = deque(maxlen=max_samples)
        self.pending: Deque[Tuple[WrenchSample, float]] = deque()
        self.max_pending = max_pending
        self.dropped = 0
        self.absent = False          # set once a wrench waited in vain for any misalignment
        self.restarts = 0            # backwards jumps of the wrench stamps
        self._newest_wrench = None

    def add_misalignment(self, sample: MisalignmentSample) -> None:
        """Store a misalignment sample (kept in stamp order)."""
        self.absent = False
        if self.samples and sample.stamp_ns < self.samples[-1].stamp_ns - BACKWARDS_NS:
            self.samples.clear()            # the tilt sensor's time base restarted
        if self.samples and sample.stamp_ns < self.samples[-1].stamp_ns:
            ordered = sorted([*self.samples, sample], key=lambda s: s.stamp_ns)
            self.samples = deque(ordered, maxlen=self.samples.maxlen)
        else:
            self.samples.append(sample)

    def add_wrench(self, wrench: WrenchSample, now: float) -> int:
        """
        Queue a wrench; ``now`` is the clock (s) used for ``max_pairing_wait``.

        Returns how many queued wrenches were dropped to keep the queue bounded.
        """
        if self._newest_wrench is not None \
                and wrench.stamp_ns < self._newest_wrench - BACKWARDS_NS:
            self.restarts += 1
            self.samples = deque((s for s in self.samples if s.stamp_ns <= wrench.stamp_ns
                                  + BACKWARDS_NS), maxlen=self.samples.maxlen)
            self._newest_wrench = wrench.stamp_ns
        self._newest_wrench = max(wrench.stamp_ns, self._newest_wrench or wrench.stamp_ns)
        self.pending.append((wrench, now))
        dropped = 0
        while len(self.pending) > self.max_pending:
            self.pending.popleft()
            dropped += 1
        self.dropped += dropped
        return dropped

    def ready(self, now: float, flush: bool = False):
        """Yield (wrench, misalignment or None) for every wrench that can be decided now."""
        tol_ns = int(self.settings.sync_tolerance * 1e9)
        while self.pending:
            wrench, arrived = self.pending[0]
            nearest = self.nearest(wrench.stamp_ns, latest=wrench.stamp_ns + tol_ns)
            waited = now - arrived >= self.settings.max_pairing_wait
            settled = (self.settings.tilt_source == 'wrench' or waited or flush
                       or (nearest is None and self.absent)
                       or (nearest is not None
                           and (now - arrived >= self.settings.sync_tolerance
                                or self.samples[-1].stamp_ns >= wrench.stamp_ns)))
            if not settled:
                return
            if nearest is None and waited:
                self.absent = True       # no tilt sensor: later wrenches need not wait
            self.pending.popleft()
            yield wrench, nearest
            self._forget_before(wrench.stamp_ns - 2 * max(tol_ns, int(
                self.settings.misalignment_timeout * 1e9)))

    def nearest(self, stamp_ns: int, latest: Optional[int] = None) -> Optional[MisalignmentSample]:
        """Return the sample nearest in stamp to ``stamp_ns``, none stamped after ``latest``."""
        return nearest_sample(self.samples, stamp_ns, latest)

    def _forget_before(self, stamp_ns: int) -> None:
        # Keep at least one sample so that staleness can still be reported.
        while len(self.samples) > 1 and self.samples[1].stamp_ns < stamp_ns:
            self.samples.popleft()


def _stamp(sample) -> int:
    return sample.stamp_ns


def nearest_sample(samples, stamp_ns: int, latest: Optional[int] = None):
    """Return the sample of ``samples`` (in stamp order) nearest to ``stamp_ns``, or None."""
    if not samples:
        return None
    # In stamp order only the two around stamp_ns can be nearest (the earlier wins a tie).
    i = bisect.bisect_left(samples, stamp_ns, key=_stamp)
    around = [samples[j] for j in (i - 1, i) if 0 <= j < len(samples)
              and (latest is None or samples[j].stamp_ns <= latest)]
    return min(around, key=lambda s: abs(s.stamp_ns - stamp_ns)) if around else None


class SampleStore:
    """The recent samples of one input stream in stamp order (e.g. the shaft speed)."""

    def __init__(self, max_samples: int = 4096):
        self.samples: Deque = deque(maxlen=max_samples)

    def add(self, sample) -> None:
        """Store a sample; a stamp far behind the newest restarts the store (new time base)."""
        if self.samples and sample.stamp_ns < self.samples[-1].stamp_ns - BACKWARDS_NS:
            self.samples.clear()
        if self.samples and sample.stamp_ns < self.samples[-1].stamp_ns:
            self.samples = deque(sorted([*self.samples, sample], key=_stamp),
                                 maxlen=self.samples.maxlen)
        else:
            self.samples.append(sample)

    def nearest(self, stamp_ns: int):
        """Return the sample nearest in stamp to ``stamp_ns`` (None if there is none)."""
        return nearest_sample(self.samples, stamp_ns)
