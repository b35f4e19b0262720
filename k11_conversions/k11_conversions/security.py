"""SROS2 enclaves of the K11 graph, made from the topic map (ROS-free; issue 22).

For a networked deployment (the rover and a ground station on one DDS domain) each
process runs in an **enclave** of its own with a certificate and a permissions document:
a node may publish and subscribe only what its row of the topic map
(:mod:`k11_conversions.topic_map`) gives it, and DDS refuses the rest, so a stranger
without a certificate of the keystore's CA cannot join at all. One enclave per process:

==================== ============================== ==================================
enclave              nodes (topic-map roles)        process
==================== ============================== ==================================
``/k11/sim_lc``      ``k11_sim`` + ``k11_lc``       ``k11_sim sim_lc`` (simulated runs)
``/k11/k11_sim``     ``k11_sim``                    ``k11_sim sim_node``
``/k11/k11_lc``      ``k11_lc``                     ``k11_lc lc_node`` (the rover)
``/k11/k11_dx``      a diagnoser                    ``k11_dx qed_node`` / ``mmae_node``
``/k11/k11_dx_oracle`` the oracle                   ``k11_dx oracle_node``
``/k11/k11_px``      ``k11_px``                     ``k11_px px_node``
``/k11/k11_dm``      ``k11_dm``                     ``k11_dm dm_node``
``/k11/k11_recorder`` the mission runner            ``python -m k11_runner`` (attach)
``/k11/k11_bag_recorder`` the bag recorder          ``k11_bags bag_record``
``/k11/k11_hw_bridge`` the CAN bridge               ``k11_hw bridge_node``
``/k11/k11_gs``       the ground station             ``k11_gs gs_node``
==================== ============================== ==================================

ROS names become DDS topic names as ``rmw`` makes them: topic ``/k11/plan`` is
``rt/k11/plan``; service ``/k11/predict_plans`` is ``rq/k11/predict_plansRequest`` and
``rr/k11/predict_plansReply``. Every node also has ``rt/rosout``,
``rt/parameter_events``, its parameter and type-description services and the graph's
``ros_discovery_info``. :func:`permissions_xml` and :func:`governance_xml` are the DDS
Security documents (OMG DDS-Security 1.1, the shape ``ros2 security create_permission``
writes); :func:`policy_xml` is the same as an SROS2 policy for
``ros2 security generate_artifacts -p``. ``tools/sros2_enclaves.py`` writes them into
``k11_bringup/security/`` and builds a keystore with ``openssl``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterable, List, Sequence, Tuple
from xml.sax.saxutils import escape

from .topic_map import ROLES

NODE_SERVICES = ('describe_parameters', 'get_parameter_types', 'get_parameters',
                 'get_type_description', 'list_parameters', 'set_parameters',
                 'set_parameters_atomically')
"""The services every rclpy node serves under its own name."""
COMMON_PUBLISH = ('rt/rosout', 'rt/parameter_events', 'ros_discovery_info')
COMMON_SUBSCRIBE = ('rt/parameter_events', 'ros_discovery_info')
DOMAINS = (0, 232)
"""The ROS domains the permissions allow (every valid ROS_DOMAIN_ID)."""
VALIDITY = ('2025-01-01T00:00:00', '2035-01-01T00:00:00')


@dataclass(frozen=True)
class Enclave:
    """One process's enclave: its path, the nodes (name, topic-map role) it runs."""
    path: str
    nodes: Tuple[Tuple[str, str], ...]
    process: str


ENCLAVES: Tuple[Enclave, ...] = (
    Enclave('/k11/sim_lc', (('k11_sim', 'sim'), ('k11_lc', 'lc')), 'k11_sim sim_lc'),
    Enclave('/k11/k11_sim', (('k11_sim', 'sim'),), 'k11_sim sim_node'),
    Enclave('/k11/k11_lc', (('k11_lc', 'lc'),), 'k11_lc lc_node'),
    Enclave('/k11/k11_dx', (('k11_dx*', 'dx'),), 'k11_dx qed_node, mmae_node'),
    Enclave('/k11/k11_dx_oracle', (('k11_dx_oracle', 'oracle'),), 'k11_dx oracle_node'),
    Enclave('/k11/k11_px', (('k11_px', 'px'),), 'k11_px px_node'),
    Enclave('/k11/k11_dm', (('k11_dm', 'dm'),), 'k11_dm dm_node'),
    Enclave('/k11/k11_recorder', (('k11_mission_runner*', 'recorder'),),
            'the mission runner (python -m k11_runner, attach)'),
    Enclave('/k11/k11_bag_recorder', (('k11_bag_recorder', 'bag_recorder'),),
            'k11_bags bag_record'),
    Enclave('/k11/k11_hw_bridge', (('k11_hw_bridge', 'bridge'),), 'k11_hw bridge_node'),
    Enclave('/k11/k11_gs', (('k11_gs', 'gs'),), 'k11_gs gs_node'),
)
"""Every enclave of the project (the module docstring's table). A node name may end in
``*`` (``k11_dx*``: ``k11_dx``, ``k11_dx_2``, ...; the runner's ``k11_mission_runner_<ms>
_<pid>``): DDS permissions match topic names with fnmatch patterns."""


def enclave(path: str) -> Enclave:
    for e in ENCLAVES:
        if e.path == path:
            return e
    raise KeyError(f'no enclave {path!r}; known: {[e.path for e in ENCLAVES]}')


def dds_topic(ros_topic: str) -> str:
    """The DDS topic of a ROS topic: '/k11/plan' -> 'rt/k11/plan'."""
    return 'rt/' + ros_topic.lstrip('/')


def dds_service(ros_service: str) -> Tuple[str, str]:
    """The DDS request and reply topics of a ROS service."""
    name = ros_service.lstrip('/')
    return f'rq/{name}Request', f'rr/{name}Reply'


def ros_topics(e: Enclave) -> Dict[str, Tuple[str, ...]]:
    """The enclave's ROS topics and services from the topic map: 'publishes',
    'subscribes', 'serves', 'calls' (each sorted, no repeats)."""
    out: Dict[str, set] = {'publishes': set(), 'subscribes': set(), 'serves': set(),
                           'calls': set()}
    for _, role in e.nodes:
        row = ROLES[role]
        out['publishes'].update(row.publishes)
        out['subscribes'].update(row.subscribes)
        out['serves'].update(row.serves)
        out['calls'].update(row.calls)
    return {k: tuple(sorted(v)) for k, v in out.items()}


def dds_rules(e: Enclave) -> Tuple[List[str], List[str]]:
    """(publish, subscribe) DDS topic names the enclave is allowed, sorted: its topics,
    its services (a server subscribes the requests and publishes the replies, a client
    the other way round), every node's own services and the common topics."""
    t = ros_topics(e)
    publish = set(COMMON_PUBLISH) | {dds_topic(x) for x in t['publishes']}
    subscribe = set(COMMON_SUBSCRIBE) | {dds_topic(x) for x in t['subscribes']}
    for name in t['serves']:
        request, reply = dds_service(name)
        subscribe.add(request)
        publish.add(reply)
    for name in t['calls']:
        request, reply = dds_service(name)
        publish.add(request)
        subscribe.add(reply)
    for node, _ in e.nodes:
        for service in NODE_SERVICES:
            request, reply = dds_service(f'/{node}/{service}')
            subscribe.add(request)
            publish.add(reply)
    return sorted(publish), sorted(subscribe)


def _topics(indent: str, names: Iterable[str]) -> str:
    return '\n'.join(f'{indent}<topic>{escape(n)}</topic>' for n in names)


def permissions_xml(e: Enclave) -> str:
    """The enclave's permissions document (to be signed by the permissions CA)."""
    publish, subscribe = dds_rules(e)
    lo, hi = DOMAINS
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- {e.path}: {e.process.replace('--', '')}. Generated from the topic map
     (k11_conversions.topic_map, tools/sros2_enclaves.py): do not edit. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{escape(e.path)}">
      <subject_name>CN={escape(e.path)}</subject_name>
      <validity>
        <not_before>{VALIDITY[0]}</not_before>
        <not_after>{VALIDITY[1]}</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range>
            <min>{lo}</min>
            <max>{hi}</max>
          </id_range>
        </domains>
        <publish>
          <topics>
{_topics('            ', publish)}
          </topics>
        </publish>
        <subscribe>
          <topics>
{_topics('            ', subscribe)}
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"""


def governance_xml() -> str:
    """The domain's governance document (sros2's default rules: join access control,
    discovery and liveliness encrypted, every topic's data encrypted and access
    controlled, no unauthenticated participant)."""
    lo, hi = DOMAINS
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- The K11 graph's governance (sros2's defaults). Generated by tools/sros2_enclaves.py:
     do not edit. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range>
          <min>{lo}</min>
          <max>{hi}</max>
        </id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"""


def policy_xml() -> str:
    """Every enclave as an SROS2 policy (``ros2 security generate_artifacts -p``): per
    node its ROS topics and services, by ROS name."""
    parts = []
    for e in ENCLAVES:
        t = ros_topics(e)
        profiles = []
        for pattern, _ in e.nodes:
            node = pattern.rstrip('*')    # a policy names a node; the pattern is for DDS
            own = [f'/{node}/{s}' for s in NODE_SERVICES]
            profiles.append(
                f'        <profile ns="/" node="{escape(node)}">\n'
                f'          <topics publish="ALLOW">\n'
                + ''.join(f'            <topic>{escape(x)}</topic>\n'
                          for x in ('/rosout', '/parameter_events', *t['publishes']))
                + '          </topics>\n          <topics subscribe="ALLOW">\n'
                + ''.join(f'            <topic>{escape(x)}</topic>\n'
                          for x in ('/parameter_events', *t['subscribes']))
                + '          </topics>\n          <services reply="ALLOW">\n'
                + ''.join(f'            <service>{escape(x)}</service>\n'
                          for x in (*own, *t['serves']))
                + '          </services>\n'
                + ('          <services request="ALLOW">\n'
                   + ''.join(f'            <service>{escape(x)}</service>\n'
                             for x in t['calls'])
                   + '          </services>\n' if t['calls'] else '')
                + '        </profile>\n')
        parts.append(f'    <enclave path="{escape(e.path)}">\n      <profiles>\n'
                     + ''.join(profiles) + '      </profiles>\n    </enclave>\n')
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            "<!-- The K11 graph's SROS2 policy. Generated from the topic map "
            '(tools/sros2_enclaves.py): do not edit. -->\n'
            '<policy version="0.2.0">\n  <enclaves>\n' + ''.join(parts)
            + '  </enclaves>\n</policy>\n')


def shipped_files() -> Dict[str, str]:
    """Relative path -> content of everything under ``k11_bringup/security/``."""
    files = {'governance.xml': governance_xml(), 'policy.xml': policy_xml()}
    for e in ENCLAVES:
        files[f'enclaves{e.path}/permissions.xml'] = permissions_xml(e)
    return files


__all__: Sequence[str] = ('Enclave', 'ENCLAVES', 'enclave', 'dds_topic', 'dds_service',
                          'ros_topics', 'dds_rules', 'permissions_xml', 'governance_xml',
                          'policy_xml', 'shipped_files', 'NODE_SERVICES', 'DOMAINS')
