"""InjectFault request -> k11_core FaultInjection, once for every server.

The simulator (k11_sim) and the hardware bridge (k11_hw) both answer
``/k11/inject_fault``; this is the one reading of the request they share, so
they agree on every case. It depends only on the fault catalogue
(``k11_core.faults``), not on the simulator.

* ``onset_time_s`` in the past (before ``now_s``), or NaN, means now (the
  request's documented "a time already past means now"); ``-inf`` too.
* An onset more than ``MAX_TIME_S`` (1e7 s, ~116 days) after ``now_s``, or
  ``+inf``, is refused.
* Everything else is the catalogue's check (``FaultInjection.checked``): the
  fault id, the magnitude against the mode's allowed range, the progression,
  a finite non-zero growth rate for a progressive fault.

Stacking on faults already held (``k11_core.faults.check_stacking``) is the
server's business: it knows what it holds.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable

from k11_core.faults import MAX_TIME_S, FaultInjection, parse_fault_id

if TYPE_CHECKING:
    from k11_msgs.srv import InjectFault


def injection_from_request(request: InjectFault.Request, now_s: float) -> FaultInjection:
    """The FaultInjection an InjectFault request asks for, at server time ``now_s``.

    Raises ValueError with the reason (one line) when the request is refused.
    """
    now = float(now_s)
    if not math.isfinite(now) or now < 0.0:
        raise ValueError(f'server time {now_s!r} is not a finite time >= 0')
    onset = float(request.onset_time_s)
    if math.isnan(onset) or onset < now:
        onset = now
    if onset - now > MAX_TIME_S:
        raise ValueError(f'{request.fault_id}: onset_time_s {request.onset_time_s:g} s is more '
                         f'than {MAX_TIME_S:g} s after now ({now:g} s)')
    return FaultInjection.checked(request.fault_id, float(request.magnitude), onset,
                                  int(request.progression), float(request.growth_rate_per_s))


def describe(fault: FaultInjection) -> str:
    """One line for a response message or a log: what was scheduled."""
    kind = 'progressive' if int(fault.progression) == 1 else 'abrupt'
    unit = fault.parsed.mode.unit
    return (f'{fault.fault_id} magnitude {fault.magnitude:g}{" " + unit if unit else ""} at '
            f't={fault.onset_time_s:.2f} s ({kind})')


def clear_faults(fault_id: str, clear: Callable[[str], int]) -> tuple:
    """(success, cleared_count, message) of a ClearFaults request, for every server.

    ``clear(fault_id) -> int`` removes what the server holds. An empty id clears
    all (success, even when nothing was held); an id not in the catalogue, or
    one with nothing injected, is a failure with the reason.
    """
    if fault_id:
        try:
            parse_fault_id(fault_id)
        except ValueError as exc:
            return False, 0, f'clear_faults refused: {exc}'
    count = int(clear(fault_id))
    if fault_id and count == 0:
        return False, 0, f"no injected fault '{fault_id}' to clear"
    return True, count, f'cleared {count} fault(s)'


def answer_clear_faults(request: Any, response: Any, clear: Callable[[str], int],
                        logger: Any) -> Any:
    """Fill a ClearFaults response (``clear_faults``) and log it: info when it
    succeeded, warning when refused. The whole service handler of a server."""
    response.success, response.cleared_count, response.message = clear_faults(
        request.fault_id, clear)
    # (rclpy refuses one call site logging at two severities: two calls.)
    if response.success:
        logger.info(f'clear_faults: {response.message}')
    else:
        logger.warning(f'clear_faults: {response.message}')
    return response
