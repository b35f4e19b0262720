"""The topic map as data (k11_conversions.topic_map) is what the nodes do: in a real run
of the loop with a second diagnoser, the oracle, the bag recorder and the ground station,
every node publishes, subscribes and serves only what its role's row gives it. The
runner's watch for strangers and the SROS2 permissions are made from those rows (issue 22)."""
import subprocess
import sys

import pytest

from k11_conversions import topic_map
from k11_conversions.topics import SYNC_BLOCK, SYNC_READER_QOS
from k11_msgs.msg import SyncBlock
from k11_runner.watch import runner_stamp

pytestmark = pytest.mark.graph
ROLE_OF = {'k11_sim': 'sim', 'k11_lc': 'lc', 'k11_dx': 'dx', 'k11_dx_2': 'dx',
           'k11_px': 'px', 'k11_dm': 'dm', 'k11_dx_oracle': 'oracle',
           'k11_bag_recorder': 'bag_recorder', 'k11_gs': 'gs'}
EVERY_NODE_PUBLISHES = {'/rosout', '/parameter_events'}
EVERY_NODE_SUBSCRIBES = {'/parameter_events'}


def test_every_node_of_a_run_keeps_to_its_row_of_the_topic_map(tmp_path, ros_domain_id,
                                                               probe):
    blocks = probe.collect(SyncBlock, SYNC_BLOCK, SYNC_READER_QOS)
    run = subprocess.Popen(
        [sys.executable, '-m', 'k11_runner', '--quiet', '--max-sim-time', '2000',
         '--dx', 'k11_dx', 'qed_node', '--dx', 'k11_dx', 'mmae_node',
         '--oracle-diagnosis', '0.25', '--record', '--gs', '--gs-port', '0',
         '--out', str(tmp_path / 'run'),
         '--domain-id', str(ros_domain_id), '--wall-timeout', '300'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(tmp_path))
    try:
        assert probe.spin_until(lambda: blocks and blocks[-1].index >= 5, 200.0), \
            'the run did not start'
        probe.spin_for(1.0)
        node = probe.node
        seen = {}
        for name, namespace in node.get_node_names_and_namespaces():
            role = 'recorder' if runner_stamp(name) else ROLE_OF.get(name)
            if role is None:
                continue
            pubs = {t for t, _ in node.get_publisher_names_and_types_by_node(name, namespace)}
            subs = {t for t, _ in node.get_subscriber_names_and_types_by_node(name, namespace)}
            srvs = {s for s, _ in node.get_service_names_and_types_by_node(name, namespace)
                    if not s.startswith(f'/{name}/')}
            seen[name] = (role, pubs, subs, srvs)
    finally:
        run.terminate()
        run.communicate(timeout=60)
    assert set(ROLE_OF) <= set(seen), sorted(seen)
    assert any(runner_stamp(n) for n in seen), 'the recorder'
    for name, (role, pubs, subs, srvs) in sorted(seen.items()):
        row = topic_map.ROLES[role]
        assert pubs - EVERY_NODE_PUBLISHES <= set(row.publishes), (name, sorted(
            pubs - EVERY_NODE_PUBLISHES - set(row.publishes)))
        assert subs - EVERY_NODE_SUBSCRIBES <= set(row.subscribes), (name, sorted(
            subs - EVERY_NODE_SUBSCRIBES - set(row.subscribes)))
        assert srvs <= set(row.serves), (name, sorted(srvs - set(row.serves)))
        # What the run reads and this node publishes is what the watch lets it publish.
        assert pubs & topic_map.RUN_READS <= set(row.publishes) & topic_map.RUN_READS
