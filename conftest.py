"""Workspace-wide pytest set-up.

* ``src/k11_core`` is importable without a colcon build (pure-core tests).
* Every test gets its own ROS_DOMAIN_ID (fixture ``ros_domain_id``) and every
  process sees ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""
import itertools
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.abspath(__file__))
# The workspace root holds folders named like the packages (k11_msgs/, k11_sim/):
# on sys.path they would shadow the built packages as namespace packages.
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != ROOT]
sys.path.insert(0, os.path.join(ROOT, 'src', 'k11_core'))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

# Domain ids 1..100 are valid for localhost discovery on Linux. Spread runs
# by pid so two test sessions on one machine rarely share one.
_domain_ids = itertools.count(1 + (os.getpid() * 7) % 100)


@pytest.fixture
def ros_domain_id(monkeypatch):
    """A domain id of this test's own, also exported to child processes."""
    domain = 1 + next(_domain_ids) % 100
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return domain
