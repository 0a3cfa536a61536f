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
Load-case tables: the batch and duty CSV files, their summary rows and the duty-cycle rating.

Used by ``tdirb batch`` and ``tdirb duty``; a bad file or row raises :class:`TableError` with
``file:line: what``.
"""

from __future__ import annotations

import csv
from datetime import datetime, timezone
import json
import math
import os
from pathlib import Path
from typing import Iterator, Optional

from .atomic import atomic_path
from .core import BearingModel, InputError, LoadCase, SolveResult
from .core.bearing_types import MOST_ROWS
from .core.checks import number_problem
from .core.life import LifeModel, LifeResult


class TableError(ValueError):
    """A load-case table that cannot be read or rated: one line, naming file and line."""


CASE_COLUMNS = ('fx', 'fy', 'fz', 'mx', 'my', 'x', 'y', 'z', 'tilt_x', 'tilt_y')
# The displacement columns [m, rad]: a value prescribes that DOF, an empty cell leaves it free.
PRESCRIBED_COLUMNS = ('x', 'y', 'z', 'tilt_x', 'tilt_y')
OPTIONAL_COLUMNS = ('stamp',)
# The batch summary, SI with the unit in each name (angles in rad, as in the JSON).
DISPLACEMENT_COLUMNS = ('x_m', 'y_m', 'z_m', 'tilt_x_rad', 'tilt_y_rad')
LOAD_COLUMNS = ('fx_n', 'fy_n', 'fz_n', 'mx_nm', 'my_nm')
ROW_COLUMNS = ('max_load_n', 'max_load_azimuth_rad', 'max_flange_load_n', 'max_pressure_pa',
               'loaded_rollers', 'non_contact_arc_rad')
# Every row's columns, for every bearing type (a one-row bearing leaves row 2 empty).
EVERY_ROW_COLUMNS = tuple(f'row{k}_{c}' for k in range(1, MOST_ROWS + 1) for c in ROW_COLUMNS)
SUMMARY_COLUMNS = (
    ('case', 'stamp', 'converged', 'status', 'iterations', 'evaluations', 'residual')
    + DISPLACEMENT_COLUMNS + LOAD_COLUMNS + EVERY_ROW_COLUMNS + ('error',))


class _Case:
    __slots__ = ('index', 'line', 'stamp', 'case', 'error', 'row')

    def __init__(self, index, line, stamp=None, case=None, error=None, row=None):
        self.index, self.line, self.stamp, self.case, self.error = index, line, stamp, case, error
        self.row = row or {}


def read_cases(path: Path, keep_going: bool, extra=()) -> Iterator[_Case]:
    """
    Yield the cases of a batch CSV, one per data row, with its file line number.

    Raises :class:`TableError` (``file:line: ...``) on a bad row unless ``keep_going``, in
    which case the row is yielded with ``error`` set.
    """
    try:
        handle = open(path, newline='', encoding='utf-8-sig')    # an Excel BOM is no column
    except OSError as err:
        raise TableError(f'cannot read {path}: {err.strerror}') from err
    try:
        with handle:
            yield from _cases(path, handle, keep_going, tuple(extra))
    except UnicodeDecodeError as err:
        raise TableError(f'{path}: not UTF-8 text (byte {err.start} of the file); save it as '
                         'UTF-8 CSV') from err


def _cases(path, handle, keep_going, extra=()):
    """Yield the cases of an open CSV (see :func:`read_cases`)."""
    reader = csv.DictReader(handle)
    if reader.fieldnames is None:
        raise TableError(f'{path}: empty file (expected a header with '
                         f'{", ".join(CASE_COLUMNS)})')
    header = [h.strip() for h in reader.fieldnames]
    allowed = CASE_COLUMNS + OPTIONAL_COLUMNS + extra
    unknown = [h for h in header if h not in allowed]
    if unknown:
        raise TableError(f'{path}:1: unknown column {unknown[0]!r} (allowed: '
                         f'{", ".join(allowed)})')
    reader.fieldnames = header
    for index, row in enumerate(reader):
        line = reader.line_num
        try:
            yield _Case(index, line, row.get('stamp'), _parse_row(row),
                        row={k: row.get(k) for k in extra})
        except (ValueError, InputError) as err:
            message = f'{path}:{line}: {err}'
            if not keep_going:
                raise TableError(message) from err
            yield _Case(index, line, row.get('stamp'), error=message)


def _parse_row(row) -> LoadCase:
    values = {}
    if None in row:
        raise ValueError('more cells than header columns')
    for name in CASE_COLUMNS:
        text = (row.get(name) or '').strip()
        if text == '':
            if name in PRESCRIBED_COLUMNS or name not in row:
                values[name] = None if name in PRESCRIBED_COLUMNS else 0.0
                continue
            raise ValueError(f'empty {name} cell (write 0 for no load)')
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f'{name} is not a number: {text!r}') from None
        if not math.isfinite(value):
            raise ValueError(f'{name} is not finite: {text!r}')
        values[name] = value
    return LoadCase.from_components(**values)


LIFE_COLUMNS = ('L10r_mrev', 'L10r_no_edge_mrev', 'L10rh_h', 'damage_rate_per_h', 'S0',
                'p_max_pa', 'eq60_valid')


def life_row(life: LifeResult) -> dict:
    """Return the batch CSV's life columns of one case ('inf' for an infinite life)."""
    values = (life.L10r_Mrev, life.L10r_no_edge_Mrev, life.L10rh_h, life.damage_rate_per_h,
              life.S0, life.p_max_pa, life.eq60_valid)
    return {k: (v if isinstance(v, bool) else repr(float(v))) for k, v in zip(LIFE_COLUMNS,
                                                                              values)}


def summary_row(index: int, stamp, result: Optional[SolveResult], error: str = '') -> dict:
    """One CSV summary row (SI) for a solved case, or an error record."""
    row = dict.fromkeys(SUMMARY_COLUMNS, '')
    row.update(case=index, stamp=stamp or '', error=error)
    if result is None:
        row.update(converged=False, status='input_error')
        return row
    row.update(converged=result.converged, status=str(result.status),
               iterations=result.iterations, evaluations=f'{result.evaluations:.2f}',
               residual=f'{result.residual:.3e}')
    for k, v in zip(DISPLACEMENT_COLUMNS, result.displacement):
        row[k] = repr(float(v))
    for k, v in zip(LOAD_COLUMNS, result.load):
        row[k] = repr(float(v))
    row.update(_row_values(result))
    return row


def _row_values(result: SolveResult) -> dict:
    out = {}
    for r in result.rows:
        values = (r.max_load, r.max_load_azimuth, r.max_flange_load, r.max_pressure,
                  r.loaded_rollers, r.non_contact_arc)
        for column, value in zip(ROW_COLUMNS, values):
            out[f'row{r.row}_{column}'] = value if isinstance(value, int) else repr(value)
    return out


# One tidy row per wrench of a replayed stream (SI, angles in rad like every machine value).
STREAM_COLUMNS = (
    ('stamp_s', 'time_utc', 'namespace', 'frame_id') + LOAD_COLUMNS
    + ('tilt_source', 'tilt_x_rad', 'tilt_y_rad', 'converged', 'status', 'level')
    + EVERY_ROW_COLUMNS + LIFE_COLUMNS
    + ('damage_cumulative', 'error'))


def stream_row(outcome, namespace: str, level: str, message: str) -> dict:
    """
    One STREAM_COLUMNS row for a monitor outcome (see monitor.Outcome).

    ``level`` and ``message`` are those of the wrench's worst diagnostic status; the message
    goes into ``error`` when the wrench has no converged result.
    """
    wrench, result = outcome.wrench, outcome.result
    row = dict.fromkeys(STREAM_COLUMNS, '')
    seconds, nanoseconds = divmod(wrench.stamp_ns, 1_000_000_000)
    # Stamp written exactly: a float of epoch seconds rounds to about 0.1 µs.
    row.update(stamp_s=f'{seconds}.{nanoseconds:09d}',
               time_utc=datetime.fromtimestamp(seconds, timezone.utc).replace(
                   microsecond=nanoseconds // 1000).isoformat(),
               namespace=namespace, frame_id=wrench.frame_id,
               tilt_source=outcome.tilt_source, level=level, converged=False,
               damage_cumulative=repr(float(outcome.damage)))
    if not wrench.error:
        row.update({k: repr(float(v)) for k, v in zip(LOAD_COLUMNS, wrench.loads)})
    if result is None:
        row.update(status='input_error', error=message)
        return row
    row.update(converged=result.converged, status=str(result.status),
               tilt_x_rad=repr(float(result.displacement[3])),
               tilt_y_rad=repr(float(result.displacement[4])), **_row_values(result))
    if outcome.life is not None:
        row.update(life_row(outcome.life))
    if not result.converged:
        row['error'] = message
    return row


DUTY_SHARES = ('time_share', 'hours', 'revolutions', 'rpm')
DUTY_COLUMNS = ('case', 'stamp', 'converged', 'status', 'share_of_revolutions', 'rpm',
                'L10r_Mrev', 'L10r_no_edge_Mrev', 'S0', 'p_max_pa', 'damage_share')


def duty_cycle(model: BearingModel, cases, speed_rpm: float, options) -> dict:
    """
    Rate a duty cycle: each case a state held for a share, combined by Miner's rule.

    Shares come as revolutions, or as hours or a time share at a speed (``rpm`` column, or
    ``speed_rpm``). 1 / L10r = sum u_i / L10r_i over the shares of revolutions u_i; the
    damage share of a case is u_i / L10r_i over that sum. Returns the cases and the totals.
    """
    life = LifeModel(model)
    rows, state = [], None
    for item in cases:
        extras = {k: (v or '').strip() for k, v in item.row.items()}
        given = [k for k in ('time_share', 'hours', 'revolutions') if extras.get(k)]
        if len(given) != 1:
            raise TableError(f'line {item.line}: give exactly one of time_share, hours, '
                             f'revolutions (found {", ".join(given) or "none"})')
        try:
            amount = float(extras[given[0]])
            rpm = float(extras['rpm']) if extras.get('rpm') else speed_rpm
        except ValueError as err:
            raise TableError(f'line {item.line}: {err}') from err
        for name, value in ((given[0], amount), ('rpm', rpm)):
            problem = number_problem(name, value, '', 0.0, 1e12)
            if problem:
                raise TableError(f'line {item.line}: {problem}')
        result = model.solve(item.case, start=state, options=options)
        state = result.state if result.converged else None
        # Time in minutes (hours) or in the time-share unit; revolutions follow at rpm.
        minutes = {'hours': 60.0 * amount, 'time_share': amount}.get(given[0])
        revolutions = amount if minutes is None else minutes * rpm
        rows.append({'item': item, 'result': result, 'life': life.evaluate(result, rpm),
                     'revolutions': revolutions, 'rpm': rpm, 'minutes': minutes,
                     'kind': given[0]})
    if len({r['kind'] for r in rows}) > 1:
        raise TableError('give the shares of one kind in every row (time_share, hours or '
                         'revolutions), not a mix')
    total_rev = sum(r['revolutions'] for r in rows)
    if not rows or total_rev <= 0.0:
        raise TableError('the duty cycle has no revolutions')
    rate = 0.0
    for r in rows:
        r['share'] = r['revolutions'] / total_rev
        r['damage'] = 0.0 if math.isinf(r['life'].L10r_Mrev) else \
            r['share'] / r['life'].L10r_Mrev
        rate += r['damage']
    for r in rows:
        r['damage_share'] = r['damage'] / rate if rate > 0.0 else 0.0
    l10r = math.inf if rate == 0.0 else 1.0 / rate
    timed = rows[0]['minutes'] is not None
    mean_rpm = total_rev / sum(r['minutes'] for r in rows) if timed else None
    l10rh = None if not mean_rpm or math.isinf(l10r) else 1e6 * l10r / (60.0 * mean_rpm)
    return {'cases': rows, 'L10r_Mrev': l10r, 'L10rh_h': l10rh, 'mean_rpm': mean_rpm,
            'C_r_N': life.ratings.C_r, 'C_r_source': life.ratings.C_r_source}


def write_duty(path: Path, records, total, overwrite: bool) -> None:
    suffix = path.suffix.lower()
    if suffix not in ('.csv', '.json'):
        raise TableError(f'duty output must end in .csv or .json, not {path.name!r}')
    if path.exists() and not overwrite:
        raise TableError(f'output {path} exists (use --overwrite to replace it)')
    with atomic_path(path) as tmp, open(tmp, 'w', newline='') as out:
        if suffix == '.json':
            clean = [{k: (None if isinstance(v, float) and math.isinf(v) else v)
                      for k, v in rec.items()} for rec in records]
            json.dump({'cases': clean, **{k: (None if isinstance(v, float) and math.isinf(v)
                                              else v) for k, v in total.items()}}, out, indent=1)
        else:
            writer = csv.DictWriter(out, DUTY_COLUMNS)
            writer.writeheader()
            writer.writerows(records)
        out.flush()
        os.fsync(out.fileno())


TABLE_SUFFIXES = ('.csv', '.parquet')
# Parquet types by column name (CSV is text); the rest are float64.
TEXT_COLUMNS = frozenset(('time_utc', 'namespace', 'frame_id', 'tilt_source', 'status',
                          'level', 'error', 'stamp'))
BOOL_COLUMNS = frozenset(('converged', 'eq60_valid'))
INT_COLUMNS = frozenset(('case', 'iterations'))
PARQUET_BATCH_ROWS = 4096        # rows held in memory between Parquet row groups


def parquet_module():
    """Return ``pyarrow.parquet``, or raise TableError saying how to install it."""
    try:
        import pyarrow.parquet as parquet
    except ImportError as err:
        raise TableError('a .parquet table needs pyarrow: pip install "tdirb_ros[parquet]" '
                         '(or write .csv)') from err
    return parquet


def _as_bool(cell) -> bool:
    return cell is True or cell == 'True'


def _cast(name: str):
    """Return the Python type a Parquet cell of column ``name`` is converted with."""
    if name in TEXT_COLUMNS:
        return str
    if name in BOOL_COLUMNS:
        return _as_bool
    return int if name in INT_COLUMNS or name.endswith('loaded_rollers') else float


class RowTable:
    """
    Rows of ``columns`` into ``path`` as CSV, or as Parquet when ``kind`` is '.parquet'.

    Parquet columns are typed from their names: text, bool, int64 for counts, float64 for the
    rest (stamp_s too: exact to about 0.2 µs; the CSV keeps every nanosecond).
    """

    def __init__(self, path: Path, kind: str, columns=STREAM_COLUMNS):
        self._path, self._rows, self._columns = path, [], columns
        self._csv = self._writer = None
        if kind == '.parquet':
            parquet = parquet_module()
            import pyarrow as pa
            arrow = {str: pa.string(), _as_bool: pa.bool_(), int: pa.int64(),
                     float: pa.float64()}
            self._casts = {name: _cast(name) for name in columns}
            self._schema = pa.schema([(name, arrow[self._casts[name]]) for name in columns])
            self._table = pa.table
            self._writer = parquet.ParquetWriter(str(path), self._schema)
        else:
            self._handle = open(path, 'w', newline='', encoding='utf-8')
            self._csv = csv.DictWriter(self._handle, columns)
            self._csv.writeheader()

    def write(self, row: dict) -> None:
        """Add one row (a dict of the columns, cells as :func:`stream_row` makes them)."""
        if self._csv is not None:
            self._csv.writerow(row)
            return
        self._rows.append(row)
        if len(self._rows) >= PARQUET_BATCH_ROWS:
            self._flush()

    def _flush(self):
        if not self._rows:
            return
        columns = {}
        for name, cast in self._casts.items():
            cells = (row.get(name, '') for row in self._rows)     # missing: empty, as in CSV
            columns[name] = [None if cell == '' else cast(cell) for cell in cells]
        self._writer.write_table(self._table(columns, schema=self._schema))
        self._rows = []

    def close(self) -> None:
        """Write what is held and close the file (fsynced: it is renamed into place next)."""
        if self._csv is not None:
            self._handle.flush()
            os.fsync(self._handle.fileno())
            self._handle.close()
            return
        self._flush()
        self._writer.close()
        with open(self._path, 'rb+') as handle:
            os.fsync(handle.fileno())
