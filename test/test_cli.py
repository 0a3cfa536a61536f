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

"""The ``tdirb`` command line: JSON keys, tables, batch files, exit codes, bad input."""

import csv
import json
from pathlib import Path

import pytest

from tdirb_ros.cli import main

JSON_KEYS = {'converged', 'status', 'iterations', 'displacement', 'load', 'azimuth', 'rows'}
ROW_KEYS = {'row', 'inner', 'outer', 'flange', 'max_pressure', 'max_load', 'max_load_azimuth',
            'loaded_rollers', 'non_contact_rollers', 'non_contact_arc'}


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_solve_json_has_the_documented_keys(capsys):
    out = _json(capsys, ['solve', '--fx', '1090e3', '--fz', '350e3', '--tilt-x', '0',
                         '--tilt-y', '0', '--json'])
    assert JSON_KEYS <= set(out)
    assert set(out['displacement']) == {'x', 'y', 'z', 'tilt_x', 'tilt_y'}
    assert set(out['load']) == {'fx', 'fy', 'fz', 'mx', 'my'}
    assert len(out['azimuth']) == 40 and [r['row'] for r in out['rows']] == [1, 2]
    for row in out['rows']:
        assert ROW_KEYS <= set(row)
        assert len(row['outer']) == 40 and len(row['max_pressure']) == 40
    assert out['converged'] is True
    # SI: the row-1 bottom roller carries ~89.9 kN in N; My is a reaction in N m.
    assert out['rows'][0]['outer'][0] == pytest.approx(89.87e3, rel=0.005)
    assert out['load']['my'] == pytest.approx(-81.6e3, rel=0.005)


def test_free_tilt_applies_the_moment(capsys):
    out = _json(capsys, ['solve', '--fx', '1090e3', '--fz', '550e3', '--my', '246e3',
                         '--json'])
    assert out['load']['my'] == 246e3
    assert out['displacement']['tilt_y'] == pytest.approx(2e-3, rel=0.03)


def test_solve_table_is_readable(capsys):
    assert main(['solve', '--fx', '1090e3', '--fz', '650e3', '--tilt-y', '0',
                 '--tilt-x', '0']) == 0
    text = capsys.readouterr().out
    assert text.startswith('converged')
    assert 'row 1: max load 108.29 kN at 0.0 deg' in text
    assert 'My -141.9' in text and '(reaction)' in text


@pytest.mark.parametrize('argv,words', [
    (['solve', '--fx', 'nan'], ['not finite']),
    (['solve', '--fx', 'ten'], ['not a number']),
    (['solve', '--fx', '1e12'], ['fx', 'magnitude']),
    (['solve', '--set', 'frictoin=0.1'], ['unknown bearing key']),
    (['solve', '--set', 'slices=1'], ['slices = 1']),
    (['solve', '--config', '/nonexistent.yaml'], ['/nonexistent.yaml']),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    for word in words:
        assert word in err


CSV_HEADER = ('fx', 'fy', 'fz', 'mx', 'my', 'tilt_x', 'tilt_y', 'stamp')


def _write_cases(path: Path, rows, header=CSV_HEADER):
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


def test_batch_csv_and_jsonl(tmp_path, capsys):
    cases = _write_cases(tmp_path / 'cases.csv', [
        (1090e3, 0, 350e3, 0, 0, 0, 0, 't0'),
        (1090e3, 0, 650e3, 0, 0, 0, 0, 't1'),
        (1090e3, 0, 550e3, 0, 0, '', '', 't2'),      # free tilt, zero moment
    ])
    out_csv = tmp_path / 'out.csv'
    assert main(['batch', str(cases), '-o', str(out_csv)]) == 0
    rows = list(csv.DictReader(open(out_csv)))
    assert [r['stamp'] for r in rows] == ['t0', 't1', 't2']
    assert float(rows[1]['row1_max_load_n']) == pytest.approx(108.29e3, rel=0.005)
    assert rows[2]['my_nm'] == '0.0' and float(rows[2]['tilt_y_rad']) != 0.0
    out_jsonl = tmp_path / 'out.jsonl'
    assert main(['batch', str(cases), '-o', str(out_jsonl)]) == 0
    records = [json.loads(line) for line in open(out_jsonl)]
    assert len(records) == 3 and JSON_KEYS <= set(records[0])
    assert records[0]['rows'][0]['outer'][0] == pytest.approx(89.87e3, rel=0.005)


def test_batch_parquet_holds_the_csv_rows_typed(tmp_path):
    import pyarrow.parquet as parquet      # the optional extra: make test installs it
    cases = _write_cases(tmp_path / 'cases.csv', [
        (1090e3, 0, 350e3, 0, 0, 0, 0, 't0'), (1090e3, 0, 'x', 0, 0, 0, 0, 't1')])
    for suffix in ('csv', 'parquet'):
        assert main(['batch', str(cases), '-o', str(tmp_path / f'o.{suffix}'), '--life',
                     '--keep-going']) == 2
    rows = list(csv.DictReader(open(tmp_path / 'o.csv')))
    table = parquet.read_table(tmp_path / 'o.parquet').to_pylist()
    assert list(table[0]) == list(rows[0]) and len(table) == len(rows) == 2
    assert table[0]['case'] == int(rows[0]['case']) and table[0]['stamp'] == 't0'
    assert table[0]['converged'] is True and table[1]['converged'] is False
    assert table[0]['row1_max_load_n'] == float(rows[0]['row1_max_load_n'])
    assert table[0]['S0'] == float(rows[0]['S0']) and table[1]['S0'] is None
    assert 'fz is not a number' in table[1]['error']


def test_batch_bad_row_names_file_and_line(tmp_path, capsys):
    cases = _write_cases(tmp_path / 'cases.csv', [(1090e3, 0, 350e3, 0, 0, 0, 0, 'a'),
                                                  (1090e3, 0, 'nan', 0, 0, 0, 0, 'b')])
    out = tmp_path / 'out.csv'
    assert main(['batch', str(cases), '-o', str(out)]) == 2
    assert f'{cases}:3: fz is not finite' in capsys.readouterr().err
    assert not out.exists()                              # nothing half-written
    assert list(tmp_path.glob('.out.csv.*')) == []       # temporary file removed
    assert main(['batch', str(cases), '-o', str(out), '--keep-going']) == 2
    rows = list(csv.DictReader(open(out)))
    assert rows[0]['converged'] == 'True' and rows[1]['status'] == 'input_error'
    assert 'fz is not finite' in rows[1]['error']


def test_batch_refuses_unknown_columns_and_empty_files(tmp_path, capsys):
    cases = _write_cases(tmp_path / 'c.csv', [(1, 2, 3)], header=('fx', 'fz', 'torque'))
    assert main(['batch', str(cases), '-o', str(tmp_path / 'o.csv')]) == 2
    assert "unknown column 'torque'" in capsys.readouterr().err
    empty = tmp_path / 'e.csv'
    empty.write_text('')
    assert main(['batch', str(empty), '-o', str(tmp_path / 'o.csv')]) == 2
    assert 'empty file' in capsys.readouterr().err
    assert main(['batch', str(tmp_path / 'missing.csv'), '-o', str(tmp_path / 'o.csv')]) == 2


def test_batch_exit_1_when_a_case_does_not_converge(tmp_path, capsys):
    cases = _write_cases(tmp_path / 'cases.csv', [(1090e3, 0, 550e3, 0, 0, 0, 3e-3, 'x')])
    out = tmp_path / 'out.csv'
    assert main(['batch', str(cases), '-o', str(out), '--max-iterations', '1']) == 1
    assert list(csv.DictReader(open(out)))[0]['status'] == 'max_iterations'


def test_every_solve_is_time_bounded_by_default_and_says_so(capsys):
    from tdirb_ros.arguments import build_parser, CLI_MAX_SOLVE_TIME
    assert build_parser().parse_args(['solve']).max_solve_time == CLI_MAX_SOLVE_TIME > 0
    assert main(['solve', '--fx', '1090e3', '--fz', '550e3', '--tilt-x', '0', '--tilt-y',
                 '4e-3', '--max-solve-time', '1e-9', '--json']) == 1
    out = json.loads(capsys.readouterr().out)
    assert out['status'] == 'time_limit' and out['converged'] is False
    assert out['evaluations'] >= 1
    assert main(['solve', '--max-solve-time', '0']) == 2


def test_a_work_bound_ends_a_solve_saying_so(capsys):
    assert main(['solve', '--fx', '1090e3', '--fz', '550e3', '--tilt-x', '0', '--tilt-y',
                 '4e-3', '--max-solve-evaluations', '1', '--json']) == 1
    out = json.loads(capsys.readouterr().out)
    assert out['status'] == 'evaluation_limit' and out['converged'] is False
    assert out['evaluations'] > 1
    assert main(['solve', '--max-solve-evaluations', '-1']) == 2
    assert 'must be 0 (none) or more' in capsys.readouterr().err


def test_prescribed_translations_from_the_command_line_and_the_batch_csv(tmp_path, capsys):
    # The published CRB case: one roller loaded, y and tilt_x held (else no stiffness).
    assert main(['solve', '--config', 'crb_n305_example', '--fx', '1e3', '--y', '0',
                 '--tilt-x', '0', '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['prescribed'] == {'x': False, 'y': True, 'z': True, 'tilt_x': True,
                                 'tilt_y': False}
    # The one loaded roller carries Fx, to the ring tolerance of the solve (1e-6 scaled).
    assert out['rows'][0]['outer'][0] == pytest.approx(1e3, rel=1e-6)
    assert out['rows'][0]['outer'][1:] == [0.0] * 5          # as published: only the 0 deg one
    cases = tmp_path / 'cases.csv'
    cases.write_text('fx,fy,fz,x,z,tilt_x,tilt_y\n1090e3,0,0,,1.5e-4,0,0\n0,0,550e3,5e-5,,0,0\n')
    assert main(['batch', str(cases), '-o', str(tmp_path / 'out.csv')]) == 0
    with open(tmp_path / 'out.csv', newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert float(rows[0]['z_m']) == 1.5e-4 and float(rows[1]['x_m']) == 5e-5
    assert float(rows[0]['fz_n']) > 0.0          # the reaction that holds z
