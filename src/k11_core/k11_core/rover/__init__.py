"""K11 rover physics model (paper section 4), ROS-free.

The same model is the simulator's truth and the prognoser's / decision maker's
predictor:

* ``RoverParameters``  frozen, validated SI parameters (``default()`` = calibrated)
* ``RoverModel``       progpy-style model: initialize / next_state (pure) / output / event_state
* ``Simulator``        stateful rover with sensors, faults, EOL events, energy ledger
* ``BatchSimulator``   N rovers at once for Monte Carlo / sigma-point prediction
* ``AxleFriction``     axle friction and what a motor_friction factor does to it
* ``load_scenario``    YAML scenario files (data/scenarios/*.yaml)
"""
from .batch import BatchSimulator
from .friction import AxleFriction
from .model import EolEvent, RoverModel, TruthState
from .params import RoverParameters, load_rover_parameters
from .scenario import Scenario, load_scenario, straight_command
from .simulator import RunResult, Simulator

__all__ = ['RoverParameters', 'load_rover_parameters', 'RoverModel', 'Simulator', 'TruthState',
           'EolEvent', 'BatchSimulator', 'load_scenario', 'Scenario', 'RunResult',
           'straight_command', 'AxleFriction']
