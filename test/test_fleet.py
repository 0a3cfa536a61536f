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

"""Many bags: one output each, turbines in parallel, damage handed on, failures reported."""

import csv
import dataclasses
import json
import os
import pty
import signal
import subprocess
import sys
import time

import pytest

from tdirb_ros import fleet
from tdirb_ros.cli import main
from tools.bagtools import paper_axial_sweep, write_bag

HOUR_NS = 3_600_000_000_000


def _shifted(samples, offset_ns):
    return [dataclasses.replace(s, stamp_ns=s.stamp_ns + offset_ns) for s in samples]


@pytest.fixture
def turbines(tmp_path):
    """Two turbines; wt01's later bag sorts first by name, so order must come from stamps."""
    samples = paper_axial_sweep()[:120]
    bags = {'wt01/b_early': samples[:60], 'wt01/a_late': samples[60:],
            'wt02/c': _shifted(samples[:60], HOUR_NS)}
    for name, part in bags.items():
        write_bag(tmp_path / name, part)
    write_bag(tmp_path / 'whole', samples)
    return [tmp_path / name for name in bags]


def _damage(path):
    return json.loads(path.read_text())['damage']


def test_turbines_in_parallel_hand_the_damage_on_in_stamp_order(tmp_path, turbines, capsys):
    out = tmp_path / 'out'
    assert main(['replay', *map(str, turbines), '-o', str(out), '--workers', '2',
                 '--tables']) == 0
    assert main(['replay', str(tmp_path / 'whole'), '-o', str(tmp_path / 'ow'),
                 '--damage-state-out', str(tmp_path / 'whole.json')]) == 0
    # The chained damage of wt01 equals one long bag (the cold first solve of the second bag
    # agrees to the ring tolerance, see test_bag_replay's hourly bags).
    assert _damage(out / 'a_late_damage.json') == pytest.approx(
        _damage(tmp_path / 'whole.json'), rel=1e-9)
    assert _damage(out / 'b_early_damage.json') < _damage(out / 'a_late_damage.json')
    # wt02 starts from nothing: its bag holds the same wrenches as wt01's first.
    assert _damage(out / 'c_damage.json') == pytest.approx(_damage(out / 'b_early_damage.json'),
                                                           rel=1e-12)
    for name in ('a_late', 'b_early', 'c'):
        assert len((out / f'{name}_wrenches.csv').read_text().splitlines()) == 1 + 60
    capsys.readouterr()
    # A re-run skips what is complete and gives the same result.
    before = (out / 'a_late_damage.json').read_text()
    assert main(['replay', *map(str, turbines), '-o', str(out), '--workers', '2',
                 '--tables']) == 0
    assert '0 done, 3 skipped' in capsys.readouterr().err
    assert (out / 'a_late_damage.json').read_text() == before


def test_a_corrupt_bag_is_one_line_and_the_rest_complete(tmp_path, turbines, capsys):
    data = next((tmp_path / 'wt02' / 'c').glob('*.mcap'))
    data.write_bytes(data.read_bytes()[:200])
    out = tmp_path / 'out'
    assert main(['replay', *map(str, turbines), '-o', str(out), '--workers', '2']) == 2
    err = capsys.readouterr().err
    failed = [line for line in err.splitlines() if line.startswith('tdirb replay: failed')]
    assert len(failed) == 1 and str(tmp_path / 'wt02' / 'c') in failed[0]
    assert '2 done, 0 skipped (complete), 1 failed' in err
    assert (out / 'a_late_damage.json').exists() and not (out / 'c').exists()
    assert not [p for p in out.iterdir() if p.name.startswith('.')]


def _dying_group(jobs, *args):
    if any(job.bag.name == 'c' for job in jobs):
        os.kill(os.getpid(), signal.SIGKILL)
    return _real_group(jobs, *args)


_real_group = fleet.replay_group


def test_a_killed_worker_costs_its_bags_a_failed_line_never_silence(tmp_path, turbines,
                                                                    monkeypatch, capsys):
    monkeypatch.setattr(fleet, 'replay_group', _dying_group)
    out = tmp_path / 'out'
    assert main(['replay', *map(str, turbines), '-o', str(out), '--workers', '2']) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith('tdirb replay: ')]
    # Every input has its line: the dead worker's bag failed (twice).
    for bag in turbines:
        mine = [line for line in lines if f' {bag}:' in line]
        assert len(mine) == 1, (bag, err)
    assert any(f'failed {turbines[2]}: its worker process died, twice' in line
               for line in lines)
    # The other turbine's group, broken with the pool, was tried again: its bags are done.
    assert all(any(f'done {bag}:' in line or f'skipped {bag}:' in line for line in lines)
               for bag in turbines[:2])
    monkeypatch.undo()
    assert main(['replay', *map(str, turbines), '-o', str(out), '--workers', '2']) == 0


def test_a_stopped_fleet_run_leaves_no_temporaries_and_a_rerun_finishes(tmp_path):
    samples = paper_axial_sweep(seconds_per_step=4.0)
    bags = [tmp_path / f'wt0{k}' / f'day{k}' for k in (1, 2)]
    for bag in bags:
        write_bag(bag, samples)
    out = tmp_path / 'out'
    proc = subprocess.Popen([sys.executable, '-m', 'tdirb_ros.cli', 'replay',
                             str(bags[0]), str(bags[1]), '-o', str(out),
                             '--workers', '2'], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None and not (
            out.exists() and any(p.name.startswith('.') for p in out.iterdir())):
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and 'interrupted' in err
    assert sorted(p.name for p in out.iterdir()) == []
    assert main(['replay', *map(str, bags), '-o', str(out), '--workers', '2']) == 0


def test_summary_has_a_line_per_turbine_and_a_row_per_bag(tmp_path, turbines, capsys):
    out = tmp_path / 'out'
    assert main(['replay', *map(str, turbines), '-o', str(out), '--workers', '1']) == 0
    capsys.readouterr()
    assert main(['summary', str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert [line.split(':')[0] for line in printed] == ['wt01', 'wt02']
    with open(out / fleet.SUMMARY_NAME, newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert [(r['scope'], r['bag']) for r in rows] == [
        ('bag', 'b_early'), ('bag', 'a_late'), ('turbine', ''), ('bag', 'c'), ('turbine', '')]
    wt01 = rows[2]
    assert int(wt01['wrenches_solved']) == 120 and int(wt01['wrenches_failed']) == 0
    # The bag rows' damage adds up to the turbine's; the extremes are the bags' extremes.
    assert float(rows[0]['damage']) + float(rows[1]['damage']) == pytest.approx(
        float(wt01['damage_cumulative']), rel=1e-12)
    assert float(wt01['damage_cumulative']) == _damage(out / 'a_late_damage.json')
    assert float(wt01['max_p_max_pa']) == max(float(r['max_p_max_pa']) for r in rows[:2])
    assert float(wt01['min_S0']) == min(float(r['min_S0']) for r in rows[:2])
    assert float(wt01['span_h']) == pytest.approx(119 * 0.05 / 3600, rel=1e-6)
    assert rows[3]['first_utc'].startswith('2026-01-01T01:00:00')
    # Explicit -o follows the --overwrite rule; the default table is rewritten.
    assert main(['summary', str(out), '-o', str(out / fleet.SUMMARY_NAME)]) == 2
    assert main(['summary', str(out)]) == 0
    assert main(['summary', str(tmp_path / 'wt01')]) == 2


def test_a_dask_cluster_gives_the_local_results(tmp_path, turbines, capsys, monkeypatch):
    import distributed                     # the [fleet] extra: make test installs it
    local, remote = tmp_path / 'local', tmp_path / 'remote'
    assert main(['replay', *map(str, turbines), '-o', str(local), '--workers', '1',
                 '--tables']) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None) as cluster:
        assert main(['replay', *map(str, turbines), '-o', str(remote), '--scheduler',
                     cluster.scheduler_address, '--tables']) == 0
    assert '3 done, 0 skipped' in capsys.readouterr().err
    for name in ('a_late', 'b_early', 'c'):
        assert _damage(remote / f'{name}_damage.json') == _damage(local / f'{name}_damage.json')
        assert (remote / f'{name}_wrenches.csv').read_text() \
            == (local / f'{name}_wrenches.csv').read_text()
    # No scheduler there: one line, exit 2 (after the connect timeout, shortened here).
    monkeypatch.setattr(fleet, 'CONNECT_TIMEOUT_S', 2)
    assert main(['replay', *map(str, turbines), '-o', str(tmp_path / 'none'), '--scheduler',
                 'tcp://127.0.0.1:1']) == 2
    assert 'no Dask scheduler at tcp://127.0.0.1:1' in capsys.readouterr().err


def test_one_progress_bar_for_the_whole_run_on_a_terminal(tmp_path, turbines):
    controller, terminal = pty.openpty()           # stderr a terminal, as for a user
    proc = subprocess.Popen([sys.executable, '-m', 'tdirb_ros.cli', 'replay',
                             *map(str, turbines), '-o', str(tmp_path / 'out'),
                             '--workers', '1'], stderr=terminal)
    os.close(terminal)
    chunks = []
    while True:
        try:
            chunk = os.read(controller, 4096)
        except OSError:                            # the child closed its end
            break
        if not chunk:
            break
        chunks.append(chunk)
    assert proc.wait(timeout=60) == 0
    err = b''.join(chunks).decode()
    assert err.count('] 0/3 bags') == 1 and err.count('] 3/3 bags') == 1
    assert all(f'done {bag.resolve()}:' in err for bag in turbines)


def test_a_life_summary_without_the_replay_record_is_named_with_the_fix(tmp_path, turbines,
                                                                        capsys):
    out = tmp_path / 'out'
    assert main(['replay', *map(str, turbines), '-o', str(out), '--workers', '1']) == 0
    old = out / 'c_life.json'
    data = json.loads(old.read_text())
    del data['replay']                              # as an older tdirb_ros wrote it
    old.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(['summary', str(out)]) == 2
    err = capsys.readouterr().err
    assert str(old) in err and 'without the replay record' in err and '--overwrite' in err
