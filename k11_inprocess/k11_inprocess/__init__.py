"""The in-process engine of K11 runs (``RunSpec(engine='inprocess')``): see
:mod:`k11_inprocess.engine`."""
from .engine import Engine, EngineError, run_in_process

__all__ = ['Engine', 'EngineError', 'run_in_process']
