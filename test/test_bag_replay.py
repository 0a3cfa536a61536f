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

"""Offline replay: bags written in tmp_path, replayed, and read back with rosbags."""

import collections
import csv
from decimal import Decimal
import json
import math
import os
from pathlib import Path
import shutil

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from tdirb_ros import bag_replay
from tdirb_ros.bag_replay import replay, ReplayError, TYPESTORE
from tdirb_ros.cli import main
from tdirb_ros.core import LoadCase
from tdirb_ros.outputs import ROW_SCALARS, SCALARS
from tdirb_ros.settings import MonitorSettings
from tools.bagtools import (misalignment_msg, MISALIGNMENT_OFFSET_NS, Sample, START_NS,
                            TRANSPORT_DELAY_NS, write_bag)

PERIOD_NS = 50_000_000          # 20 Hz


def _samples(n=6, tilt=True, fz0=400e3):
    out = []
    for k in range(n):
        wrench = (1090e3, 0.0, fz0 + 10e3 * k, 1e3, -2e3, 3.9e6)
        out.append(Sample(START_NS + k * PERIOD_NS, wrench, (0.0, 1e-3 * (k % 3)) if tilt
                          else None))
    return out


def _read(path):
    """
    Topic -> list of (log time, message).

    ``/diagnostics`` holds the per-wrench statuses; the life statuses written every
    life_publish_period and at the end are under the key ``life``.
    """
    out = collections.defaultdict(list)
    with Reader(path) as reader:
        for conn, t, raw in reader.messages():
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            topic = conn.topic
            if topic == '/diagnostics' and msg.status[-1].name.endswith(': life'):
                topic = 'life'
            out[topic].append((t, msg))
    return out


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_replay_outputs_match_the_core(tmp_path, paper_model, storage):
    bag = tmp_path / 'in'
    samples = _samples()
    write_bag(bag, samples, storage=storage)
    out = tmp_path / 'out'
    summary = replay(bag, out, paper_model, storage=storage)
    assert (summary.read, summary.solved, summary.failed) == (6, 6, 0)
    topics = _read(out)
    # Input topics copied unchanged; one output of each kind per wrench.
    assert len(topics['/shaft/wrench']) == 6 and len(topics['/shaft/misalignment']) == 6
    for name in ('/roller_loads/inner', '/roller_loads/outer', '/roller_loads/flange',
                 '/contact_pressure', '/bearing_monitor/scalars', '/diagnostics'):
        assert len(topics[name]) == 6, name
    wrench_log_times = [t for t, _ in topics['/shaft/wrench']]
    assert [t for t, _ in topics['/roller_loads/outer']] == wrench_log_times
    assert [t for t, _ in topics['/diagnostics']] == wrench_log_times
    for (_, diag), s in zip(topics['/diagnostics'], samples):
        assert diag.header.stamp.sec * 10**9 + diag.header.stamp.nanosec == s.stamp_ns
        assert [st.name for st in diag.status] == ['/bearing_monitor: row 1',
                                                   '/bearing_monitor: row 2',
                                                   '/bearing_monitor: solver']
        assert {st.hardware_id for st in diag.status} == {'tdirb'}
    # The counts the node reports, as of each wrench (nothing is dropped offline).
    counts = [{kv.key: kv.value for kv in d.status[2].values} for _, d in topics['/diagnostics']]
    assert [(c['Received'], c['Solved'], c['Dropped']) for c in counts] == [
        (str(k), str(k), '0') for k in range(1, 7)]
    state = None
    for (_, msg), s in zip(topics['/roller_loads/outer'], samples):
        assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [('row', 2, 80),
                                                                         ('roller', 40, 40)]
        case = LoadCase(s.wrench[:5], (None, None, None) + s.tilt)
        replayed = np.asarray(msg.data).reshape(2, 40)
        # The same warm-started chain through the core gives the very same numbers.
        chained = paper_model.solve(case, start=state)
        state = chained.state
        np.testing.assert_allclose(replayed, chained.outer, rtol=1e-12, atol=0.0)
        # Against a cold `tdirb solve`: equal up to the edge-roller ambiguity of the friction
        # law (3e-3 of the peak, see test_invariants.py).
        cold = paper_model.solve(case)
        np.testing.assert_allclose(replayed, cold.outer, atol=3e-3 * cold.outer.max())
    assert out.is_dir() and not list(tmp_path.glob('.out*'))


def test_missing_misalignment_means_free_tilts_and_applied_moments(tmp_path, paper_model):
    bag = tmp_path / 'in'
    samples = _samples(3, tilt=False)
    write_bag(bag, samples)
    out = tmp_path / 'out'
    replay(bag, out, paper_model)
    topics = _read(out)
    for (_, diag), (_, msg), s in zip(topics['/diagnostics'], topics['/roller_loads/outer'],
                                      samples):
        solver = diag.status[2]
        assert solver.level == 1 and 'no misalignment' in solver.message        # WARN
        values = {kv.key: kv.value for kv in solver.values}
        assert values['Tilt source'] == 'wrench'
        expected = paper_model.solve(LoadCase(s.wrench[:5]))
        np.testing.assert_allclose(np.asarray(msg.data).reshape(2, 40), expected.outer,
                                   atol=1e-5 * expected.outer.max())


def test_stale_misalignment_is_not_used(tmp_path, paper_model):
    # Misalignment only for the first wrench; later wrenches are > sync_tolerance away.
    bag = tmp_path / 'in'
    samples = [_samples(1)[0]] + [Sample(s.stamp_ns + 40 * PERIOD_NS, s.wrench, None)
                                  for s in _samples(3)[1:]]
    write_bag(bag, samples)
    out = tmp_path / 'out'
    replay(bag, out, paper_model, MonitorSettings(misalignment_timeout=1.0))
    diags = [d for _, d in _read(out)['/diagnostics']]
    sources = [{kv.key: kv.value for kv in d.status[2].values}['Tilt source']
               for d in diags]
    assert sources == ['misalignment', 'wrench', 'wrench']
    assert diags[1].status[2].level == 1 and 'stale' in diags[1].status[2].message


def test_the_nearest_misalignment_is_the_nearest_in_stamp():
    from tdirb_ros.messages import MisalignmentSample
    from tdirb_ros.pairing import Pairer
    rng = np.random.default_rng(11)
    for _ in range(300):
        pairer = Pairer(MonitorSettings())
        stamps = np.sort(rng.choice(10**6, size=int(rng.integers(1, 30)), replace=False))
        for s in stamps:
            pairer.add_misalignment(MisalignmentSample(int(s), '', 0.0, 0.0, 0.0, None))
        query = int(rng.integers(-10**5, 11 * 10**5))
        scan = min(pairer.samples, key=lambda m: abs(m.stamp_ns - query))   # first wins ties
        assert pairer.nearest(query) is scan
    pairer = Pairer(MonitorSettings())
    for s in (100, 200):
        pairer.add_misalignment(MisalignmentSample(s, '', 0.0, 0.0, 0.0, None))
    assert pairer.nearest(150).stamp_ns == 100          # a tie goes to the earlier sample


def test_pairing_uses_header_stamps_not_arrival(tmp_path, paper_model):
    # The misalignment of each wrench arrives (log time) *before* the previous wrench's,
    # but its header stamp is 5 ms after its own wrench: pairing must follow the stamps.
    bag = tmp_path / 'in'
    from rosbags.rosbag2 import Writer
    from tools.bagtools import SENSOR_QOS, wrench_msg
    tilts = [0.0, 2e-3, 1e-3]
    with Writer(bag, version=9) as writer:
        cw = writer.add_connection('/shaft/wrench', bag_replay.WRENCH_TYPE,
                                   typestore=TYPESTORE, offered_qos_profiles=[SENSOR_QOS])
        cm = writer.add_connection('/shaft/misalignment', bag_replay.MISALIGNMENT_TYPE,
                                   typestore=TYPESTORE, offered_qos_profiles=[SENSOR_QOS])
        for k, tilt in enumerate(tilts):
            stamp = START_NS + k * PERIOD_NS
            writer.write(cm, stamp - 20_000_000, TYPESTORE.serialize_cdr(
                misalignment_msg(stamp + MISALIGNMENT_OFFSET_NS, 0.0, tilt),
                bag_replay.MISALIGNMENT_TYPE))
            writer.write(cw, stamp + TRANSPORT_DELAY_NS, TYPESTORE.serialize_cdr(
                wrench_msg(stamp, (1090e3, 0, 550e3, 0, 0, 0)), bag_replay.WRENCH_TYPE))
    out = tmp_path / 'out'
    replay(bag, out, paper_model)
    for (_, d), tilt in zip(_read(out)['/diagnostics'], tilts):
        values = {kv.key: kv.value for kv in d.status[2].values}
        assert float(values['Tilt y (rad)']) == pytest.approx(tilt, abs=1e-12)


def test_bad_wrench_gives_an_error_diagnostic_and_the_rest_go_on(tmp_path, paper_model):
    bag = tmp_path / 'in'
    samples = _samples(4)
    bad = samples[1]
    samples[1] = Sample(bad.stamp_ns, (math.nan,) + bad.wrench[1:], bad.tilt)
    write_bag(bag, samples)
    out = tmp_path / 'out'
    summary = replay(bag, out, paper_model)
    assert (summary.read, summary.solved, summary.failed) == (4, 3, 1)
    topics = _read(out)
    assert len(topics['/diagnostics']) == 4 and len(topics['/roller_loads/outer']) == 3
    status = topics['/diagnostics'][1][1].status[-1]
    assert status.level == 2 and 'wrench.force.x is not finite' in status.message


def _corrupt_copy(src: Path, dst: Path, how: str) -> Path:
    shutil.copytree(src, dst)
    data_file = next(p for p in dst.iterdir() if p.suffix in ('.mcap', '.db3'))
    raw = data_file.read_bytes()
    if how == 'truncate':
        data_file.write_bytes(raw[:len(raw) // 2])
    elif how == 'garbage':
        data_file.write_bytes(raw[:len(raw) // 3] + os.urandom(4096) + raw[len(raw) // 3:])
    elif how == 'no-metadata':
        (dst / 'metadata.yaml').unlink()
    return dst


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('how', ['truncate', 'garbage', 'no-metadata'])
def test_damaged_bags_fail_cleanly(tmp_path, paper_model, storage, how):
    good = tmp_path / 'good'
    write_bag(good, _samples(40), storage=storage)
    bad = _corrupt_copy(good, tmp_path / 'bad', how)
    out = tmp_path / 'out'
    try:
        replay(bad, out, paper_model)
    except ReplayError as err:
        assert str(bad) in str(err)
        assert '\n' not in str(err)
    else:
        # A damaged region may fall between messages (sqlite pages): then all must be there.
        assert len(_read(out)['/roller_loads/outer']) == 40
        return
    assert not out.exists()
    assert not list(tmp_path.glob('.out*'))


def _fail_reading_at(monkeypatch, index):
    """Make the bag reader raise at message ``index``, as a damaged storage file does."""
    original = Reader.messages

    def failing(self, *args, **kwargs):
        for k, item in enumerate(original(self, *args, **kwargs)):
            if k == index:
                raise OverflowError('simulated damage')
            yield item
    monkeypatch.setattr(Reader, 'messages', failing)


def test_read_error_midway_keeps_a_partial_bag_only_when_asked(tmp_path, paper_model,
                                                               monkeypatch):
    bag = tmp_path / 'in'
    write_bag(bag, _samples(10))
    _fail_reading_at(monkeypatch, 9)
    out = tmp_path / 'out'
    with pytest.raises(ReplayError, match='unreadable after 5 wrench messages'):
        replay(bag, out, paper_model)
    assert not out.exists() and not (tmp_path / 'out.partial').exists()
    with pytest.raises(ReplayError):
        replay(bag, out, paper_model, partial=True)
    assert not out.exists()
    monkeypatch.undo()
    partial = _read(tmp_path / 'out.partial')
    assert 4 <= len(partial['/roller_loads/outer']) <= 5


def test_empty_wrong_type_and_missing_topic_are_refused(tmp_path, paper_model):
    empty = tmp_path / 'empty'
    write_bag(empty, [])
    with pytest.raises(ReplayError, match='has no messages'):
        replay(empty, tmp_path / 'o1', paper_model)
    wrong = tmp_path / 'wrong'
    write_bag(wrong, _samples(2), wrench_topic='/x', misalignment_topic='/shaft/wrench')
    with pytest.raises(ReplayError, match='is geometry_msgs/msg/Vector3Stamped, expected '
                                          'geometry_msgs/msg/WrenchStamped'):
        replay(wrong, tmp_path / 'o2', paper_model)
    with pytest.raises(ReplayError, match='no /nope topic'):
        replay(wrong, tmp_path / 'o3', paper_model, wrench_topic='/nope')
    with pytest.raises(ReplayError, match='does not exist'):
        replay(tmp_path / 'missing', tmp_path / 'o4', paper_model)
    assert not list(tmp_path.glob('o*'))


def test_overwrite_is_refused_unless_asked(tmp_path, paper_model):
    bag = tmp_path / 'in'
    write_bag(bag, _samples(2))
    written = {f.name: f.read_bytes() for f in bag.iterdir()}
    out = tmp_path / 'out'
    replay(bag, out, paper_model)
    stamp = (out / 'metadata.yaml').stat().st_mtime_ns
    with pytest.raises(ReplayError, match='exists'):
        replay(bag, out, paper_model)
    assert (out / 'metadata.yaml').stat().st_mtime_ns == stamp
    replay(bag, out, paper_model, overwrite=True, namespace='turbine7')
    topics = _read(out)
    assert '/turbine7/roller_loads/outer' in topics and '/diagnostics' in topics
    assert not list(tmp_path.glob('.out*'))
    # The input is never modified: every file as written, after three replays of it.
    assert {f.name: f.read_bytes() for f in bag.iterdir()} == written


def test_cli_replay_summary_and_exit_codes(tmp_path, capsys):
    bag = tmp_path / 'in'
    write_bag(bag, _samples(3))
    out = tmp_path / 'out'
    assert main(['replay', str(bag), '-o', str(out), '--table', str(tmp_path / 't.csv')]) == 0
    assert len((tmp_path / 't.csv').read_text().splitlines()) == 1 + 3
    err = capsys.readouterr().err
    assert '3 wrenches read, 3 solved, 0 failed' in err and 'messages/s' in err
    assert main(['replay', str(bag), '-o', str(out)]) == 2
    assert 'exists (use --overwrite' in capsys.readouterr().err
    assert main(['replay', str(bag), '-o', str(tmp_path / 'o2'), '--sync-tolerance',
                 '-1']) == 2


def test_bundled_bags_are_what_the_generator_writes(tmp_path):
    from tools.bagtools import make_bundled_bags
    repo_bags = Path(__file__).resolve().parents[1] / 'bags'
    for path in make_bundled_bags(tmp_path):
        shipped = repo_bags / path.name
        for f in path.iterdir():
            assert (shipped / f.name).read_bytes() == f.read_bytes(), f.name
        assert sum(f.stat().st_size for f in shipped.iterdir()) < 2 * 1024 * 1024


def test_hourly_bags_replayed_one_after_another_give_the_damage_of_one_long_bag(tmp_path):
    # The damage state carries the last state across the split, so the interval between the
    # bags is integrated too. The bookkeeping is exact (test_life chains the accumulator to
    # rounding); what differs is the second bag's first solve, which starts cold and so agrees
    # with the long bag's warm one only to the ring tolerance (3e-10 relative measured).
    from tools.bagtools import paper_axial_sweep
    samples = paper_axial_sweep()[:200]
    for name, part in (('whole', samples), ('a', samples[:100]), ('b', samples[100:])):
        write_bag(tmp_path / name, part)
    assert main(['replay', str(tmp_path / 'whole'), '-o', str(tmp_path / 'ow'),
                 '--damage-state-out', str(tmp_path / 'whole.json')]) == 0
    assert main(['replay', str(tmp_path / 'a'), '-o', str(tmp_path / 'oa'),
                 '--damage-state-out', str(tmp_path / 'a.json')]) == 0
    assert main(['replay', str(tmp_path / 'b'), '-o', str(tmp_path / 'ob'), '--damage-state',
                 str(tmp_path / 'a.json'), '--damage-state-out', str(tmp_path / 'b.json')]) == 0
    whole = json.loads((tmp_path / 'whole.json').read_text())
    chained = json.loads((tmp_path / 'b.json').read_text())
    assert whole['damage'] > 0.0
    assert chained['damage'] == pytest.approx(whole['damage'], rel=1e-9)
    assert chained['revolutions'] == pytest.approx(whole['revolutions'], rel=1e-12)
    # The output bag carries the life too, and a summary lies beside it.
    topics = _read(tmp_path / 'ow')
    assert topics['life'] and '/life/summary' in topics
    summary = json.loads((tmp_path / 'ow_life.json').read_text())
    assert summary['cumulative']['damage'] == pytest.approx(whole['damage'])
    assert (tmp_path / 'ow_life_histogram.csv').read_text().startswith('by,from,to')


def test_a_damage_state_of_another_bearing_or_corrupt_is_refused(tmp_path, capsys):
    write_bag(tmp_path / 'in', _samples(3))
    assert main(['replay', str(tmp_path / 'in'), '-o', str(tmp_path / 'o1'),
                 '--damage-state-out', str(tmp_path / 's.json')]) == 0
    assert main(['replay', str(tmp_path / 'in'), '-o', str(tmp_path / 'o2'), '--set',
                 'slices=40', '--damage-state', str(tmp_path / 's.json')]) == 2
    assert 'another bearing configuration' in capsys.readouterr().err
    (tmp_path / 'bad.json').write_text('{"damage": 0.1, "rev')
    assert main(['replay', str(tmp_path / 'in'), '-o', str(tmp_path / 'o3'),
                 '--damage-state', str(tmp_path / 'bad.json')]) == 2
    assert 'not a damage state' in capsys.readouterr().err


def _bag_with_a_bad_wrench(bag, n, index, force_x):
    """Write ``n`` samples, wrench ``index`` with a non-finite force x; return both."""
    samples = _samples(n)
    bad = samples[index]
    samples[index] = Sample(bad.stamp_ns, (force_x,) + bad.wrench[1:], bad.tilt)
    write_bag(bag, samples)
    return bag, samples


def test_table_has_one_row_per_wrench_as_in_the_output_bag(tmp_path, paper_model):
    bag, samples = _bag_with_a_bad_wrench(tmp_path / 'in', 6, 2, math.inf)
    out, table = tmp_path / 'out', tmp_path / 'wrenches.csv'
    summary = replay(bag, out, paper_model, namespace='wt07', table=table)
    with open(table, newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert [int(Decimal(r['stamp_s']) * 10**9) for r in rows] == \
        [s.stamp_ns for s in samples]
    assert {r['namespace'] for r in rows} == {'wt07'}
    bad = rows[2]
    assert (bad['status'], bad['level'], bad['converged']) == ('input_error', 'ERROR', 'False')
    assert 'wrench.force.x is not finite' in bad['error'] and bad['row1_max_load_n'] == ''
    scalars = [m for _, m in _read(out)['/wt07/bearing_monitor/scalars']]
    solved = [r for r in rows if r['status'] != 'input_error']
    assert len(solved) == len(scalars) == summary.solved == 5
    for row, msg in zip(solved, scalars):
        values = dict(zip(SCALARS, msg.data))
        for name in ROW_SCALARS:
            for k in (1, 2):
                assert float(row[f'row{k}_{name}']) == values[f'row{k}_{name}']
        assert float(row['S0']) == values['S0']
        assert float(row['damage_cumulative']) == values['damage']
        assert row['tilt_source'] == 'misalignment' and row['error'] == ''
    # The level is the published one: the ERROR is held for level_hold_s (2 s > the bag).
    assert [r['level'] in ('OK', 'WARN') for r in rows] == [True, True] + [False] * 4
    # Each wrench adds damage; the error row carries the stream's damage so far.
    damage = [float(r['damage_cumulative']) for r in rows]
    assert damage == sorted(damage) and damage[2] == damage[1]
    assert damage[-1] == summary.life.state.damage


def test_table_is_not_left_behind_by_a_failed_replay(tmp_path, paper_model, monkeypatch):
    bag = tmp_path / 'in'
    write_bag(bag, _samples(10))
    _fail_reading_at(monkeypatch, 9)
    table = tmp_path / 'wrenches.csv'
    with pytest.raises(ReplayError, match='unreadable'):
        replay(bag, tmp_path / 'out', paper_model, table=table)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['in']
    monkeypatch.undo()
    table.write_text('kept\n')
    with pytest.raises(ReplayError, match='exists'):
        replay(bag, tmp_path / 'out', paper_model, table=table)
    with pytest.raises(ReplayError, match='must end in .csv or .parquet'):
        replay(bag, tmp_path / 'out', paper_model, table=tmp_path / 'w.xlsx')
    assert table.read_text() == 'kept\n' and not (tmp_path / 'out').exists()


def test_parquet_table_holds_the_csv_rows_typed(tmp_path, paper_model):
    import pyarrow.parquet as parquet      # the optional extra: make test installs it
    bag, _ = _bag_with_a_bad_wrench(tmp_path / 'in', 5, 3, math.nan)
    replay(bag, tmp_path / 'o1', paper_model, table=tmp_path / 't.csv')
    replay(bag, tmp_path / 'o2', paper_model, table=tmp_path / 't.parquet')
    with open(tmp_path / 't.csv', newline='') as handle:
        rows = list(csv.DictReader(handle))
    table = parquet.read_table(tmp_path / 't.parquet')
    assert table.column_names == list(rows[0]) and table.num_rows == len(rows) == 5
    assert str(table.schema.field('converged').type) == 'bool'
    assert str(table.schema.field('row1_loaded_rollers').type) == 'int64'
    for expected, got in zip(rows, table.to_pylist()):
        for name, text in expected.items():
            value = got[name]
            if text == '':
                assert value is None, name
            elif isinstance(value, bool):
                assert str(value) == text, name
            elif isinstance(value, (int, float)):
                # stamp_s: float64 holds epoch seconds to about 0.2 µs (the CSV is exact).
                assert value == pytest.approx(float(text), rel=1e-15, abs=1e-6), name
            else:
                assert value == text, name


def test_parquet_without_pyarrow_is_refused_before_any_work(tmp_path, paper_model,
                                                            monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, 'pyarrow.parquet', None)    # import then fails
    write_bag(tmp_path / 'in', _samples(2))
    with pytest.raises(ReplayError, match=r'pip install "tdirb_ros\[parquet\]"'):
        replay(tmp_path / 'in', tmp_path / 'out', paper_model, table=tmp_path / 't.parquet')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['in']
