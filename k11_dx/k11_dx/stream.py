"""The closed-loop sample stream a diagnoser sees, in process and ROS-free.

``mission_stream`` drives the reference mission with the ``k11_core`` simulator and
locomotion controller exactly as the graph's ``sim_lc`` process does (one
controller step per 20 Hz sample, the command held until the next sample), and
yields per sample what ``/k11/sensors_batch`` carries: the reading and the command
that answered it, plus the simulator's truth for scoring. Used by the tests, the
false-alarm runs and the benchmarks (at simulator speed, no ROS).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Iterator, Optional, Sequence

import numpy as np

from k11_core.faults import FaultInjection
from k11_core.types import SensorReading

STEP_S = 0.05


@dataclass(frozen=True)
class Sample:
    t_s: float
    reading: SensorReading
    command_rad_s: np.ndarray
    """The command that answered this reading (in force until the next sample)."""


def mission_stream(faults: Sequence[FaultInjection] = (), seed: int = 1,
                   duration_s: float = 600.0, initial_soc: Optional[float] = None,
                   cruise_speed_m_s: Optional[float] = None, controller: str = 'auto',
                   parameters=None, diagnosis=None) -> Iterator[Sample]:
    """Samples of the reference mission (shortest tour) with ``faults`` injected.

    ``diagnosis``: optional callable(sample) -> friction multipliers dict or None, to
    close the loop from a diagnoser to the controller (e.g. the friction-robust law).
    Stops at ``duration_s``, at the end of the plan, or at the BMS cut-off."""
    from k11_core.lc import LocomotionController, plan_from_mission
    from k11_core.mission import load_reference_mission, shortest_open_tour
    from k11_core.rover import RoverParameters, Simulator

    p = parameters if parameters is not None else RoverParameters.default()
    mission = load_reference_mission()
    _, order = shortest_open_tour(mission)
    soc = p.nominal_initial_soc if initial_soc is None else initial_soc
    sim = Simulator(p, seed=seed, initial_soc=soc, faults=list(faults))
    lc = LocomotionController.from_rover_parameters(p, controller=controller)
    speed = mission.cruise_speed_m_s if cruise_speed_m_s is None else cruise_speed_m_s
    lc.set_plan(plan_from_mission(mission, order, speed))
    while sim.t_s < duration_s - 1e-9:
        reading = sim.sensors()
        command, status = lc.step(reading, sim.t_s)
        sample = Sample(sim.t_s, reading, np.array(command, dtype=float))
        yield sample
        if diagnosis is not None:
            multipliers = diagnosis(sample)
            if multipliers is not None:
                lc.set_diagnosis(multipliers)
        if status.state == 'finished' or any(e.name == 'bms_cutoff' for e in sim.eol_events):
            return
        sim.step(command, STEP_S)


def per_sample_cost_us(core, samples: Sequence[Sample]) -> np.ndarray:
    """Wall time of ``core.update`` for each sample, in microseconds (the diagnosers'
    benchmarks)."""
    cost = np.empty(len(samples))
    for k, s in enumerate(samples):
        t0 = time.perf_counter_ns()
        core.update(s.reading, s.command_rad_s)
        cost[k] = (time.perf_counter_ns() - t0) * 1e-3
    return cost
