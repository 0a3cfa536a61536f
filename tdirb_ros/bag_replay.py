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
Offline replay of rosbag2 files with the pure-Python ``rosbags`` library (no rclpy).

Every message of the input bag is copied unchanged into the output bag; for every wrench the
outputs the live node publishes are added (same topics, layouts and diagnostics, made by the
same :mod:`tdirb_ros.monitor` code). The output is written to a temporary directory beside the
target and renamed into place only when the whole input was read.
"""

from __future__ import annotations

from contextlib import contextmanager
import dataclasses
from dataclasses import dataclass
import math
import os
from pathlib import Path
import shutil
import sys
import time
from typing import Any, Callable, Optional

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.serde import SerdeError
from rosbags.typesys import get_typestore, Stores
import yaml

from . import __version__
from .cdr import array_cdr, diagnostics_cdr
from .core import BearingModel
from .health import LEVEL_NAMES
from .messages import misalignment_sample, speed_sample, wrench_sample, WrenchSample
from .monitor import MonitorCore
from .outputs import (ARRAY_TOPICS, DIAGNOSTICS_TOPIC, life_summary, LIFE_TOPIC, roller_arrays,
                      scalars, SCALARS_TOPIC)
from .pairing import Pairer
from .settings import MonitorSettings
from .tables import parquet_module, RowTable, stream_row, TABLE_SUFFIXES, TableError

WRENCH_TYPE = 'geometry_msgs/msg/WrenchStamped'
MISALIGNMENT_TYPE = 'geometry_msgs/msg/Vector3Stamped'
ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
# What a replay writes beside the input topics: all the node publishes but the slice loads.
REPLAY_TOPICS = ARRAY_TOPICS + (SCALARS_TOPIC, LIFE_TOPIC, DIAGNOSTICS_TOPIC)
INFINITE = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)   # rosbag2's "infinite" duration
# The node's output QoS (reliable, keep last 10), recorded with the output connections.
OUTPUT_QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
                 INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
# The custom_data key in metadata.yaml that marks a bag this tool wrote (only such a bag is
# ever replaced by --overwrite).
MARK_KEY = 'tdirb_replay'
# Offline, accuracy beats latency: a solve may take this long [s] before it counts as failed
# (the live node's default is MonitorSettings.max_solve_time = 0.05 s).
OFFLINE_MAX_SOLVE_TIME = 5.0


class ReplayError(Exception):
    """The replay could not be done (bad bag, bad arguments); the message says why."""


@dataclass
class ReplaySummary:
    """Counts of one replay."""

    read: int = 0            # wrench messages read
    solved: int = 0
    failed: int = 0          # wrenches that produced an ERROR diagnostic instead of a result
    misalignments: int = 0
    copied: int = 0          # input messages copied
    elapsed: float = 0.0
    life: Any = None         # the stream's life and damage at the end (damage.StreamLife)
    last_log: Any = None     # (log time, stamp) of the last wrench
    first_stamp_ns: Optional[int] = None
    last_stamp_ns: Optional[int] = None
    max_p_max_pa: float = -math.inf    # extremes over the rated states of the bag
    min_s0: float = math.inf

    def record(self, input_bag: Path) -> dict:
        """
        Return the run as JSON-ready values (None for none) for the life summary.

        The turbine is the input bag's directory (:func:`turbine_of`): its name, and its
        path to tell apart turbines of one name.
        """
        turbine = turbine_of(input_bag)
        return {'input': str(Path(input_bag).resolve()), 'turbine': turbine.name,
                'turbine_dir': str(turbine),
                'wrenches_read': self.read, 'wrenches_solved': self.solved,
                'wrenches_failed': self.failed,
                'first_stamp_s': _seconds(self.first_stamp_ns),
                'last_stamp_s': _seconds(self.last_stamp_ns),
                'max_p_max_pa': None if math.isinf(self.max_p_max_pa) else self.max_p_max_pa,
                'min_S0': None if math.isinf(self.min_s0) else self.min_s0}

    def line(self) -> str:
        """One-line summary for the terminal."""
        rate = self.read / self.elapsed if self.elapsed > 0 else 0.0
        return (f'{self.read} wrenches read, {self.solved} solved, {self.failed} failed, '
                f'{self.misalignments} misalignment samples, {self.elapsed:.2f} s, '
                f'{rate:.0f} messages/s')


def turbine_of(bag: Path) -> Path:
    """Return the turbine of a bag: the directory it lies in (its bags are one stream)."""
    return Path(bag).resolve().parent


def _seconds(stamp_ns: Optional[int]) -> Optional[float]:
    return None if stamp_ns is None else stamp_ns * 1e-9


def output_topic(namespace: str, name: str) -> str:
    """Absolute output topic: ``/diagnostics`` stays absolute, the rest go under namespace."""
    if name.startswith('/'):
        return name
    ns = namespace.strip('/')
    return f'/{ns}/{name}' if ns else f'/{name}'


def replay(input_bag: Path, output_bag: Path, model: BearingModel,
           settings: Optional[MonitorSettings] = None, *, wrench_topic: str = '/shaft/wrench',
           misalignment_topic: str = '/shaft/misalignment', namespace: str = '',
           storage: str = 'mcap', overwrite: bool = False, partial: bool = False,
           progress: Optional[Callable[[int], None]] = None, speed_topic: str = '/shaft/speed',
           damage_state=None, life_period_s: float = 60.0,
           table: Optional[Path] = None) -> ReplaySummary:
    """
    Replay ``input_bag`` through the monitor and write ``output_bag``.

    With ``table`` (.csv or .parquet), also write one row per wrench (tables.STREAM_COLUMNS).
    Raises :class:`ReplayError` with a one-line reason; then no output exists under the
    target name (with ``partial``, what was solved is kept as ``<output>.partial``).
    """
    settings = settings or MonitorSettings(max_solve_time=OFFLINE_MAX_SOLVE_TIME)
    # The statuses the live node would publish under this namespace (its fully qualified name,
    # hardware_id the namespace unless set).
    ns = namespace.strip('/')
    settings = dataclasses.replace(
        settings, name=f'/{ns}/{settings.name}' if ns else f'/{settings.name}',
        hardware_id=settings.hardware_id or (f'/{ns}' if ns else 'tdirb'))
    input_bag, output_bag = Path(input_bag), Path(output_bag)
    if storage not in STORAGES:
        raise ReplayError(f'--storage must be mcap or sqlite3, not {storage!r}')
    if not input_bag.exists():
        raise ReplayError(f'input bag {input_bag} does not exist')
    check_target(input_bag, output_bag, overwrite)
    if table is not None:
        table = Path(table)
        if table.suffix.lower() not in TABLE_SUFFIXES:
            raise ReplayError(f'--table must end in .csv or .parquet, not {table.name!r}')
        if table.suffix.lower() == '.parquet':
            try:
                parquet_module()
            except TableError as err:
                raise ReplayError(str(err)) from err
        if table.exists() and not overwrite:
            raise ReplayError(f'table {table} exists (use --overwrite to replace it)')
    if partial:
        check_target(input_bag, partial_path(output_bag), overwrite=True)
    if not output_bag.parent.resolve().is_dir():
        raise ReplayError(f'output directory {output_bag.parent} does not exist')
    if not os.access(output_bag.parent.resolve(), os.W_OK):
        raise ReplayError(f'output directory {output_bag.parent} is not writable')
    summary = ReplaySummary()
    t0 = time.perf_counter()
    try:
        reader = Reader(input_bag)
        reader.open()
    except Exception as err:      # rosbags raises ReaderError, but also raw OverflowError etc.
        raise ReplayError(f'{input_bag}: cannot open bag: {type(err).__name__}: {err}') \
            from err
    # rosbags names the storage file after the bag directory, so the bag is written under its
    # final name inside a hidden temporary directory beside the target, then moved out.
    tmp_parent = output_bag.parent / f'.{output_bag.name}.tmp-{os.getpid()}'
    shutil.rmtree(tmp_parent, ignore_errors=True)
    tmp_parent.mkdir()
    tmp = tmp_parent / output_bag.name
    # The table's temporary sits beside the table, so that the final rename stays on one
    # file system; it is removed on every path that raises.
    table_tmp = table.with_name(f'.{table.name}.{os.getpid()}.partial') if table else None
    try:
        _check_topics(reader, input_bag, wrench_topic, misalignment_topic)
        with Writer(tmp, version=9, storage_plugin=STORAGES[storage]) as writer, \
                _table_sink(table_tmp, table, namespace) as sink:
            read_error = _run(reader, writer, model, settings, summary, wrench_topic,
                              misalignment_topic, namespace, progress, speed_topic,
                              damage_state, life_period_s, sink)
    except BaseException as err:
        reader.close()
        shutil.rmtree(tmp_parent, ignore_errors=True)
        _discard(table_tmp)
        if isinstance(err, (ReplayError, KeyboardInterrupt)):
            raise
        raise ReplayError(f'{output_bag}: cannot write: {type(err).__name__}: {err}') from err
    if read_error is not None:
        # The writer closed normally, so what was solved is a valid bag.
        reader.close()
        kept = ''
        if partial and summary.read:
            target = partial_path(output_bag)
            if target.exists():
                shutil.rmtree(target)              # checked above: a bag this tool wrote
            os.replace(tmp, target)
            kept = f'; kept what was solved as {target}'
        shutil.rmtree(tmp_parent, ignore_errors=True)
        _discard(table_tmp)
        raise ReplayError(f'{input_bag}: unreadable after {summary.read} wrench messages '
                          f'({type(read_error).__name__}: {read_error}){kept}')
    reader.close()
    # The bag first: a stop between the two renames leaves a bag of this tool, which a re-run
    # replaces, never a finished table beside a missing bag, which would block it.
    _move_into_place(tmp, output_bag)
    if table is not None:
        os.replace(table_tmp, table)
    shutil.rmtree(tmp_parent, ignore_errors=True)
    summary.elapsed = time.perf_counter() - t0
    return summary


def _discard(path: Optional[Path]) -> None:
    if path is not None:
        path.unlink(missing_ok=True)


@contextmanager
def _table_sink(path: Optional[Path], target: Optional[Path], namespace: str):
    """Yield a function that writes one STREAM_COLUMNS row per outcome into ``path``."""
    if path is None:
        yield None
        return
    table = RowTable(path, target.suffix.lower())

    def sink(outcome):
        worst = max(outcome.statuses, key=lambda status: status.level)
        table.write(stream_row(outcome, namespace, LEVEL_NAMES[worst.level], worst.message))
    try:
        yield sink
    finally:
        table.close()


def partial_path(output_bag: Path) -> Path:
    """Where ``--partial`` keeps what was solved of a bag that could not be read to the end."""
    return output_bag.with_name(output_bag.name + '.partial')


def written_by_replay(path: Path) -> bool:
    """Whether ``path`` is a bag this tool wrote (its metadata carries MARK_KEY)."""
    try:
        meta = yaml.safe_load((path / 'metadata.yaml').read_text())
        return MARK_KEY in meta['rosbag2_bagfile_information']['custom_data']
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return False


def check_target(input_bag: Path, output_bag: Path, overwrite: bool) -> None:
    """
    Refuse an output that could cost data: the input itself, anything holding it or inside it.

    An existing output is replaced only with ``overwrite`` and only when it is a bag this tool
    wrote (marked in its metadata): never a folder of other files.
    """
    source, target = input_bag.resolve(), output_bag.resolve()
    if source == target or source.is_relative_to(target):
        raise ReplayError(f'output {output_bag} would contain the input {input_bag}: choose '
                          'another output')
    if target.is_relative_to(source):
        raise ReplayError(f'output {output_bag} lies inside the input {input_bag}: choose '
                          'another output')
    if output_bag.exists() or output_bag.is_symlink():
        if not overwrite:
            raise ReplayError(f'output {output_bag} exists (use --overwrite to replace it)')
        if not written_by_replay(output_bag):
            raise ReplayError(f'output {output_bag} exists and is not a bag written by tdirb '
                              'replay: it is left alone (remove it yourself or choose another '
                              'output)')


def _check_topics(reader, input_bag, wrench_topic, misalignment_topic):
    topics = {c.topic: c.msgtype for c in reader.connections}
    if wrench_topic not in topics:
        raise ReplayError(f'{input_bag}: no {wrench_topic} topic (topics: '
                          f'{", ".join(sorted(topics)) or "none"})')
    if topics[wrench_topic] != WRENCH_TYPE:
        raise ReplayError(f'{input_bag}: {wrench_topic} is {topics[wrench_topic]}, expected '
                          f'{WRENCH_TYPE}')
    if misalignment_topic in topics and topics[misalignment_topic] != MISALIGNMENT_TYPE:
        raise ReplayError(f'{input_bag}: {misalignment_topic} is {topics[misalignment_topic]},'
                          f' expected {MISALIGNMENT_TYPE}')
    if not any(c.msgcount for c in reader.connections if c.topic == wrench_topic):
        raise ReplayError(f'{input_bag}: {wrench_topic} has no messages')


def _run(reader, writer, model, settings, summary, wrench_topic, misalignment_topic,
         namespace, progress, speed_topic='/shaft/speed', damage_state=None,
         life_period_s=60.0, sink=None):
    """Copy and solve; return None, or the exception that stopped the reading of the bag."""
    copies = {}
    writer.set_custom_data(MARK_KEY, __version__)
    for conn in reader.connections:
        copies[conn.id] = writer.add_connection(
            conn.topic, conn.msgtype, msgdef=conn.msgdef.data,
            rihs01=conn.digest or _type_hash(conn),
            serialization_format=conn.ext.serialization_format,
            offered_qos_profiles=conn.ext.offered_qos_profiles)
    outputs = {name: writer.add_connection(output_topic(namespace, name), ARRAY_TYPE,
                                           typestore=TYPESTORE,
                                           offered_qos_profiles=[OUTPUT_QOS])
               for name in ARRAY_TOPICS + (SCALARS_TOPIC,)}
    diag = writer.add_connection(DIAGNOSTICS_TOPIC, DIAGNOSTICS_TYPE, typestore=TYPESTORE,
                                 offered_qos_profiles=[OUTPUT_QOS])
    core = MonitorCore(model, settings, damage_state)
    summary.life = core.life
    pairer = Pairer(settings, max_pending=1_000_000)
    life_out = writer.add_connection(output_topic(namespace, LIFE_TOPIC), ARRAY_TYPE,
                                     typestore=TYPESTORE, offered_qos_profiles=[OUTPUT_QOS])
    next_life = [None]

    def write_life(t_log, stamp_ns):
        status = core.life.status(settings.name, settings.hardware_id)
        writer.write(diag, t_log, diagnostics_cdr([status], stamp_ns, ''))
        writer.write(life_out, t_log, array_cdr(*life_summary(core.life.values())))

    def emit(now_s, flush=False):
        for wrench, misalignment in pairer.ready(now_s, flush=flush):
            outcome = core.process(wrench, misalignment)
            t_log = wrench.log_ns
            if outcome.result is not None:
                arrays, layout = roller_arrays(outcome.result)
                arrays = {name: (values, layout) for name, values in arrays.items()}
                arrays[SCALARS_TOPIC] = scalars(outcome.result, outcome.life, outcome.damage)
                for name, (values, layout) in arrays.items():
                    writer.write(outputs[name], t_log, array_cdr(values, layout))
                summary.solved += outcome.result.converged
                summary.failed += not outcome.result.converged
            else:
                summary.failed += 1
            writer.write(diag, t_log, diagnostics_cdr(outcome.statuses, wrench.stamp_ns,
                                                      wrench.frame_id))
            if sink is not None:
                sink(outcome)
            summary.last_log = (t_log, wrench.stamp_ns)
            if summary.first_stamp_ns is None:
                summary.first_stamp_ns = wrench.stamp_ns
            summary.last_stamp_ns = wrench.stamp_ns
            if outcome.life is not None:
                summary.max_p_max_pa = max(summary.max_p_max_pa, outcome.life.p_max_pa)
                summary.min_s0 = min(summary.min_s0, outcome.life.S0)
            if next_life[0] is None:
                next_life[0] = wrench.stamp_ns + int(life_period_s * 1e9)
            elif wrench.stamp_ns >= next_life[0]:      # every life_period_s of bag time
                write_life(t_log, wrench.stamp_ns)
                next_life[0] = wrench.stamp_ns + int(life_period_s * 1e9)

    messages = reader.messages()
    while True:
        try:
            conn, t_log, raw = next(messages)
        except StopIteration:
            break
        except Exception as err:       # damaged storage: stop reading, keep what was solved
            emit(float('inf'), flush=True)
            return err
        writer.write(copies[conn.id], t_log, raw)
        summary.copied += 1
        now_s = t_log * 1e-9           # the bag's clock stands in for wall time
        if conn.topic == wrench_topic:
            summary.read += 1
            core.received += 1
            try:
                sample = wrench_sample(TYPESTORE.deserialize_cdr(raw, conn.msgtype))
            except (SerdeError, ValueError, AssertionError, IndexError, KeyError) as err:
                sample = WrenchSample(t_log, '', (0.0,) * 5, 0.0,
                                      f'cannot decode message: {type(err).__name__}')
            sample = dataclasses.replace(sample, log_ns=t_log)
            restarts = pairer.restarts
            pairer.add_wrench(sample, now_s)
            if pairer.restarts != restarts:
                core.state = None                # a new time base: no warm start across it
            if progress:
                progress(summary.read)
        elif conn.topic == misalignment_topic:
            try:
                pairer.add_misalignment(misalignment_sample(
                    TYPESTORE.deserialize_cdr(raw, conn.msgtype)))
                summary.misalignments += 1
            except (SerdeError, ValueError, AssertionError, IndexError, KeyError):
                pass
        elif conn.topic == speed_topic:
            try:
                core.life.add_speed(speed_sample(TYPESTORE.deserialize_cdr(raw, conn.msgtype)))
            except (SerdeError, ValueError, AssertionError, IndexError, KeyError,
                    AttributeError):
                pass
        emit(now_s)
    emit(float('inf'), flush=True)
    if summary.last_log is not None:
        write_life(*summary.last_log)                 # the final life of the bag
    return None


def _type_hash(conn) -> str:
    """Return the RIHS01 type hash of a connection whose storage did not record one."""
    try:
        return TYPESTORE.hash_rihs01(conn.msgtype)
    except Exception as err:     # a type the Jazzy typestore does not know
        raise ReplayError(f'{conn.topic}: the bag has no type hash for {conn.msgtype} and it is '
                          'not a Jazzy type; replay the bag directory (with its metadata.yaml) '
                          'instead') from err


def _move_into_place(tmp: Path, target: Path) -> None:
    """Rename the finished bag into place, replacing an existing one only at the very end."""
    if target.exists():
        old = target.parent / f'.{target.name}.old-{os.getpid()}'
        os.replace(target, old)
        os.replace(tmp, target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, target)


def terminal_progress(total: int, unit: str = 'wrenches', every: int = 50):
    """
    Return a progress callback drawing a bar on stderr, or None when it is not a TTY.

    The callback takes the count done so far and redraws every ``every`` counts and at the end.
    """
    if not sys.stderr.isatty():
        return None
    start = time.perf_counter()

    def show(done: int) -> None:
        if done % every and done != total:
            return
        frac = done / total if total else 1.0
        bar = '#' * int(30 * frac)
        rate = done / max(time.perf_counter() - start, 1e-9)
        sys.stderr.write(f'\r[{bar:<30}] {done}/{total} {unit} {rate:.3g}/s')
        sys.stderr.flush()
    return show
