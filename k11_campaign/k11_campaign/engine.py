"""Running a campaign: each (scenario, configuration) pair one run, into the store.

:func:`run_campaign` opens the store (``store.ResultStore``: a foreign campaign file is
refused), asks it which pairs are missing, hands them to an executor and writes each
finished pair's rows as it comes back; a campaign stopped at any point resumes where it
stopped when started again. The driver holds the list of missing pairs and one result at
a time, never the runs' records.

One pair (:func:`run_pair`, what every executor calls):

1. scenario i is drawn (``generator.draw_scenario``) and written to
   ``<work>/scenarios/<name>.yaml``;
2. the configuration becomes a RunSpec (``campaign_file.run_spec``) with its own run folder
   ``<work>/runs/<scenario>/<configuration>``, its own ROS domain id, the campaign's
   wall-time, hang and start-up limits, and run through the graph by
   ``k11_runner.run`` (its output in ``<work>/logs/<scenario>__<configuration>.log``);
   every run sees ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``;
3. a run that ends with exit code 0 is scored from its run folder (``scores.score_run``);
   one that fails (a non-zero exit code, an exception, a folder that cannot be scored)
   is tried once more on another domain id, and if it fails again is recorded as failed
   with the exit code (-1: an exception, no exit code) and the reason. A failure never
   stops the campaign; an interrupted run (exit code 130 or 143: Ctrl-C or SIGTERM reached
   it) stops the campaign with KeyboardInterrupt, the pair not written. A pair whose Ray
   task died with its worker is *lost*: not written,
   so the next start of the campaign runs it (the tables then equal an uninterrupted
   campaign's).

Executors: :class:`LocalExecutor` runs the pairs one after the other in this process (the
runner needs the main thread for its signal handlers); :class:`RayExecutor` runs them as
Ray tasks, one per worker at a time, on a local Ray or an existing cluster.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from typing import IO, Any, Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Tuple

from .campaign_file import Campaign, run_spec
from .generator import ScenarioDraw, draw_scenario, write_scenario
from .scores import RunScores, expected_diagnosers, score_run
from .store import STATUS_FAILED, STATUS_OK, ResultStore, RunOutcome

STATUS_LOST = 'lost'
"""A pair whose task died with its worker (not its run): not written, so missing, and run
again by the next start of the campaign."""
ATTEMPTS = 2
EXIT_EXCEPTION = -1
EXIT_INTERRUPTED = (130, 143)
"""The runner's exit codes of a run stopped by SIGINT/SIGHUP or SIGTERM: the campaign
stops (KeyboardInterrupt), the pair is not written."""
DOMAIN_IDS = tuple(range(1, 101))
"""The domain ids the engine hands out (valid for localhost discovery on Linux)."""

RunFunction = Callable[..., Any]
"""``run(spec, stdout=..., stderr=...)`` -> an object with ``exit_code``, ``end_reason``,
``folder`` and ``wall_time_s`` (``k11_runner.run`` and its RunResult)."""


@dataclass(frozen=True)
class Pair:
    index: int
    configuration: str


@dataclass(frozen=True)
class PairResult:
    pair: Pair
    draw: ScenarioDraw
    outcome: RunOutcome
    scores: Optional[RunScores]


def domain_for(slot: int, attempt: int, salt: Optional[int] = None) -> int:
    """A domain id of task ``slot``'s ``attempt`` (1 or 2): no two (slot, attempt) of one
    salt share one for up to len(DOMAIN_IDS) // ATTEMPTS slots running at once; ``salt``
    (the driver's process id by default) spreads drivers over the ids."""
    base = (os.getpid() if salt is None else salt) * 7
    return DOMAIN_IDS[(base + slot * ATTEMPTS + attempt - 1) % len(DOMAIN_IDS)]


def _default_run() -> RunFunction:
    from k11_runner import run
    return run


def _one_line(text: str) -> str:
    return ' '.join(str(text).split())


def run_pair(campaign: Campaign, pair: Pair, work_dir: str, slot: int = 0,
             run_fn: Optional[RunFunction] = None, salt: Optional[int] = None) -> PairResult:
    """Run one pair with its retry and score it (module doc); never raises for a run that
    fails. ``slot`` and ``salt``: its domain ids (:func:`domain_for`)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    run_fn = run_fn or _default_run()
    draw = draw_scenario(campaign, pair.index)
    config = campaign.configuration(pair.configuration)
    scenario_file = write_scenario(draw, os.path.join(work_dir, 'scenarios'))
    out = os.path.join(work_dir, 'runs', draw.name, config.name)
    log_dir = os.path.join(work_dir, 'logs')
    os.makedirs(log_dir, exist_ok=True)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    expected = expected_diagnosers(config.dx, config.run.get('oracle_delay_s') is not None,
                                   config.loop)
    mission = None if campaign.mission == 'default' else campaign.mission
    exit_code, reason, wall = EXIT_EXCEPTION, 'not run', math.nan
    engine = campaign.engine_for(config)
    for attempt in range(1, ATTEMPTS + 1):
        domain = domain_for(slot, attempt, salt)
        started = time.monotonic()
        log_path = os.path.join(log_dir, f'{draw.name}__{config.name}.log')
        with open(log_path, 'a', encoding='utf-8') as log:
            log.write(f'--- attempt {attempt}, ROS domain {domain}\n')
            log.flush()
            try:
                spec = run_spec(config, scenario_file, out, domain, mission,
                                campaign.run_limits, engine=engine)
                result = run_fn(spec, stdout=log, stderr=log)
                exit_code = int(result.exit_code)
                reason = _one_line(result.end_reason)
            except Exception as exc:  # noqa: BLE001 - a failed run is a result, never a stop
                exit_code, reason = EXIT_EXCEPTION, _one_line(f'{type(exc).__name__}: {exc}')
        if exit_code in EXIT_INTERRUPTED:
            # Ctrl-C (or SIGTERM) reached the run: stop the campaign, the pair unwritten.
            raise KeyboardInterrupt(f'{draw.name} / {config.name}: {reason}')
        wall = time.monotonic() - started
        if exit_code == 0:
            try:
                scores = score_run(out, draw.scenario, expected)
            except Exception as exc:  # noqa: BLE001 - an unscorable folder is a failure
                reason = _one_line(f'scoring the run folder failed: {exc}')
            else:
                return PairResult(pair, draw, RunOutcome(STATUS_OK, exit_code, reason, attempt,
                                                         engine, wall, out), scores)
    return PairResult(pair, draw, RunOutcome(STATUS_FAILED, exit_code, reason, ATTEMPTS,
                                             engine, wall, out), None)


class Executor:
    """Runs pairs and yields their results as they finish (any order)."""

    def map(self, campaign: Campaign, pairs: Iterable[Pair], work_dir: str
            ) -> Iterator[PairResult]:  # pragma: no cover - interface
        raise NotImplementedError


class LocalExecutor(Executor):
    """One pair after the other in this process (slot 0's domain ids)."""

    def __init__(self, run_fn: Optional[RunFunction] = None) -> None:
        self.run_fn = run_fn

    def map(self, campaign: Campaign, pairs: Iterable[Pair], work_dir: str
            ) -> Iterator[PairResult]:
        for pair in pairs:
            yield run_pair(campaign, pair, work_dir, 0, self.run_fn)


LOOPBACK_HOSTS = ('127.0.0.1', 'localhost', '::1')
RAY_CLUSTER_SWITCH = 'RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'
"""Ray's one switch (2.61) that keeps a node on 127.0.0.1: with it 0 the node's address is
the loopback address and Ray binds its servers there only; otherwise Ray takes the
machine's network address (even for ``--node-ip-address=127.0.0.1``) and listens on
every interface."""


def import_ray(loopback: bool) -> Any:
    """``ray``, kept to 127.0.0.1 when ``loopback`` (a local Ray, or a cluster at a
    loopback address): the switch is set before Ray is imported, and in Ray's constants
    when it was imported already."""
    if loopback:
        os.environ[RAY_CLUSTER_SWITCH] = '0'
    import ray
    if loopback:
        from ray._private import ray_constants
        ray_constants.ENABLE_RAY_CLUSTER = False
    return ray


def _ray_pair(campaign: Campaign, pair: Pair, work_dir: str, slot: int,
              run_fn: Optional[RunFunction], salt: int) -> PairResult:
    """A Ray task: one pair in a worker (the runner's signal handlers need the worker's main
    thread, where Ray runs a task)."""
    return run_pair(campaign, pair, work_dir, slot, run_fn, salt)


class RayExecutor(Executor):
    """The pairs as Ray tasks, at most one per worker at a time.

    ``address`` None: a local Ray started in this process (``num_workers`` CPUs, default
    one per core; bound to 127.0.0.1 (:func:`import_ray`), no dashboard) and stopped when
    the pairs are done;
    else an existing cluster (``ray start --head`` on one machine, ``ray start --address``
    on the others), left running. Every node needs the project installed at the same path
    and its environment (``./k11 setup``, then ``ray start`` from ``./k11 shell``): the
    workers import k11_campaign and start the graph from the install space. Each task gets
    a slot of its own among those running (0 .. workers - 1), hence ROS domain ids no other
    task of this campaign uses at the same time (``domain_for`` with the driver's pid), and
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``. A task that dies (its worker killed) is a
    lost pair (STATUS_LOST): not written, never a stop; the next start runs it."""

    def __init__(self, address: Optional[str] = None, num_workers: Optional[int] = None,
                 run_fn: Optional[RunFunction] = None) -> None:
        self.address = address
        self.num_workers = num_workers
        self.run_fn = run_fn

    def map(self, campaign: Campaign, pairs: Iterable[Pair], work_dir: str
            ) -> Iterator[PairResult]:
        host = (self.address or '127.0.0.1').rsplit(':', 1)[0].strip('[]')
        ray = import_ray(host in LOOPBACK_HOSTS)
        env = {'env_vars': {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}}
        started = False
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, runtime_env=env, log_to_driver=False)
            else:
                ray.init(address='local', num_cpus=self.num_workers or os.cpu_count() or 1,
                         include_dashboard=False, runtime_env=env, log_to_driver=False)
                if any(n['NodeManagerAddress'] != '127.0.0.1' for n in ray.nodes()):
                    ray.shutdown()
                    raise RuntimeError('the local Ray is not on 127.0.0.1 (import ray after '
                                       f'{RAY_CLUSTER_SWITCH}=0; engine.import_ray)')
            started = True
        try:
            workers = self.num_workers or max(1, int(ray.cluster_resources().get('CPU', 1)))
            task = ray.remote(num_cpus=1, max_retries=0)(_ray_pair)
            salt = os.getpid()
            free = list(range(workers))
            pending: Dict[Any, Tuple[Pair, int]] = {}
            work_dir = os.path.abspath(work_dir)

            def finished(ref: Any) -> PairResult:
                pair, slot = pending.pop(ref)
                free.append(slot)
                try:
                    return ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - a dead worker: the pair is lost
                    draw = draw_scenario(campaign, pair.index)
                    return PairResult(pair, draw, RunOutcome(
                        STATUS_LOST, EXIT_EXCEPTION,
                        _one_line(f'the Ray task failed: {type(exc).__name__}: {exc}'), 1,
                        campaign.engine_for(campaign.configuration(pair.configuration))),
                        None)

            for pair in pairs:
                while not free:
                    done, _ = ray.wait(list(pending), num_returns=1)
                    yield finished(done[0])
                slot = free.pop(0)
                ref = task.remote(campaign, pair, work_dir, slot, self.run_fn, salt)
                pending[ref] = (pair, slot)
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                yield finished(done[0])
        finally:
            if started:
                ray.shutdown()


@dataclass
class Progress:
    """done / failed / ETA of a campaign, one line each time a pair finishes."""

    total: int
    done: int = 0
    failed: int = 0
    lost: int = 0
    started_s: float = 0.0

    def __post_init__(self) -> None:
        self.started_s = time.monotonic()

    def add(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1

    def line(self) -> str:
        elapsed = time.monotonic() - self.started_s
        left = self.total - self.done
        eta = elapsed / self.done * left if self.done else math.nan
        eta_text = '?' if math.isnan(eta) else f'{eta:.0f} s'
        lost = f', {self.lost} lost' if self.lost else ''
        return (f'[campaign] {self.done}/{self.total} done, {self.failed} failed{lost}, '
                f'{elapsed:.0f} s, ETA {eta_text}')


@dataclass(frozen=True)
class CampaignSummary:
    campaign_id: str
    pairs: int
    already_done: int
    ran: int
    failed: int
    stopped_early: bool
    lost: int = 0
    """Pairs whose task died with its worker: not written; the next start runs them."""


def run_campaign(campaign: Campaign, store_path: str, work_dir: str,
                 executor: Optional[Executor] = None, progress: Optional[IO[str]] = None,
                 max_pairs: Optional[int] = None) -> CampaignSummary:
    """Run every missing pair of ``campaign`` (at most ``max_pairs`` this time) into the
    store at ``store_path``; run folders, scenario files and logs go under ``work_dir``.
    StoreError (one line) when the store holds another file's campaign of this name."""
    executor = executor or LocalExecutor()
    stream = progress if progress is not None else sys.stdout
    n_pairs = campaign.scenarios * len(campaign.configurations)
    with ResultStore(store_path, campaign) as store:
        missing: List[Tuple[int, str]] = list(store.missing())
        already = n_pairs - len(missing)
        todo = missing if max_pairs is None else missing[:max_pairs]
        bar = Progress(len(todo))
        print(f'[campaign] {campaign.name} ({campaign.campaign_id}): {n_pairs} pairs, '
              f'{already} in the store, {len(todo)} to run', file=stream, flush=True)
        for result in executor.map(campaign, (Pair(i, c) for i, c in todo), work_dir):
            if result.outcome.status == STATUS_LOST:
                bar.lost += 1
                print(f'[campaign] lost (run again by the next start): scenario '
                      f'{result.pair.index} / {result.pair.configuration}: '
                      f'{result.outcome.reason}', file=stream, flush=True)
                continue
            store.write_run(result.draw, result.pair.configuration, result.outcome,
                            result.scores)
            bar.add(result.outcome.status == STATUS_OK)
            print(bar.line(), file=stream, flush=True)
        return CampaignSummary(campaign.campaign_id, n_pairs, already, bar.done, bar.failed,
                               len(todo) < len(missing) or bar.lost > 0, bar.lost)


def pairs_of(campaign: Campaign, indices: Sequence[int]) -> List[Pair]:
    """Every configuration's pair of the scenarios ``indices``."""
    return [Pair(i, c.name) for i in indices for c in campaign.configurations]
