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
Many bags on many cores: ``tdirb replay BAG [BAG ...] -o OUTDIR --workers N``, ``tdirb summary``.

The bags of one turbine (one input directory) are replayed one after another in the order of
their start times, the damage state handed from each to the next; different turbines run in
parallel worker processes. Each output is complete or absent (as in a single replay); a bag
whose output, life summary and damage state all exist is skipped on a re-run, its damage state
continuing the chain.
"""

from __future__ import annotations

from concurrent.futures import as_completed, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
import csv
from dataclasses import dataclass
from datetime import datetime, timezone
import json
import math
import multiprocessing
from pathlib import Path
import signal
from typing import Callable, Dict, List, Optional

from rosbags.rosbag2 import Reader

from .atomic import atomic_path
from .bag_replay import replay, ReplayError, turbine_of, written_by_replay
from .damage import life_summary_files, load_state, save_state, StateFileError, \
    write_life_summary

# How long to wait for the scheduler of --scheduler before giving up.
CONNECT_TIMEOUT_S = 30


@dataclass(frozen=True)
class BagJob:
    """One input bag and where its outputs go."""

    bag: Path
    output: Path
    turbine: str                      # the input's directory: bags of one turbine share it

    @property
    def state_file(self) -> Path:
        """Return where the damage state after this bag goes (the next bag starts from it)."""
        return self.output.with_name(self.output.name + '_damage.json')

    @property
    def table(self) -> Path:
        """Return where the bag's one-row-per-wrench CSV goes (with ``tables``)."""
        return self.output.with_name(self.output.name + '_wrenches.csv')

    def complete(self, tables: bool) -> bool:
        """Whether every output of this bag exists (the damage state is written last)."""
        return (written_by_replay(self.output) and self.state_file.exists()
                and all(p.exists() for p in life_summary_files(self.output))
                and (not tables or self.table.exists()))


@dataclass
class BagReport:
    """What happened to one bag: ``done``, ``skipped`` (complete already) or ``failed``."""

    bag: Path
    outcome: str
    text: str
    wrenches_failed: int = 0


def plan(inputs: List[Path], outdir: Path) -> List[List[BagJob]]:
    """Group the bags by turbine, each group in start-time order; refuse clashing names."""
    seen: Dict[str, Path] = {}
    for bag in inputs:
        if bag.name in seen:
            raise ReplayError(f'two input bags named {bag.name!r} ({seen[bag.name]} and {bag}): '
                              'their outputs would clash in one OUTDIR')
        seen[bag.name] = bag
    groups: Dict[str, List[BagJob]] = {}
    for bag in inputs:
        turbine = str(turbine_of(bag))
        groups.setdefault(turbine, []).append(BagJob(bag, outdir / bag.name, turbine))
    return [sorted(jobs, key=lambda job: (_start_ns(job.bag), job.bag.name))
            for jobs in groups.values()]


def _start_ns(bag: Path) -> float:
    try:
        with Reader(bag) as reader:
            return reader.start_time
    except Exception:            # unreadable: sorted last; its replay reports why
        return math.inf


def replay_group(jobs: List[BagJob], model, settings, overwrite: bool, tables: bool,
                 options: dict) -> List[BagReport]:
    """Replay one turbine's bags in order, handing on the damage state; never raises."""
    reports, state = [], None
    for job in jobs:
        if not overwrite and job.complete(tables):
            try:
                state, _ = load_state(job.state_file, model, settings)
            except StateFileError as err:
                reports.append(BagReport(job.bag, 'failed', str(err)))
                continue
            reports.append(BagReport(job.bag, 'skipped', f'complete in {job.output}'))
            continue
        # An incomplete earlier output of this tool (a run stopped midway) is redone.
        redo = overwrite or written_by_replay(job.output)
        try:
            summary = replay(job.bag, job.output, model, settings, overwrite=redo,
                             damage_state=state, table=job.table if tables else None,
                             **options)
            write_life_summary(life_summary_files(job.output), summary.life,
                               summary.record(job.bag))
            save_state(job.state_file, summary.life.state)
        except (ReplayError, OSError) as err:
            note = ' (the next bags of this turbine continue from the damage before it)' \
                if job is not jobs[-1] else ''
            reports.append(BagReport(job.bag, 'failed', f'{err}{note}'))
            continue
        state = summary.life.state
        reports.append(BagReport(job.bag, 'done', f'{summary.line()}; damage '
                                 f'{state.damage:.4g}', summary.failed))
    return reports


def _worker_start() -> None:
    # A stop of the run stops each worker's current bag cleanly (its temporaries removed).
    signal.signal(signal.SIGTERM, _stop)


def _stop(signum, frame):
    raise KeyboardInterrupt


def replay_fleet(groups: List[List[BagJob]], model, settings, *, workers: int,
                 overwrite: bool = False, tables: bool = False, options: Optional[dict] = None,
                 report: Callable[[BagReport], None] = lambda r: None) -> List[BagReport]:
    """
    Replay every group, ``workers`` groups at a time; return one report per input bag.

    A worker process that dies breaks the pool: each group it broke is tried once more, alone
    in a fresh worker; a group whose worker dies again has each bag reported done (if its
    outputs are complete) or failed, never missing.
    """
    options = options or {}
    reports: List[BagReport] = []

    def add(items):
        for item in items:
            reports.append(item)
            report(item)
    if workers <= 1 or len(groups) == 1:
        for jobs in groups:
            add(replay_group(jobs, model, settings, overwrite, tables, options))
        return reports
    # A dead worker breaks the whole pool, and with it the groups of the other workers: each
    # group it broke gets one more try, alone in a fresh worker process (so that a group that
    # kills its worker again takes no other along); its complete bags are then skipped.
    broken = _run_pool(groups, model, settings, workers, overwrite, tables, options, add,
                       last=False)
    for jobs in broken:
        _run_pool([jobs], model, settings, 1, overwrite, tables, options, add, last=True)
    return reports


def _run_pool(groups, model, settings, workers, overwrite, tables, options, add, last):
    """Replay ``groups`` in a fresh pool; return those a dead worker broke (reported if last)."""
    # spawn: each worker a fresh interpreter, no lock inherited from a parent's threads.
    pool = ProcessPoolExecutor(min(workers, len(groups)), initializer=_worker_start,
                               mp_context=multiprocessing.get_context('spawn'))
    broken = []
    try:
        futures = {pool.submit(replay_group, jobs, model, settings, overwrite, tables,
                               options): jobs for jobs in groups}
        for future in as_completed(futures):
            try:
                add(future.result())
            except BrokenProcessPool:
                if not last:
                    broken.append(futures[future])
                    continue
                add(_lost(futures[future], tables, 'its worker process died, twice'))
    except BaseException:
        for child in multiprocessing.active_children():
            child.terminate()                  # SIGTERM: each removes its temporaries
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown()
    return broken


def _lost(jobs: List[BagJob], tables: bool, why: str) -> List[BagReport]:
    """Report each bag of a group whose worker was lost: done if complete, else failed."""
    return [BagReport(job.bag, 'done', f'complete in {job.output} (its worker was lost after '
                      'it)') if job.complete(tables) else
            BagReport(job.bag, 'failed', f'{why} (a re-run redoes it)') for job in jobs]


def distributed_module():
    """Return ``dask.distributed``'s package, or raise ReplayError saying how to install it."""
    try:
        import distributed
    except ImportError as err:
        raise ReplayError('--scheduler needs Dask: pip install "tdirb_ros[fleet]"') from err
    return distributed


def replay_on_cluster(groups: List[List[BagJob]], model, settings, *, scheduler: str,
                      overwrite: bool = False, tables: bool = False,
                      options: Optional[dict] = None,
                      report: Callable[[BagReport], None] = lambda r: None) -> List[BagReport]:
    """
    Replay every group as one task on the Dask distributed cluster at ``scheduler``.

    The same work as :func:`replay_fleet`, one group (turbine) per task, so the damage chain
    stays in one place. Every path must be one that every worker sees (a shared file system).
    A task that fails (its worker died more often than the cluster retries it) costs only its
    group: each of its bags is reported done (if complete) or failed, never missing.
    """
    distributed = distributed_module()
    options = options or {}
    reports: List[BagReport] = []
    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as err:
        raise ReplayError(f'no Dask scheduler at {scheduler}: {err}') from err
    with client:
        futures = {client.submit(replay_group, jobs, model, settings, overwrite, tables,
                                 options, pure=False): jobs for jobs in groups}
        try:
            _gather(distributed, futures, tables, reports, report)
        except BaseException:
            # A stop cancels what has not started; a group running on the cluster finishes
            # there (each output appears complete or not at all) and a re-run skips it.
            client.cancel(list(futures))
            raise
    return reports


def _gather(distributed, futures, tables, reports, report) -> None:
    """Collect the cluster's group reports as they finish (see :func:`replay_on_cluster`)."""
    for future in distributed.as_completed(futures):
        try:
            items = future.result()
        except Exception as err:                 # the task's own error, or KilledWorker
            items = _lost(futures[future], tables, f'its cluster task failed: {err}')
        for item in items:
            reports.append(item)
            report(item)


SUMMARY_NAME = 'fleet_summary.csv'
SUMMARY_COLUMNS = ('scope', 'turbine', 'bag', 'first_utc', 'last_utc', 'span_h',
                   'wrenches_read', 'wrenches_solved', 'wrenches_failed', 'max_p_max_pa',
                   'min_S0', 'damage', 'damage_cumulative', 'unmonitored_s')


def summarize(outdir: Path) -> List[dict]:
    """
    Return one SUMMARY_COLUMNS row per replayed bag under ``outdir`` and one per turbine.

    Read from each ``<bag>_life.json``; a turbine's bags are ordered by their first stamp and
    the per-bag damage and unmonitored time are the differences of the cumulative values.
    """
    bags: Dict[str, List[dict]] = {}
    for path in sorted(Path(outdir).glob('*_life.json')):
        try:
            data = json.loads(path.read_text(encoding='utf-8'))
            if isinstance(data, dict) and 'cumulative' in data and 'replay' not in data:
                raise ReplayError(f'{path}: a life summary without the replay record (written '
                                  'by an older tdirb_ros or by the node): re-run tdirb replay '
                                  'for that bag with --overwrite, or move the file out of '
                                  f'{outdir}')
            run, cumulative = data['replay'], data['cumulative']
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ReplayError(f'{path}: not a life summary of tdirb replay ({err})') from err
        bags.setdefault(run['turbine_dir'], []).append(
            {'run': run, 'cumulative': cumulative, 'bag': path.name[:-len('_life.json')]})
    rows = []
    for _, items in sorted(bags.items()):
        turbine = items[0]['run']['turbine']
        items.sort(key=lambda item: item['run']['first_stamp_s'] or math.inf)
        damage = unmonitored = 0.0
        for item in items:
            run, cumulative = item['run'], item['cumulative']
            rows.append(_summary_row('bag', turbine, item['bag'], [run],
                                     cumulative['damage'] - damage, cumulative['damage'],
                                     cumulative['unmonitored_s'] - unmonitored))
            damage, unmonitored = cumulative['damage'], cumulative['unmonitored_s']
        rows.append(_summary_row('turbine', turbine, '', [item['run'] for item in items],
                                 None, damage, None))
    return rows


def _summary_row(scope, turbine, bag, runs, damage, cumulative, unmonitored) -> dict:
    def extreme(pick, key):
        values = [run[key] for run in runs if run[key] is not None]
        return pick(values) if values else None
    first, last = extreme(min, 'first_stamp_s'), extreme(max, 'last_stamp_s')
    row = {'scope': scope, 'turbine': turbine, 'bag': bag,
           'first_utc': _utc(first), 'last_utc': _utc(last),
           'span_h': None if first is None else (last - first) / 3600.0,
           'max_p_max_pa': extreme(max, 'max_p_max_pa'), 'min_S0': extreme(min, 'min_S0'),
           'damage': damage, 'damage_cumulative': cumulative, 'unmonitored_s': unmonitored}
    for key in ('wrenches_read', 'wrenches_solved', 'wrenches_failed'):
        row[key] = sum(run[key] for run in runs)
    return row


def _utc(seconds: Optional[float]) -> Optional[str]:
    if seconds is None:
        return None
    return datetime.fromtimestamp(seconds, timezone.utc).isoformat(timespec='seconds')


def write_summary(path: Path, rows: List[dict]) -> None:
    """Write the fleet table (SUMMARY_COLUMNS, empty cells for none), atomically."""
    with atomic_path(path) as tmp, open(tmp, 'w', newline='', encoding='utf-8') as out:
        writer = csv.DictWriter(out, SUMMARY_COLUMNS)
        writer.writeheader()
        writer.writerows({k: ('' if v is None else v) for k, v in row.items()} for row in rows)
