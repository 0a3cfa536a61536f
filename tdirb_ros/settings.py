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
Every parameter of the monitor, declared once: name, type, unit, range, default, meaning.

:data:`PARAMETERS` is the one source. The node declares its ROS parameters (with descriptors)
from it, ``tdirb replay`` its options, :class:`MonitorSettings` its fields and checks, and a
test holds ``config/tdirb_params.yaml`` to it. No ROS imports here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Tuple

from .core.checks import number_problem

TILT_SOURCES = ('auto', 'misalignment', 'wrench')


@dataclass(frozen=True)
class Parameter:
    """
    One monitor parameter.

    ``scope`` says who reads it: ``monitor`` (pairing, tilt policy, thresholds, solver bounds:
    the node and the replay alike, :class:`MonitorSettings`) or ``node`` (the live node only).
    ``read_only`` parameters are read once at start.
    """

    name: str
    kind: type
    default: Any
    description: str
    unit: str = ''
    bounds: Optional[Tuple[float, float]] = None
    choices: Optional[Tuple[str, ...]] = None
    scope: str = 'monitor'
    read_only: bool = False

    def problem(self, value: Any) -> Optional[str]:
        """Return why ``value`` is not acceptable for this parameter, or None."""
        if self.choices is not None:
            if value not in self.choices:
                return f'{self.name} = {value!r} is not one of {", ".join(self.choices)}'
            return None
        if self.kind is float or self.kind is int:
            if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)            # an int where a double is meant is no error
            if not isinstance(value, self.kind) or isinstance(value, bool):
                return f'{self.name} must be {self.kind.__name__}, not {value!r}'
            lo, hi = self.bounds
            return number_problem(self.name, value, self.unit, lo, hi)
        if not isinstance(value, self.kind):
            return f'{self.name} must be {self.kind.__name__}, not {value!r}'
        return None

    def describe(self) -> str:
        """One line for ``--help`` and the parameter descriptor."""
        unit = f' [{self.unit}]' if self.unit else ''
        return f'{self.description}{unit}'


PARAMETERS: Tuple[Parameter, ...] = (
    Parameter('bearing_config', str, '', "bearing YAML (SI keys); '' = the shipped paper preset",
              scope='node', read_only=True),
    Parameter('model_overrides', list, [''], "bearing keys overridden as 'KEY=VALUE' (SI)",
              scope='node', read_only=True),
    Parameter('tilt_source', str, 'auto',
              'auto: a fresh misalignment (within misalignment_timeout) prescribes the tilts, '
              'else tilts free; misalignment: always (ERROR without one); wrench: never',
              choices=TILT_SOURCES),
    # Half a 20 Hz sample period: a sensor pair sampled together is always matched.
    Parameter('sync_tolerance', float, 0.025, 'how long, and how far ahead in stamp, a wrench '
              'waits for a misalignment sample stamped after it', 's', (0.0, 10.0)),
    Parameter('misalignment_timeout', float, 0.5, 'a misalignment older than this (stamp to '
              'stamp) is stale: tilts free, WARN', 's', (0.0, 3600.0)),
    Parameter('max_pairing_wait', float, 0.1, 'longest a wrench waits for a later '
              'misalignment sample', 's', (0.0, 10.0)),
    Parameter('input_timeout', float, 2.0, 'no wrench for this long: diagnostics go STALE',
              's', (0.1, 3600.0), scope='node'),
    # Our choice (no standard fixes it): a non-contact arc above half the bearing means the
    # load zone has collapsed to one side (case (a) at 350 kN shows 153 / 207 deg).
    Parameter('non_contact_warn_deg', float, 225.0, 'WARN above this non-contact arc per row',
              'deg', (0.0, 360.0)),
    # Our choice, not from a standard: ~35 % above the 1.1 GPa peak of the paper's case (a),
    # in the range commonly used as a fatigue design limit for roller bearings.
    Parameter('pressure_warn_pa', float, 1.5e9, 'WARN above this max contact pressure (our '
              "choice; set the supplier's limit)", 'Pa', (0.0, 1e11)),
    # ISO 76: the static load rating of roller bearings corresponds to 4000 MPa at the centre
    # of the most heavily loaded contact.
    Parameter('pressure_error_pa', float, 4.0e9, 'ERROR above this max contact pressure (ISO '
              '76 static limit for roller bearings)', 'Pa', (0.0, 1e11)),
    # A 50 Hz stream leaves 20 ms per message; 50 ms bounds a slow solve without failing the
    # usual ones (a cold solve takes 5-15 ms here).
    Parameter('max_solve_time', float, 0.05, 'time budget of one solve', 's', (0.001, 60.0)),
    # Optional: the wall clock ends a hard solve wherever the machine is; a work bound ends it
    # at the same state on every machine (a replay's results then do not depend on its load).
    Parameter('max_solve_evaluations', float, 0.0, 'work budget of one solve in whole-bearing '
              'evaluations (0 = none)', '', (0.0, 1e9)),
    Parameter('max_iterations', int, 60, 'outer Newton iterations of each solver attempt',
              '', (1, 1000)),
    # One slow solve at 50 Hz leaves a backlog of a few wrenches; 32 catches up after 0.6 s.
    Parameter('max_backlog', int, 32, 'wrenches solved in order when the node falls behind; '
              'older ones are dropped (1 = solve only the newest)', '', (1, 1000),
              scope='node'),
    # A level that flaps with noise says little: leaving WARN or ERROR waits this long (stamp
    # time) of the lower level; 2 s is 40 wrenches at 20 Hz.
    Parameter('level_hold_s', float, 2.0, 'a status leaves WARN or ERROR only after the lower '
              'level held this long (0 = at once)', 's', (0.0, 3600.0)),
    # The ROS convention for /diagnostics is about 1 Hz; per-wrench values go to the scalars.
    Parameter('diagnostics_period', float, 1.0, '/diagnostics at most this often: the worst '
              'statuses of the window with its extremes and counts (0 = every wrench)', 's',
              (0.0, 3600.0), scope='node'),
    # Life and damage (docs/life.md).
    Parameter('speed_source', str, 'parameter', 'parameter: shaft_speed_rpm; topic: '
              'shaft/speed (TwistStamped, twist.angular.z in rad/s) paired by stamp',
              choices=('parameter', 'topic')),
    # The paper's rated speed of the 5 MW floating direct-drive turbine.
    Parameter('shaft_speed_rpm', float, 12.1, 'shaft speed when speed_source is parameter',
              'rpm', (0.0, 100.0)),
    Parameter('speed_timeout', float, 5.0, 'a speed sample older than this is stale: the state '
              'counts no damage and the life status WARNs', 's', (0.0, 3600.0)),
    # Placeholder, owner to confirm: no verified static-safety source for main bearings.
    Parameter('s0_warn', float, 2.0, 'WARN below this static safety S0', '', (0.0, 1e3)),
    Parameter('damage_warn', float, 0.5, 'WARN above this cumulative damage (fraction of L10)',
              '', (0.0, 1e3)),
    # 60 s: a minute without valid states is not monitored; 10-min SCADA replays need >= 600.
    Parameter('max_gap_s', float, 60.0, 'longer gaps between valid states count as unmonitored',
              's', (0.0, 1e7)),
    Parameter('gap_policy', str, 'skip', 'skip: a gap is unmonitored; hold: it is integrated '
              'with the last valid damage rate and counted as held', choices=('skip', 'hold')),
    Parameter('min_speed', float, 0.01, 'below this |speed| no revolutions count', 'rad/s',
              (0.0, 100.0)),
    Parameter('life_publish_period', float, 60.0, 'the life status, life/summary and the '
              'damage state file at most this often (and at shutdown)', 's', (0.1, 1e6),
              scope='node'),
    Parameter('damage_state_file', str, '', 'JSON damage state, read at start and written '
              "atomically at each life publish and at shutdown ('' = none)", scope='node',
              read_only=True),
    Parameter('initial_damage', float, 0.0, 'damage at start without a state file (fraction '
              'of L10)', '', (0.0, 1e3), scope='node', read_only=True),
    Parameter('initial_revolutions', float, 0.0, 'revolutions at start without a state file',
              '', (0.0, 1e15), scope='node', read_only=True),
    Parameter('reset_damage', bool, False, 'start from initial_damage even when the state file '
              'is of another bearing or unreadable (the old file is kept aside)', scope='node',
              read_only=True),
    Parameter('frame_id', str, '', "expected header.frame_id of the inputs ('' = any)"),
    Parameter('hardware_id', str, '', "hardware_id of the diagnostics ('' = the node's "
              'namespace; in tdirb replay the --namespace, or tdirb)'),
    Parameter('marker_frame', str, 'bearing', 'frame_id of the load_zone markers',
              scope='node'),
    Parameter('marker_rate', float, 5.0, 'load_zone MarkerArray rate (0 = off)', 'Hz',
              (0.0, 100.0), scope='node'),
    Parameter('publish_slice_loads', bool, False, 'also publish slice_loads/inner|outer '
              '(row x roller x slice) [N]', scope='node', read_only=True),
)
BY_NAME: Dict[str, Parameter] = {p.name: p for p in PARAMETERS}
MONITOR_PARAMETERS = tuple(p for p in PARAMETERS if p.scope == 'monitor')


def _check_settings(settings) -> None:
    for p in MONITOR_PARAMETERS:
        problem = p.problem(getattr(settings, p.name))
        if problem:
            raise ValueError(problem)
    if settings.pressure_warn_pa > settings.pressure_error_pa:
        raise ValueError(f'pressure_warn_pa ({settings.pressure_warn_pa:g}) must not exceed '
                         f'pressure_error_pa ({settings.pressure_error_pa:g})')


MonitorSettings = dataclasses.make_dataclass(
    'MonitorSettings',
    [(p.name, p.kind, dataclasses.field(default=p.default)) for p in MONITOR_PARAMETERS]
    + [('name', str, dataclasses.field(default='bearing_monitor'))],
    frozen=True,
    namespace={'__post_init__': _check_settings, '__doc__': (
        'Pairing, tilt policy, health thresholds and solver bounds of one stream (SI).\n\n'
        'One field per ``monitor`` parameter of :data:`PARAMETERS` (same name and default), '
        'plus ``name``, the prefix of the status names. Raises ValueError naming a bad '
        'value.')})
MonitorSettings.__module__ = __name__


def monitor_settings(values: Mapping[str, Any], **extra) -> 'MonitorSettings':
    """Build :class:`MonitorSettings` from a mapping that holds (at least) its parameters."""
    kwargs = {p.name: values[p.name] for p in MONITOR_PARAMETERS if p.name in values}
    for p in MONITOR_PARAMETERS:
        if p.kind is float and isinstance(kwargs.get(p.name), int) \
                and not isinstance(kwargs[p.name], bool):
            kwargs[p.name] = float(kwargs[p.name])
    return MonitorSettings(**kwargs, **extra)
