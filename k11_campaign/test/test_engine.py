"""The engine with the local executor, its runs made by a run function that writes real run
folders through the project's writer (no ROS): failures are recorded with their exit code
and reason and retried once on another domain, the campaign never stops, a stopped
campaign resumes to the same tables, and the tables agree with an independent reading of
the run folders."""
import io
import math
import os
import threading
import types

import numpy as np
from campaign_testkit import WAYPOINTS, base, write_run_folder
from test_scores import expected_dx

from k11_campaign.campaign_file import campaign_from_mapping
from k11_campaign.engine import EXIT_EXCEPTION, LocalExecutor, run_campaign
from k11_campaign.generator import draw_scenario
from k11_campaign.store import STATUS_FAILED, STATUS_OK, ResultStore
from k11_core.rover.scenario import load_scenario
from k11_runner.folder import RunFolder


class FakeGraph:
    """run(spec, stdout, stderr) as k11_runner.run is called: writes the run folder of the
    spec's scenario, a pure function of (scenario seed, diagnoser); fails on purpose for
    some scenarios (by index): 1 mod 5 the first attempt (a node died), 3 mod 5 with mmae
    always (wall timeout), 4 mod 7 always (an exception)."""

    def __init__(self):
        self.calls = []

    def __call__(self, spec, stdout=None, stderr=None):
        assert os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST'
        # k11_runner.run sets signal handlers: only the main thread may
        assert threading.current_thread() is threading.main_thread()
        assert spec.force and spec.quiet and spec.wall_timeout_s == 900.0
        sc = load_scenario(spec.scenario)
        index = int(sc.name.rsplit('-', 1)[1])
        name = 'mmae' if spec.dx == (('k11_dx', 'mmae_node'),) else 'qed'
        attempt = 1 + sum(1 for c in self.calls if c[:2] == (index, name))
        self.calls.append((index, name, spec.domain_id, attempt))
        print(f'fake run {sc.name} {name}', file=stdout)
        if index % 7 == 4:
            raise RuntimeError(f'graph of {sc.name} could not start')
        if index % 5 == 1 and attempt == 1:
            return types.SimpleNamespace(exit_code=3, end_reason='node k11_dx died',
                                         folder=spec.out, wall_time_s=1.0)
        if index % 5 == 3 and name == 'mmae':
            return types.SimpleNamespace(exit_code=5, end_reason='wall timeout 900 s',
                                         folder=spec.out, wall_time_s=900.0)
        rng = np.random.default_rng([sc.seed, len(name)])
        write_run_folder(spec.out, sc, rng, diagnosers=(name,))
        return types.SimpleNamespace(exit_code=0, end_reason='max simulated time reached',
                                     folder=spec.out, wall_time_s=2.0)


def _campaign():
    return campaign_from_mapping(base(seed=21, scenarios=14, run={'wall_timeout_s': 900.0}))


def test_failures_are_recorded_and_retried_and_never_stop_the_campaign(tmp_path):
    c = _campaign()
    graph = FakeGraph()
    out = io.StringIO()
    summary = run_campaign(c, str(tmp_path / 's.duckdb'), str(tmp_path / 'work'),
                           LocalExecutor(graph), out)
    assert summary.ran == c.scenarios * 2 and not summary.stopped_early
    lines = out.getvalue().splitlines()
    assert lines[-1].startswith(f'[campaign] {summary.ran}/{summary.ran} done, '
                                f'{summary.failed} failed')
    with ResultStore(str(tmp_path / 's.duckdb'), c) as store:
        runs = list(store.rows('run'))
    assert len(runs) == c.scenarios * 2
    for row in runs:
        i, name = row['scenario_index'], row['configuration']
        assert row['engine'] == c.engine_for(c.configuration(name))
        if i % 7 == 4:
            assert row['status'] == STATUS_FAILED and row['exit_code'] == EXIT_EXCEPTION
            assert 'could not start' in row['reason'] and row['attempts'] == 2
        elif i % 5 == 3 and name == 'mmae':
            assert row['status'] == STATUS_FAILED and row['exit_code'] == 5
            assert row['reason'] == 'wall timeout 900 s' and row['attempts'] == 2
        else:
            assert row['status'] == STATUS_OK and row['exit_code'] == 0
            assert row['attempts'] == (2 if i % 5 == 1 else 1)
    assert summary.failed == sum(r['status'] == STATUS_FAILED for r in runs) > 0
    # a retry runs on another domain
    for index, name, domain, attempt in graph.calls:
        if attempt == 2:
            first = next(d for i, n, d, a in graph.calls if (i, n, a) == (index, name, 1))
            assert first != domain
    log = tmp_path / 'work' / 'logs' / f'{draw_scenario(c, 1).name}__qed.log'
    assert log.read_text().count('--- attempt') == 2


def test_a_stopped_campaign_resumes_to_the_same_tables(tmp_path):
    c = _campaign()
    run_campaign(c, str(tmp_path / 'full.duckdb'), str(tmp_path / 'w1'),
                 LocalExecutor(FakeGraph()), io.StringIO())
    with ResultStore(str(tmp_path / 'full.duckdb'), c) as store:
        full = store.digest()
    path = str(tmp_path / 'part.duckdb')
    first = run_campaign(c, path, str(tmp_path / 'w2'), LocalExecutor(FakeGraph()),
                         io.StringIO(), max_pairs=9)
    assert first.ran == 9 and first.stopped_early
    second = run_campaign(c, path, str(tmp_path / 'w2'), LocalExecutor(FakeGraph()),
                          io.StringIO(), max_pairs=4)
    assert second.already_done == 9 and second.ran == 4
    graph = FakeGraph()
    third = run_campaign(c, path, str(tmp_path / 'w2'), LocalExecutor(graph), io.StringIO())
    assert third.already_done == 13 and third.ran == c.scenarios * 2 - 13
    assert {(i, n) for i, n, _, _ in graph.calls} == {
        (i, n) for i in range(c.scenarios) for n in ('qed', 'mmae')
        if i * 2 + (n == 'mmae') >= 13}     # only the pairs missing ran
    with ResultStore(path, c) as store:
        assert store.digest() == full


def test_the_tables_agree_with_the_run_folders(tmp_path):
    c = _campaign()
    work = tmp_path / 'work'
    run_campaign(c, str(tmp_path / 's.duckdb'), str(work), LocalExecutor(FakeGraph()),
                 io.StringIO())
    rewards = {w[0]: w[3] for w in WAYPOINTS}
    with ResultStore(str(tmp_path / 's.duckdb'), c) as store:
        dx = {(r['scenario_index'], r['configuration']): r for r in store.rows('dx')}
        dm = {(r['scenario_index'], r['configuration']): r for r in store.rows('dm')}
        runs = list(store.rows('run'))
    checked = 0
    for row in runs:
        key = (row['scenario_index'], row['configuration'])
        if row['status'] != STATUS_OK:
            assert key not in dx and key not in dm
            continue
        draw = draw_scenario(c, key[0])
        folder = RunFolder.load(str(work / 'runs' / draw.name / key[1]))
        records = folder.diagnoses_by_diagnoser().get(key[1], [])
        end = folder.info['sim_time_s']
        want = expected_dx(records, draw.scenario, end)
        got = dx[key]
        assert got['diagnoser'] == key[1]
        for k, v in want.items():
            assert (math.isnan(got[k]) and math.isnan(v)) if isinstance(v, float) and \
                math.isnan(v) else got[k] == v, (key, k)
        record = folder.record()
        assert dm[key]['reward_collected'] == sum(rewards[i] for i, _ in record.reached)
        assert dm[key]['waypoints_reached'] == len(record.reached)
        assert row['mission_complete'] == record.end_reason.startswith('mission complete')
        assert row['eol_events'] == len(record.eol_events)
        checked += 1
    assert checked >= 15


DRIVER_SCRIPT = """
import os, signal, sys
sys.path.insert(0, sys.argv[1])
from test_engine import FakeGraph, _campaign
from k11_campaign.engine import LocalExecutor, run_campaign

class Dying(FakeGraph):
    def __call__(self, spec, stdout=None, stderr=None):
        if len(self.calls) == int(sys.argv[4]):
            # in the middle of a run: half its folder written, then the driver dies
            os.makedirs(spec.out, exist_ok=True)
            open(os.path.join(spec.out, 'run_folder.json'), 'w').write('{"format": ')
            os.kill(os.getpid(), signal.SIGKILL)
        return super().__call__(spec, stdout, stderr)

run_campaign(_campaign(), sys.argv[2], sys.argv[3], LocalExecutor(Dying()))
"""


def test_a_killed_or_interrupted_driver_resumes_to_the_same_tables(tmp_path):
    import signal
    import subprocess
    import sys
    c = _campaign()
    run_campaign(c, str(tmp_path / 'full.duckdb'), str(tmp_path / 'w0'),
                 LocalExecutor(FakeGraph()), io.StringIO())
    with ResultStore(str(tmp_path / 'full.duckdb'), c) as store:
        full = store.digest()
    here = os.path.dirname(os.path.abspath(__file__))
    for k in (0, 5, 17):
        path, work = str(tmp_path / f'k{k}.duckdb'), str(tmp_path / f'w{k}')
        proc = subprocess.run([sys.executable, '-c', DRIVER_SCRIPT, here, path, work, str(k)],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
        again = run_campaign(c, path, work, LocalExecutor(FakeGraph()), io.StringIO())
        assert again.already_done < c.scenarios * 2 and again.ran > 0
        with ResultStore(path, c) as store:
            assert store.digest() == full, k

    class CtrlC(FakeGraph):
        """Ctrl-C at the 9th call: in the driver (KeyboardInterrupt), or seen by the
        runner, which then returns its exit code 130."""

        def __init__(self, in_runner):
            super().__init__()
            self.in_runner = in_runner

        def __call__(self, spec, stdout=None, stderr=None):
            if len(self.calls) == 9:
                self.calls.append(None)
                if self.in_runner:
                    return types.SimpleNamespace(exit_code=130, end_reason='SIGINT',
                                                 folder=spec.out, wall_time_s=1.0)
                raise KeyboardInterrupt
            return super().__call__(spec, stdout, stderr)

    for in_runner in (False, True):
        path = str(tmp_path / f'ctrlc{in_runner}.duckdb')
        try:
            run_campaign(c, path, str(tmp_path / 'wc'), LocalExecutor(CtrlC(in_runner)),
                         io.StringIO())
        except KeyboardInterrupt:
            pass
        else:
            raise AssertionError('the interrupt did not stop the campaign')
        with ResultStore(path, c) as store:
            assert 0 < store.count('run') < c.scenarios * 2
        run_campaign(c, path, str(tmp_path / 'wc'), LocalExecutor(FakeGraph()),
                     io.StringIO())
        with ResultStore(path, c) as store:
            assert store.digest() == full
