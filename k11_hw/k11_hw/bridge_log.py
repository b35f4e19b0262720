"""The bridge's logger and its two flood guards (part of ``k11_hw.bridge``).

Every bridge module logs to the one logger ``k11_hw.bridge``, as before the split.
"""
from __future__ import annotations

import logging
from collections import Counter
from typing import Dict

LOG = logging.getLogger('k11_hw.bridge')


class _RateLimitedLog:
    """Logs the first few events of a kind, then every n-th (so floods stay readable)."""

    def __init__(self, first: int = 5, every: int = 1000) -> None:
        self.first, self.every = first, every
        self.seen: Counter = Counter()

    def __call__(self, kind: str, text: str) -> None:
        self.seen[kind] += 1
        n = self.seen[kind]
        if n <= self.first or n % self.every == 0:
            LOG.warning('%s (%s #%d)', text, kind, n)


class _ThrottledLog:
    """At most one line per kind every ``period_s`` (on the caller's clock); the next
    line logged says how many were suppressed since the previous one."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self._last_s: Dict[str, float] = {}
        self.suppressed: Counter = Counter()

    def __call__(self, kind: str, level: int, now_s: float, text: str, *args) -> bool:
        last = self._last_s.get(kind)
        if last is not None and 0.0 <= now_s - last < self.period_s:
            self.suppressed[kind] += 1
            return False
        n = self.suppressed.pop(kind, 0)
        if n:
            text += ' (%d similar line(s) suppressed in the last %.1f s)'
            args = args + (n, now_s - last)
        LOG.log(level, text, *args, stacklevel=2)   # the caller's line, not this one
        self._last_s[kind] = now_s
        return True
