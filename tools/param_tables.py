#!/usr/bin/env python3
"""Rewrite the parameter tables of the node READMEs from the nodes' own tables.

    ./k11 exec python tools/param_tables.py

Each README holds the table between its '## Parameters' heading and the next
blank-line-separated paragraph; the node tests check the tables are current.
"""
import importlib
import os
import re

from k11_conversions.params import parameter_table_markdown

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NODES = {'k11_sim': 'k11_sim.sim_node', 'k11_lc': 'k11_lc.lc_node', 'k11_dx': 'k11_dx.dx_node',
         'k11_px': 'k11_px.px_node', 'k11_dm': 'k11_dm.dm_node'}

for package, module in NODES.items():
    table = parameter_table_markdown(importlib.import_module(module).PARAMETERS)
    path = os.path.join(ROOT, package, 'README.md')
    text = open(path, encoding='utf-8').read()
    new = re.sub(r'(## Parameters\n\n)\| parameter \|.*?\n\n',
                 lambda m, table=table: m.group(1) + table + '\n\n', text, count=1, flags=re.S)
    if new != text:
        open(path, 'w', encoding='utf-8').write(new)
        print(f'updated {path}')
