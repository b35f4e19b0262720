"""The README's parameter table is the node's (one home: gs_node.PARAMETERS), and the config
file names exactly those parameters."""
import os

import yaml

from k11_conversions.params import parameter_table_markdown
from k11_gs.gs_node import PARAMETERS

PKG = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_readme_parameter_table_is_the_nodes():
    with open(os.path.join(PKG, 'README.md'), encoding='utf-8') as handle:
        assert parameter_table_markdown(PARAMETERS) in handle.read()


def test_config_file_names_known_parameters_with_their_defaults():
    with open(os.path.join(PKG, 'config', 'gs.yaml'), encoding='utf-8') as handle:
        values = yaml.safe_load(handle)['k11_gs']['ros__parameters']
    defaults = {p.name: p.default for p in PARAMETERS}
    assert set(values) <= set(defaults)
    for name, value in values.items():
        assert value == defaults[name], name
