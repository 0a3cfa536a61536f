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

"""Nothing lost, nothing surprising: outputs never cost input data; bad files get one line."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tdirb_ros.cli import main
from tools.bagtools import paper_axial_sweep, write_bag

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / 'bags' / 'paper_axial_sweep'


def _files(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob('*'))
            if p.is_file()}


@pytest.fixture
def small_bag(tmp_path):
    bag = tmp_path / 'data' / 'in'
    bag.parent.mkdir()
    write_bag(bag, paper_axial_sweep()[:5])
    (tmp_path / 'data' / 'notes.txt').write_text('field notes')
    return bag


def test_replay_refuses_a_target_that_holds_the_input_even_with_overwrite(small_bag, capsys):
    before = _files(small_bag.parent)
    assert main(['replay', str(small_bag), '-o', str(small_bag.parent), '--overwrite']) == 2
    assert 'would contain the input' in capsys.readouterr().err
    assert main(['replay', str(small_bag), '-o', str(small_bag / 'out'), '--overwrite']) == 2
    assert 'inside the input' in capsys.readouterr().err
    assert _files(small_bag.parent) == before


def test_replay_overwrites_only_a_bag_it_wrote(small_bag, tmp_path, capsys):
    other = tmp_path / 'other'
    other.mkdir()
    (other / 'thesis.tex').write_text('years of work')
    assert main(['replay', str(small_bag), '-o', str(other), '--overwrite']) == 2
    assert 'not a bag written by tdirb replay' in capsys.readouterr().err
    assert (other / 'thesis.tex').read_text() == 'years of work'
    out = tmp_path / 'out'
    assert main(['replay', str(small_bag), '-o', str(out)]) == 0
    assert main(['replay', str(small_bag), '-o', str(out), '--overwrite']) == 0


def test_replay_reads_a_single_mcap_file(tmp_path, capsys):
    assert main(['replay', str(BUNDLED / 'paper_axial_sweep.mcap'), '-o',
                 str(tmp_path / 'out')]) == 0
    assert '880 wrenches read, 880 solved' in capsys.readouterr().err


def test_batch_never_replaces_its_input_and_asks_before_replacing(tmp_path, capsys):
    cases = tmp_path / 'c.csv'
    cases.write_text('fx,fz\n1090e3,350e3\n')
    assert main(['batch', str(cases), '-o', str(cases)]) == 2
    assert 'is the input' in capsys.readouterr().err
    assert cases.read_text() == 'fx,fz\n1090e3,350e3\n'
    out = tmp_path / 'o.csv'
    assert main(['batch', str(cases), '-o', str(out)]) == 0
    assert main(['batch', str(cases), '-o', str(out)]) == 2
    assert 'use --overwrite' in capsys.readouterr().err
    assert main(['batch', str(cases), '-o', str(out), '--overwrite']) == 0
    (tmp_path / 'd.csv').mkdir()
    assert main(['batch', str(cases), '-o', str(tmp_path / 'd.csv')]) == 2
    assert 'is a directory' in capsys.readouterr().err


def _stop_midway(args, tmp_path, signum, wait_for):
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, '-m', 'tdirb_ros.cli', *args], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while not wait_for() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGHUP])
def test_a_stopped_batch_leaves_no_temporaries(tmp_path, signum):
    rng = np.random.default_rng(3)
    rows = ['fx,fy,fz,mx,my'] + [','.join(f'{v:.0f}' for v in (
        rng.uniform(2e5, 1.4e6), rng.uniform(-3e5, 3e5), rng.uniform(-8e5, 8e5),
        rng.uniform(-3e5, 3e5), rng.uniform(-3e5, 3e5))) for _ in range(4000)]
    (tmp_path / 'c.csv').write_text('\n'.join(rows) + '\n')
    code, err = _stop_midway(['batch', 'c.csv', '-o', 'o.csv'], tmp_path, signum,
                             lambda: list(tmp_path.glob('.o.csv.*.partial')))
    assert code == 130 and 'interrupted' in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['c.csv']


def test_a_stopped_replay_leaves_no_temporaries(tmp_path):
    write_bag(tmp_path / 'in', paper_axial_sweep(seconds_per_step=4.0))
    code, err = _stop_midway(['replay', 'in', '-o', 'out'], tmp_path, signal.SIGTERM,
                             lambda: list(tmp_path.glob('.out.tmp-*')))
    assert code == 130 and 'interrupted' in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['in']


def test_bad_files_get_one_line_and_exit_2(tmp_path, capsys):
    latin = tmp_path / 'latin.csv'
    latin.write_bytes('fx,fz\n1e6,3\xe9\n'.encode('latin-1'))
    binary = tmp_path / 'bin.yaml'
    binary.write_bytes(bytes(range(256)))
    truncated = tmp_path / 'truncated'
    write_bag(truncated, paper_axial_sweep()[:50])
    data = next(truncated.glob('*.mcap'))
    data.write_bytes(data.read_bytes()[:data.stat().st_size // 2])
    for args, words in ((['batch', str(latin), '-o', str(tmp_path / 'o.csv')], 'not UTF-8'),
                        (['solve', '--config', str(binary)], 'not a text file'),
                        (['play', str(truncated), '--wait-for-subscribers', '0'],
                         'cannot open bag')):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err


def test_an_excel_csv_with_a_byte_order_mark_reads(tmp_path, capsys):
    cases = tmp_path / 'excel.csv'
    cases.write_bytes(b'\xef\xbb\xbffx,fz\r\n1090e3,350e3\r\n')
    assert main(['batch', str(cases), '-o', str(tmp_path / 'o.csv')]) == 0


def test_cli_habits(tmp_path, capsys):
    # Negative loads with an exponent are values; every float Python reads is a number.
    assert main(['solve', '--fx', '1090e3', '--fz', '-350e3', '--tilt-x', '0', '--tilt-y',
                 '0']) == 0
    assert main(['solve', '--fx', '1e5', '--set', 'youngs_modulus_pa=208e9']) == 0
    config = tmp_path / 'b.yaml'
    config.write_text('youngs_modulus_pa: 2.1e11\n')
    assert main(['solve', '--fx', '1e5', '--config', str(config)]) == 0
    config.write_text('slices: 30\nslices: 40\n')
    assert main(['solve', '--fx', '1e5', '--config', str(config)]) == 2
    assert "key 'slices' is given twice" in capsys.readouterr().err
    capsys.readouterr()
    # One rule for --max-iterations; --slices needs --json.
    assert main(['solve', '--fx', '1e5', '--max-iterations', '0']) == 2
    assert '--max-iterations' in capsys.readouterr().err
    assert main(['solve', '--fx', '1e5', '--slices']) == 2
    assert '--json' in capsys.readouterr().err


def test_the_readme_batch_example_ships_and_runs(tmp_path):
    assert 'tdirb batch examples/cases.csv' in (ROOT / 'README.md').read_text()
    assert main(['batch', str(ROOT / 'examples' / 'cases.csv'), '-o',
                 str(tmp_path / 'o.csv')]) == 0
