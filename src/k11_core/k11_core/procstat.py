"""CPU time and peak memory of a running process, read from /proc (Linux); the mission
runner's and the scorecard's cost figures (DXC: CPU and memory per diagnoser)."""
from __future__ import annotations

import os
from typing import Optional


def process_cpu_s(pid: int) -> Optional[float]:
    """User + system CPU time of a running process, s (None when it is gone)."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as handle:
            fields = handle.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def process_peak_rss_mb(pid: int) -> Optional[float]:
    """Peak resident memory (VmHWM) of a running process, MB (None when it is gone)."""
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as handle:
            for line in handle:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


__all__ = ['process_cpu_s', 'process_peak_rss_mb']
