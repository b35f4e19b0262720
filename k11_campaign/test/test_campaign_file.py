"""The campaign file: a table of bad files, each refused with one line naming the file and
the key; the canonical content (and so the campaign id) does not depend on the file's
order; a configuration maps to the RunSpec the runner takes."""
import os
import random

import pytest
import yaml
from campaign_testkit import base

from k11_campaign.campaign_file import (
    CampaignError,
    campaign_from_mapping,
    load_campaign,
    run_spec,
)
from k11_core.fault_modes import FAULT_MODES

EXAMPLE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config',
                       'example_campaign.yaml')


def _write(tmp_path, data, name='c.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


def _set(data, dotted, value):
    """data with data[a][b]... = value (list indices as ints); value DELETE removes it."""
    keys = dotted.split('.')
    node = data
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    last = int(keys[-1]) if isinstance(node, list) else keys[-1]
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return data


DELETE = object()
# (where to change, the new value, the key the error must name)
BAD = [
    ('name', 'bad name!', 'name'),
    ('name', DELETE, 'name'),
    ('seed', -1, 'seed'),
    ('seed', 1.5, 'seed'),
    ('seed', True, 'seed'),
    ('scenarios', 0, 'scenarios'),
    ('scenarios', '10', 'scenarios'),
    ('mission', '/no/such/mission.yaml', 'mission'),
    ('colour', 'blue', 'colour'),
    ('generator.modes', {}, 'generator.modes'),
    ('generator.modes.warp_core', {}, 'generator.modes.warp_core'),
    ('generator.modes.motor_friction.targets', ['XX'], 'generator.modes.motor_friction.targets'),
    ('generator.modes.motor_friction.targets', ['BL', 'BL'],
     'generator.modes.motor_friction.targets'),
    ('generator.modes.motor_friction.magnitude', [0.5, 3.0],
     'generator.modes.motor_friction.magnitude[0]'),
    ('generator.modes.motor_friction.magnitude', [5.0, 3.0],
     'generator.modes.motor_friction.magnitude'),
    ('generator.modes.motor_friction.magnitude', [2.0, 99.0],
     'generator.modes.motor_friction.magnitude[1]'),
    ('generator.modes.motor_friction.colour', 1, 'generator.modes.motor_friction.colour'),
    ('generator.modes.motor_controller_disabled.magnitude', [0.0, 1.0],
     'generator.modes.motor_controller_disabled.magnitude'),
    ('generator.modes.parasitic_load.scale', 'cubic', 'generator.modes.parasitic_load.scale'),
    ('generator.modes.motor_controller_disabled.scale', 'log',
     'generator.modes.motor_controller_disabled.scale'),
    ('generator.modes.parasitic_load.weight', 0, 'generator.modes.parasitic_load.weight'),
    ('generator.duration_s', [0.0, 100.0], 'generator.duration_s[0]'),
    ('generator.duration_s', 'long', 'generator.duration_s'),
    ('generator.onset.distribution', 'gamma', 'generator.onset.distribution'),
    ('generator.onset.range_s', [30.0, 5000.0], 'generator.onset.range_s'),
    ('generator.onset.mean_s', 100.0, 'generator.onset.mean_s'),
    ('generator.onset', {'distribution': 'exponential', 'range_s': [1.0, 2.0]},
     'generator.onset.mean_s'),
    ('generator.nominal_share', 1.5, 'generator.nominal_share'),
    ('generator.double_share', -0.1, 'generator.double_share'),
    ('generator.progressive_share', 'half', 'generator.progressive_share'),
    ('generator.growth_time_s', [0.0, 10.0], 'generator.growth_time_s[0]'),
    ('generator.scenario.duration_s', 5.0, 'generator.scenario.duration_s'),
    ('generator.scenario.stop_on', ['sunset'], 'generator.scenario.stop_on'),
    ('generator.scenario.initial_soc', 1.5, 'generator.scenario.initial_soc'),
    ('generator.speed', 1, 'generator.speed'),
    ('configurations', [], 'configurations'),
    ('configurations.0.name', 'a b', 'configurations[0].name'),
    ('configurations.1.name', 'qed', 'configurations[1].name'),
    ('configurations.0.dx', 'hal9000', 'configurations[0].dx'),
    ('configurations.0.dx', ['qed', 'qed'], 'configurations[0].dx'),
    ('configurations.0.dx', [], 'configurations[0].dx'),
    ('configurations.0.px', 'theirs', 'configurations[0].px'),
    ('configurations.0.dm', {'command': ''}, 'configurations[0].dm.command'),
    ('configurations.0.dm', {'cmd': 'x'}, 'configurations[0].dm.cmd'),
    ('configurations.0.controller', 'pid', 'configurations[0].controller'),
    ('configurations.0.lc_diagnosers', 'q e d', 'configurations[0].lc_diagnosers'),
    ('configurations.0.oracle_delay_s', -1.0, 'configurations[0].oracle_delay_s'),
    ('configurations.0.speed_m_s', 9.0, 'configurations[0].speed_m_s'),
    ('configurations.0.max_real_time_factor', 0.0, 'configurations[0].max_real_time_factor'),
    ('configurations.0.scenario', 'x', 'configurations[0].scenario'),
    ('configurations.0', {'name': 'nothing', 'dx': 'none', 'px': 'none', 'dm': 'none'},
     'configurations[0]'),
    ('run.wall_timeout_s', 0, 'run.wall_timeout_s'),
    ('run.domain_id', 3, 'run.domain_id'),
]


@pytest.mark.parametrize('where,value,key', BAD, ids=[f'{w}={v!r}'[:60] for w, v, _ in BAD])
def test_a_bad_file_is_refused_naming_the_key(tmp_path, where, value, key):
    data = base(run={'wall_timeout_s': 600.0})
    if where.startswith('generator.onset.mean_s'):
        data['generator']['onset'] = {'distribution': 'uniform', 'range_s': [30.0, 400.0]}
    path = _write(tmp_path, _set(data, where, value))
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    text = str(info.value)
    assert '\n' not in text
    assert path in text
    assert f"key '{key}'" in text, text


def test_the_good_base_and_the_example_load(tmp_path):
    campaign = load_campaign(_write(tmp_path, base()))
    assert campaign.configuration_names == ('qed', 'mmae')
    example = load_campaign(EXAMPLE)
    assert example.scenarios >= 200
    assert {c.name for c in example.configurations} == {'qed', 'mmae'}


def test_yaml_level_problems_name_the_file(tmp_path):
    dup = tmp_path / 'dup.yaml'
    dup.write_text('name: a\nname: b\n')
    with pytest.raises(CampaignError, match='duplicate key'):
        load_campaign(str(dup))
    empty = tmp_path / 'empty.yaml'
    empty.write_text('')
    with pytest.raises(CampaignError, match='empty'):
        load_campaign(str(empty))


def _shuffled(data, rng):
    """The same campaign, every mapping's keys (and the target lists) in another order."""
    if isinstance(data, dict):
        items = list(data.items())
        rng.shuffle(items)
        return {k: (_shuffled(v, rng) if k != 'magnitude' else v) for k, v in items}
    if isinstance(data, list) and all(isinstance(v, str) for v in data):
        return rng.sample(data, len(data))
    if isinstance(data, list):
        return [_shuffled(v, rng) for v in data]
    return data


def test_the_campaign_id_is_the_canonical_content(tmp_path):
    ref = load_campaign(_write(tmp_path, base(), 'ref.yaml'))
    for seed in range(20):
        data = base()
        data['generator'] = _shuffled(data['generator'], random.Random(seed))
        same = load_campaign(_write(tmp_path, data, f's{seed}.yaml'))
        assert same.campaign_id == ref.campaign_id
        assert same.canonical_json() == ref.canonical_json()
        # modes in catalogue order whatever the file's
        order = [m.mode for m in same.generator.modes]
        assert order == [m for m in FAULT_MODES if m in order]
    changed = {load_campaign(_write(tmp_path, base(**{k: v}), f'c{n}.yaml')).campaign_id
               for n, (k, v) in enumerate([('seed', 8), ('scenarios', 41), ('name', 'other')])}
    assert ref.campaign_id not in changed and len(changed) == 3
    described = load_campaign(_write(tmp_path, base(description='words'), 'd.yaml'))
    assert described.campaign_id == ref.campaign_id


def test_a_configuration_maps_to_a_run_spec():
    data = base()
    data['configurations'] = [
        {'name': 'loop_qed', 'dx': 'qed', 'px': 'ours', 'dm': 'ours'},
        {'name': 'loop_both', 'dx': ['qed', 'mmae'], 'px': 'ours', 'dm': 'ours',
         'oracle_delay_s': 0.5, 'controller': 'proportional'},
        {'name': 'theirs', 'dx': {'command': 'python3 my_dx.py'}, 'px': 'none', 'dm': 'none',
         'no_sync': ['dx'], 'max_real_time_factor': 20.0},
        {'name': 'pkg', 'dx': [['their_pkg', 'their_node']], 'px': ['p', 'q'],
         'dm': 'ours'},
    ]
    campaign = campaign_from_mapping(data)
    limits = {'wall_timeout_s': 100.0, 'hang_timeout_s': 30.0, 'startup_timeout_s': 200.0}
    specs = {c.name: run_spec(c, 's.yaml', 'out', 9, None, limits)
             for c in campaign.configurations}
    assert specs['loop_qed'].loop and specs['loop_qed'].dx == () and specs['loop_qed'].px is None
    assert specs['loop_both'].dx == (('k11_dx', 'qed_node'), ('k11_dx', 'mmae_node'))
    assert specs['loop_both'].oracle_delay_s == 0.5
    assert specs['loop_both'].controller == 'proportional'
    assert not specs['theirs'].loop and specs['theirs'].dx == ('python3 my_dx.py',)
    assert specs['theirs'].no_sync == ('dx',) and specs['theirs'].dm is None
    # all three roles: the loop graph, theirs replacing the graph's, ours left as it is
    assert specs['pkg'].loop and specs['pkg'].px == ('p', 'q') and specs['pkg'].dm is None
    assert specs['pkg'].dx == (('their_pkg', 'their_node'),)
    for spec in specs.values():
        assert spec.wall_timeout_s == 100.0 and spec.domain_id == 9 and spec.force
    # the engine: in process where every node is ours, else the graph; or one for all
    engines = {c.name: campaign.engine_for(c) for c in campaign.configurations}
    assert engines == {'loop_qed': 'inprocess', 'loop_both': 'inprocess', 'theirs': 'graph',
                       'pkg': 'graph'}
    for name, engine in engines.items():
        config = campaign.configuration(name)
        assert run_spec(config, 's.yaml', 'out', 9, engine=engine).engine == engine
    forced = campaign_from_mapping({**data, 'engine': 'graph'})
    assert {forced.engine_for(c) for c in forced.configurations} == {'graph'}
    assert forced.campaign_id == campaign.campaign_id, 'the engine changes no record'
    with pytest.raises(CampaignError, match='engine'):
        campaign_from_mapping({**data, 'engine': 'fast'})


def test_the_readme_says_the_format_true():
    from k11_campaign import campaign_file as cf
    readme = open(os.path.join(os.path.dirname(EXAMPLE), '..', 'README.md'),
                  encoding='utf-8').read()
    block = readme.split('## The campaign file', 1)[1].split('```yaml\n', 1)[1].split('```')[0]
    assert yaml.safe_load(block) == yaml.safe_load(open(EXAMPLE, encoding='utf-8'))
    campaign_from_mapping(yaml.safe_load(block))
    keys = (cf._TOP_KEYS + cf._GEN_KEYS + cf._MODE_KEYS + cf._CONFIG_KEYS + cf.RUN_LIMIT_FIELDS
            + cf.SCENARIO_KEYS + ('distribution', 'range_s', 'mean_s'))
    missing = [k for k in keys if f'`{k}`' not in readme and f'{k}:' not in block]
    assert not missing, f'README does not document {missing}'
