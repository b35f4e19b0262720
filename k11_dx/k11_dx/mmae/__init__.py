"""MMAE diagnoser core: a bank of model-based filters over fault hypotheses."""
from .config import MmaeConfig
from .diagnoser import MmaeDiagnoser

__all__ = ['MmaeConfig', 'MmaeDiagnoser']
