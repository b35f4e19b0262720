"""What the ground station costs: its node's CPU per second of wall time, and the loop's
real-time factor with and without it.

Runs the whole loop (``python -m k11_runner``, unpaced: the fastest the machine allows,
where an extra node costs the most) on one scenario ``--repeat`` times without and with
``--gs``, alternating; in the runs with the ground station a client holds the page's
WebSocket open for the whole run (the state pushed at 10 Hz, as to one open page; the
browser's own drawing is the browser's CPU, not the node's). Per run: the real-time
factor (simulated over wall seconds, from ``run_info.json``, the start-up included) and,
with the ground station, its process's CPU seconds over the run's wall seconds. Usage:

    ./k11 exec python k11_gs/benchmarks/bench_gs.py [--repeat 3] [--sim-time 1200]
        [--scenario parasitic_load] [--domain-id 71] [--json OUT]

Prints one line per run and the ranges; the figures are in benchmarks/README.md.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any, Dict, List, Optional


def gs_pid(url_file: str) -> Optional[int]:
    """The pid of the gs_node writing ``url_file`` (its command line names the file)."""
    for name in os.listdir('/proc'):
        if not name.isdigit():
            continue
        try:
            with open(f'/proc/{name}/cmdline', 'rb') as handle:
                cmd = handle.read().split(b'\0')
        except OSError:
            continue
        if any(b'gs_node' in w for w in cmd) and any(url_file.encode() in w for w in cmd):
            return int(name)
    return None


def cpu_s(pid: int) -> Optional[float]:
    """utime + stime of a process, s."""
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8') as handle:
            fields = handle.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def page_client(url_file: str, stop: threading.Event, counts: Dict[str, Any]) -> None:
    """One WebSocket client on the page's socket, reading every state pushed; samples the
    node's CPU once a second from when it serves (its start-up left out)."""
    from websockets.sync.client import connect
    while not os.path.exists(url_file) and not stop.is_set():
        time.sleep(0.1)
    if stop.is_set():
        return
    pid = gs_pid(url_file)
    url = open(url_file, encoding='utf-8').read().strip()
    base, token = url.split('/?token=')
    try:
        with connect(base.replace('http://', 'ws://') + '/ws?token=' + token,
                     max_size=None) as ws:
            first = (time.monotonic(), cpu_s(pid)) if pid else None
            last_look = time.monotonic()
            while not stop.is_set():
                try:
                    ws.recv(timeout=1.0)
                    counts['states'] += 1
                except TimeoutError:
                    continue
                now = time.monotonic()
                if first and first[1] is not None and now - last_look >= 1.0:
                    last_look = now
                    used = cpu_s(pid)
                    if used is not None and now > first[0]:
                        counts['steady'] = (used - first[1]) / (now - first[0])
                        counts['steady_states_hz'] = counts['states'] / (now - first[0])
    except (OSError, Exception):   # noqa: BLE001 (the run ended: the server went)
        pass


def one_run(gs: bool, args: argparse.Namespace, n: int) -> Dict[str, Any]:
    out = tempfile.mkdtemp(prefix=f'bench_gs_{n}_')
    run_dir = os.path.join(out, 'run')
    cmd = [sys.executable, '-m', 'k11_runner', '--quiet', '--scenario', args.scenario,
           '--max-sim-time', str(args.sim_time), '--out', run_dir,
           '--domain-id', str(args.domain_id)]
    if gs:
        cmd += ['--gs', '--gs-port', '0']
    stop = threading.Event()
    counts: Dict[str, Any] = {'states': 0}
    client = None
    if gs:
        client = threading.Thread(target=page_client, daemon=True,
                                  args=(os.path.join(run_dir, 'gs_url.txt'), stop, counts))
        client.start()
    started = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - started
    stop.set()
    if client is not None:
        client.join(5.0)
    if proc.returncode != 0:
        raise SystemExit(f'run {n} failed ({proc.returncode}): {proc.stderr[-2000:]}')
    with open(os.path.join(run_dir, 'run_info.json'), encoding='utf-8') as handle:
        info = json.load(handle)
    row: Dict[str, Any] = {'gs': gs, 'sim_time_s': info['sim_time_s'],
                           'wall_time_s': info['wall_time_s'],
                           'rtf': info['sim_time_s'] / info['wall_time_s'],
                           'process_wall_s': round(wall, 1), 'cpu_s': info['cpu_s']}
    if gs:
        cpu = info['cpu_s'].get('k11_gs')
        row['gs_cpu_s'] = cpu
        row['gs_cpu_per_wall_s'] = None if cpu is None else cpu / info['wall_time_s']
        row['states_received'] = counts['states']
        row['gs_steady_cpu_per_wall_s'] = counts.get('steady')
        row['push_hz_seen'] = counts.get('steady_states_hz')
    return row


def span(values: List[float]) -> str:
    return f'{min(values):.3g}-{max(values):.3g}' if values else '-'


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--repeat', type=int, default=3)
    p.add_argument('--sim-time', type=float, default=1200.0)
    p.add_argument('--scenario', default='parasitic_load')
    p.add_argument('--domain-id', type=int, default=71)
    p.add_argument('--json', help='write the rows to this file')
    args = p.parse_args(argv)
    rows = []
    for _ in range(args.repeat):
        for gs in (False, True):
            row = one_run(gs, args, len(rows))
            rows.append(row)
            extra = (f"  gs CPU {row['gs_cpu_per_wall_s']:.3f} s/s over the run, "
                     f"{row['gs_steady_cpu_per_wall_s'] or math.nan:.3f} s/s serving; "
                     f"{row['states_received']} states ({row['push_hz_seen'] or math.nan:.1f} "
                     'Hz)' if gs else '')
            print(f"run {len(rows)}: {'with' if gs else 'without'} gs: "
                  f"{row['sim_time_s']:g} s in {row['wall_time_s']:.1f} s wall, "
                  f"RTF {row['rtf']:.1f}x{extra}", flush=True)
    without = [r['rtf'] for r in rows if not r['gs']]
    with_gs = [r['rtf'] for r in rows if r['gs']]
    cpu = [r['gs_cpu_per_wall_s'] for r in rows if r['gs'] and r['gs_cpu_per_wall_s']]
    steady = [r['gs_steady_cpu_per_wall_s'] for r in rows
              if r['gs'] and r['gs_steady_cpu_per_wall_s']]
    pairs = [(a['rtf'] - b['rtf']) / a['rtf'] for a, b in zip(rows[::2], rows[1::2])]
    print(f'RTF without gs: {span(without)}x; with gs: {span(with_gs)}x; paired cost '
          f'{span([100 * c for c in pairs])} %; gs CPU per wall second {span(cpu)} s over '
          f'the run, {span(steady)} s serving')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as handle:
            json.dump(rows, handle, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
