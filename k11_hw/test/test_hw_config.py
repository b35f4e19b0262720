"""config/bridge.yaml stays in step with BridgeConfig (ROS-free)."""
import dataclasses
import os

import yaml

from k11_hw.bridge import BridgeConfig

CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config',
                      'bridge.yaml')
NODE_ONLY = {'diagnostics_rate_hz', 'mirror_rate_hz', 'encoder_counts_per_rev', 'autostart'}
NOT_A_PARAMETER = {'bus_kwargs'}      # a mapping: python-code use only


def test_yaml_matches_bridge_config_and_defaults():
    with open(CONFIG, encoding='utf-8') as handle:
        params = yaml.safe_load(handle)['k11_hw_bridge']['ros__parameters']
    fields = {f.name for f in dataclasses.fields(BridgeConfig)} - NOT_A_PARAMETER
    assert set(params) - NODE_ONLY == fields
    config = BridgeConfig.from_dict({k: v for k, v in params.items() if k not in NODE_ONLY})
    defaults = BridgeConfig()
    for name in fields:
        assert getattr(config, name) == getattr(defaults, name), name
    assert config.allow_fault_injection is False and config.interface == 'socketcan'
