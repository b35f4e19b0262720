"""QED: qualitative event-based diagnosis (paper 7.1.1; Daigle & Roychoudhury 2010),
ROS-free. ``QedDiagnoser`` is the ``DiagnoserCore`` the node and the scorecard drive."""
from .config import QedConfig
from .diagnoser import QedDiagnoser

__all__ = ['QedConfig', 'QedDiagnoser']
