"""The run's watch for strangers on its ROS domain (ROS-free; issue 22).

Another publisher on a run's domain (a second tool, a stale node, a teammate's script, a
buggy node under test, a second run) could change the result or steer the rover. A
message cannot be traced to its sender (rclpy's ``MessageInfo`` carries no publisher
id), but the ROS graph lists every publisher of a topic with its node's name and its
endpoint id (GID). The runner knows its graph, so it can name the strangers:

* **Who may publish what.** Each process of the graph is one or more **slots**
  (:class:`Slot`: the process label, the node's role in the topic map, its node name when
  known): ``k11_sim sim_lc`` is the nodes ``k11_sim`` (the simulator) and ``k11_lc`` (the
  controller); ``k11_dx``, ``k11_dx_2``, ... are diagnosers, ``k11_px`` the prognoser,
  ``k11_dm`` the decision maker, ``k11_dx_oracle`` the oracle, ``k11_bag_recorder`` the bag
  recorder, the runner's own node the recorder (:func:`graph_slots`). A slot's node may
  publish, of the topics the run reads (``k11_conversions.topic_map.RUN_READS``), those of
  its role's row of the topic map; a process of no known role, any of them.
* **Names learnt.** A command line (``--dx "python my_dx.py"``) does not say its node's
  name (the n-th, n >= 2, is remapped to ``k11_dx_<n>``, so that one is known): its slot
  takes the first node that is no other slot's and publishes one of its role's topics;
  a process of no role and no name takes any such node, until simulated time starts.
* **Strangers** (:class:`Stranger`): a publisher on a topic the run reads whose node is
  no slot's; a slot's node publishing a topic its role does not; a second publisher under
  the name of one of the run's nodes (the endpoints a node has within
  :data:`PIN_WINDOW_S` of its first are its own; a later one with a new id under that
  name is another process's). Discovery may show an endpoint for a moment before its
  node's name (``_NODE_NAME_UNKNOWN_``): such an endpoint is a stranger only once it has
  stayed so for :data:`UNNAMED_GRACE_S` (a plain DDS writer, no ROS node).
* **One run per domain of a machine** (:class:`DomainLock`): an ``flock`` on
  ``<tmp>/k11-ros-domain-<id>.lock`` decides at once between two runs of this machine,
  which discovery may not show each other in time on a loaded machine.
* **Who was first.** Each runner names its nodes with its start time,
  ``k11_mission_runner_<unix ms>_<pid>`` (and its domain probe ``k11_domain_probe_...``,
  :func:`runner_node_name`). A runner that sees an earlier runner's node is the newcomer
  and yields (:attr:`Verdict.older_run`); it publishes nothing and acknowledges no block
  0 before it has watched for :data:`START_CLEAR_S` and for :data:`OWN_GRAPH_CLEAR_S`
  after it has seen every node of its own graph (:meth:`GraphWatch.start_clear`; its
  simulator holds at t = 0), so its graph stays inert until then; a SyncBlock of another
  simulator arriving meanwhile stops it too (``Recorder.foreign_block_before_start``).
  While a later runner's node is on the graph (or was within :data:`NEWCOMER_GRACE_S`),
  strangers are held, not reported, until they have been there for that long, and so is
  a second copy of one of the run's own nodes (a newcomer's simulator, still at block 0):
  a newcomer withdraws on its own within a few seconds.

:class:`GraphWatch` is the bookkeeping; :func:`observe` reads the graph from a node
(anything with rclpy's ``get_publishers_info_by_topic`` and
``get_node_names_and_namespaces``). The runner looks every :data:`WATCH_PERIOD_S` of wall
time for the whole run, and once more at its end: a stranger before simulated time starts
means the domain is in use (exit 2); after, the run was disturbed (exit 7,
:data:`EXIT_DISTURBED`).
"""
from __future__ import annotations

import datetime
import fcntl
import os
import re
import shlex
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Set, Tuple

from k11_conversions.topic_map import ROLES, RUN_READS

from .graph import Graph, ProcessSpec

EXIT_DISTURBED = 7
"""The runner's exit code when a stranger published on a topic the run reads."""
WATCH_PERIOD_S = 0.5
"""Wall time between two looks at the graph."""
PIN_WINDOW_S = 3.0
"""A node's endpoints on a topic first seen within this wall time of its first are its own."""
NEWCOMER_GRACE_S = 10.0
"""Wall time a later runner's graph is given to withdraw before its nodes count as strangers."""
UNNAMED_GRACE_S = 5.0
"""Wall time an endpoint may stay without a node name before it counts as a stranger's:
discovery shows an endpoint before its node's name (``_NODE_NAME_UNKNOWN_``) for a moment;
a plain DDS writer, not a ROS node, keeps it."""
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
START_CLEAR_S = 2.5
"""Wall time the runner watches the domain from its own node before it publishes the
mission and acknowledges block 0 (its simulator cannot advance before): a run that
finds an earlier one in that time stops with nothing of it in the other run's graph."""
OWN_GRAPH_CLEAR_S = 1.5
"""And wall time it watches after it has seen every named node of its own graph: on a
loaded machine discovery may take longer than START_CLEAR_S, but the nodes of an earlier
run, which were there before this run's, are seen by the time this run's own (started
after its runner) are, or soon after (:meth:`GraphWatch.start_clear`)."""
RUNNER_NODE = 'k11_mission_runner'
PROBE_NODE = 'k11_domain_probe'
_STAMPED = re.compile(rf'^({RUNNER_NODE}|{PROBE_NODE})_(\d+)_(\d+)$')

LABEL_ROLES = (('k11_dx_oracle', 'oracle'), ('k11_bag_recorder', 'bag_recorder'),
               ('k11_gs', 'gs'))
"""Process labels of the runner's added processes and their roles."""
EXECUTABLE_NODES: Dict[Tuple[str, str], Tuple[Tuple[str, str], ...]] = {
    # (package, executable) -> its nodes' default (name, role); one entry = renameable
    ('k11_sim', 'sim_lc'): (('k11_sim', 'sim'), ('k11_lc', 'lc')),
    ('k11_sim', 'sim_node'): (('k11_sim', 'sim'),),
    ('k11_lc', 'lc_node'): (('k11_lc', 'lc'),),
    ('k11_dx', 'qed_node'): (('k11_dx', 'dx'),),
    ('k11_dx', 'mmae_node'): (('k11_dx', 'dx'),),
    ('k11_dx', 'oracle_node'): (('k11_dx_oracle', 'oracle'),),
    ('k11_px', 'px_node'): (('k11_px', 'px'),),
    ('k11_dm', 'dm_node'): (('k11_dm', 'dm'),),
    ('k11_bags', 'bag_record'): (('k11_bag_recorder', 'bag_recorder'),),
    ('k11_hw', 'bridge_node'): (('k11_hw_bridge', 'bridge'),),
    ('k11_gs', 'gs_node'): (('k11_gs', 'gs'),),
}


def runner_node_name(prefix: str, started_ms: int, pid: int) -> str:
    """A runner's node name carrying its start: ``<prefix>_<unix ms>_<pid>``."""
    return f'{prefix}_{int(started_ms)}_{int(pid)}'


def runner_stamp(name: str) -> Optional[Tuple[int, int]]:
    """(start ms, pid) of a runner's node name, None for any other name."""
    m = _STAMPED.match(name.rsplit('/', 1)[-1])
    return (int(m.group(2)), int(m.group(3))) if m else None


def qualified(name: str, namespace: Optional[str] = '/') -> str:
    """The fully qualified node name, '/ns/name'."""
    ns = '/' + (namespace or '/').strip('/')
    return (ns.rstrip('/') + '/' + name.lstrip('/')) if name else ns


@dataclass(frozen=True)
class Publisher:
    """One publisher endpoint seen on the graph."""
    topic: str
    node: str
    namespace: str = '/'
    gid: str = ''

    @property
    def fq_node(self) -> str:
        return qualified(self.node, self.namespace)


@dataclass(frozen=True)
class Slot:
    """A node the graph expects: its process ``label``, its ``role`` (a row of the topic
    map; None = unknown: it may publish any topic) and its fully qualified ``node`` name
    (None: learnt when it appears)."""
    label: str
    role: Optional[str]
    node: Optional[str] = None
    sure: bool = True
    """The node has this name for certain (a package's executable, named by the graph or
    by its package): False for a command line's ``__node:=`` remap, which a wrapper
    script may not pass on. Only sure names gate the start (:meth:`GraphWatch.start_clear`)."""

    def may_publish(self, topic: str) -> bool:
        return self.role is None or topic in ROLES[self.role].publishes

    def what(self) -> str:
        return 'a process of no known role' if self.role is None else ROLES[self.role].what


@dataclass(frozen=True)
class Stranger:
    """A publisher on a topic the run reads that is not the run's own."""
    topic: str
    node: str
    gid: str
    reason: str

    def line(self) -> str:
        return f"a stranger publishes on {self.topic} (node '{self.node}': {self.reason})"


@dataclass(frozen=True)
class Verdict:
    """One look: ``strangers`` to report now, ``held`` (seen, tolerated for now: a later
    run may withdraw), ``older_run`` (an earlier runner's node: this run is the newcomer;
    '' = none)."""
    strangers: Tuple[Stranger, ...] = ()
    held: Tuple[Stranger, ...] = ()
    older_run: str = ''


def _remapped(cmd: Sequence[str], what: str) -> Optional[str]:
    """The value of a ``__node:=`` / ``__ns:=`` remap in a command line."""
    for word in cmd:
        if word.startswith(f'{what}:='):
            return word.split(':=', 1)[1]
    return None


def label_role(label: str) -> Optional[str]:
    """The role of a process by its label (k11_dx, k11_dx_<n>, k11_px, k11_dm, ...)."""
    for name, role in LABEL_ROLES:
        if label == name:
            return role
    for role in ('dx', 'px', 'dm'):
        if label == f'k11_{role}' or label.startswith(f'k11_{role}_'):
            return role
    return None


def process_slots(spec: ProcessSpec) -> List[Slot]:
    """The nodes one process of the graph runs (module docstring)."""
    role = label_role(spec.label)
    if spec.kind == 'node':
        defaults = EXECUTABLE_NODES.get((spec.package, spec.executable), ())
        if spec.node_name:
            roles = {r for _, r in defaults}
            node_role = role or (roles.pop() if len(roles) == 1 else None)
            return [Slot(spec.label, node_role, qualified(spec.node_name, spec.namespace))]
        if len(defaults) == 1:
            (name, default_role), = defaults
            return [Slot(spec.label, role or default_role, qualified(name, spec.namespace))]
        if defaults:
            return [Slot(spec.label, r, qualified(n, spec.namespace)) for n, r in defaults]
        return [Slot(spec.label, role, None)]
    cmd = list(spec.cmd)
    if len(cmd) == 1:
        try:
            cmd = shlex.split(cmd[0])
        except ValueError:
            pass
    name = _remapped(cmd, '__node')
    return [Slot(spec.label, role, qualified(name, _remapped(cmd, '__ns')) if name else None,
                 sure=False)]


def graph_slots(graph: Graph, own_node: str) -> Tuple[Slot, ...]:
    """Every node the run expects: the graph's processes' and the runner's own (the
    recorder ``own_node``)."""
    slots = [Slot('k11_recorder', 'recorder', qualified(own_node))]
    for spec in graph.processes:
        slots += process_slots(spec)
    return tuple(slots)


@dataclass
class _Pin:
    first_s: float
    gids: Set[str] = field(default_factory=set)


class GraphWatch:
    """The bookkeeping of the watch (module docstring). ``slots``: :func:`graph_slots`;
    ``own_node``: the runner's node name (its start stamp decides who was first)."""

    def __init__(self, slots: Sequence[Slot], own_node: str,
                 clock: Callable[[], float] = time.monotonic,
                 pin_window_s: float = PIN_WINDOW_S,
                 grace_s: float = NEWCOMER_GRACE_S,
                 unnamed_grace_s: float = UNNAMED_GRACE_S) -> None:
        self.slots = list(slots)
        self.own = qualified(own_node)
        self.own_stamp = runner_stamp(own_node)
        self.clock = clock
        self.pin_window_s = float(pin_window_s)
        self.grace_s = float(grace_s)
        self.unnamed_grace_s = float(unnamed_grace_s)
        self.learnt: Dict[int, str] = {}         # slot index -> node, for slots unnamed
        self._pins: Dict[Tuple[str, str], _Pin] = {}
        self._seen: Dict[Tuple[str, str, str], float] = {}   # stranger key -> first seen
        self._newcomer_at: Optional[float] = None
        self.reported: List[Stranger] = []       # every stranger reported, once each
        self.created_s = self.clock()
        self.own_nodes = sorted({s.node for s in self.slots
                                 if s.node and s.sure and s.node != self.own})
        self.unseen: List[str] = list(self.own_nodes)   # of own_nodes, not on the graph yet
        self.own_graph_seen_s: Optional[float] = None   # when the last of them appeared

    def see_own_graph(self, nodes: Iterable[Tuple[str, str]]) -> None:
        """Note which nodes of the run's own graph the graph's nodes (name, namespace) show
        (:meth:`look` does it too; the runner calls it on its own, so the start does not
        hang on the stranger verdict)."""
        present = {qualified(name, namespace) for name, namespace in nodes}
        self.unseen = [n for n in self.own_nodes if n not in present]
        if self.unseen:
            self.own_graph_seen_s = None
        elif self.own_graph_seen_s is None:
            self.own_graph_seen_s = self.clock()

    def start_clear(self, start_clear_s: float = START_CLEAR_S,
                    own_graph_clear_s: float = OWN_GRAPH_CLEAR_S) -> bool:
        """True once this run may publish its mission and pass t = 0: ``start_clear_s``
        since the watch began and ``own_graph_clear_s`` since :meth:`see_own_graph` last
        found a node of the run's own graph missing (every node of a slot whose name is
        sure: a command line's remap is not, a wrapper may not pass it on).
        Discovery that is slow enough to hide an earlier run hides this run's own nodes
        too, so the wait grows with the machine's load instead of being a fixed guess."""
        now = self.clock()
        return (now - self.created_s >= start_clear_s and self.own_graph_seen_s is not None
                and now - self.own_graph_seen_s >= own_graph_clear_s)

    def node_slots(self, node: str) -> List[Slot]:
        """The slots whose node is ``node`` (named, or learnt)."""
        return [s for k, s in enumerate(self.slots) if (s.node or self.learnt.get(k)) == node]

    def _learn(self, node: str, topic: str, started: bool) -> Optional[Slot]:
        """Give ``node`` to the first slot without a name that may publish ``topic``."""
        for k in sorted(range(len(self.slots)), key=lambda i: self.slots[i].label):
            slot = self.slots[k]
            if slot.node is not None or k in self.learnt or (slot.role is None and started):
                continue
            if slot.may_publish(topic):
                self.learnt[k] = node
                return slot
        return None

    def look(self, publishers: Iterable[Publisher], nodes: Iterable[Tuple[str, str]] = (),
             started: bool = False) -> Verdict:
        """One look at the graph: the publishers of the topics the run reads, every node
        (name, namespace), and whether simulated time has started."""
        now = self.clock()
        nodes = list(nodes)
        self.see_own_graph(nodes)
        older = ''
        for name, namespace in nodes:
            stamp = runner_stamp(name)
            if stamp is None or qualified(name, namespace) == self.own:
                continue
            if self.own_stamp is not None and stamp < self.own_stamp:
                older = older or qualified(name, namespace)
            else:
                self._newcomer_at = now
        found: List[Stranger] = []
        copies: Set[Tuple[str, str, str]] = set()    # a second copy of one of our nodes
        named = {s.node for s in self.slots if s.node}
        for pub in sorted(publishers, key=lambda p: (p.topic, p.fq_node, p.gid)):
            if pub.topic not in RUN_READS:
                continue
            node = pub.fq_node
            slots = self.node_slots(node)
            if not slots and node not in named and UNKNOWN_NODE not in node:
                slot = self._learn(node, pub.topic, started)
                slots = [slot] if slot is not None else []
            if not slots:
                stamp = runner_stamp(node)
                why = ("another run's node" if stamp is not None else 'no node of the run')
                found.append(Stranger(pub.topic, node, pub.gid, why))
                continue
            if not any(s.may_publish(pub.topic) for s in slots):
                slot = slots[0]
                found.append(Stranger(pub.topic, node, pub.gid,
                                      f'the node of {slot.label}, {slot.what()}, which does '
                                      f'not publish {pub.topic}'))
                continue
            pin = self._pins.setdefault((pub.topic, node), _Pin(now))
            if pub.gid not in pin.gids:
                if now - pin.first_s <= self.pin_window_s:
                    pin.gids.add(pub.gid)
                else:
                    found.append(Stranger(pub.topic, node, pub.gid,
                                          f'a second publisher under the name of the node of '
                                          f'{slots[0].label}, which appeared after it'))
                    copies.add((pub.topic, node, pub.gid))
        keys = {(s.topic, s.node, s.gid) for s in found}
        self._seen = {k: t for k, t in self._seen.items() if k in keys}
        for k in keys:
            self._seen.setdefault(k, now)
        tolerant = self._newcomer_at is not None and now - self._newcomer_at < self.grace_s
        report, held = [], []
        for s in found:
            key = (s.topic, s.node, s.gid)
            age = now - self._seen[key]
            if ((tolerant or key in copies) and age < self.grace_s) or (
                    UNKNOWN_NODE in s.node and age < self.unnamed_grace_s):
                held.append(s)
            else:
                report.append(s)
        for s in report:
            if s not in self.reported:
                self.reported.append(s)
        return Verdict(tuple(report), tuple(held), older)


def _gid(info: Any) -> str:
    gid = getattr(info, 'endpoint_gid', b'')
    try:
        return bytes(gid).hex()
    except (TypeError, ValueError):
        return str(gid)


def observe(node: Any, topics: Iterable[str] = RUN_READS
            ) -> Tuple[List[Publisher], List[Tuple[str, str]]]:
    """The publishers of ``topics`` and every node (name, namespace) as ``node`` (an rclpy
    node) sees the graph now."""
    publishers = [Publisher(topic, info.node_name, info.node_namespace, _gid(info))
                  for topic in sorted(topics)
                  for info in node.get_publishers_info_by_topic(topic)]
    return publishers, list(node.get_node_names_and_namespaces())


def domain_use(publishers: Iterable[Publisher], nodes: Iterable[Tuple[str, str]],
               own_node: str) -> str:
    """Why a domain is in use for a run about to start ('' = free): a publisher on a
    topic the run reads (but a later run's recorder, which yields), or an earlier
    runner's node (its probe or its recorder)."""
    own_stamp = runner_stamp(own_node)
    for pub in sorted(publishers, key=lambda p: (p.topic, p.fq_node)):
        if pub.topic not in RUN_READS or pub.fq_node == qualified(own_node):
            continue
        stamp = runner_stamp(pub.node)
        if stamp is not None and own_stamp is not None and stamp > own_stamp:
            continue     # a later run's recorder: that run yields to this one
        return f"{pub.topic} is published by node '{pub.fq_node}'"
    for name, namespace in sorted(nodes):
        stamp = runner_stamp(name)
        if stamp is not None and own_stamp is not None and stamp < own_stamp:
            return f"an earlier run's node '{qualified(name, namespace)}' is on it"
    return ''


class DomainLock:
    """One run at a time on a ROS domain of this machine: an exclusive ``flock`` on
    ``<tmp>/k11-ros-domain-<id>.lock``, held for the run, released when it ends (or its
    process dies). The runner discovers other graphs on ROS, but two runs starting within
    a second of each other on a loaded machine may not see each other's probes in time;
    the lock decides at once. (The runner's nodes discover only this machine:
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.)"""

    def __init__(self, domain_id: int, directory: Optional[str] = None) -> None:
        self.path = os.path.join(directory or tempfile.gettempdir(),
                                 f'k11-ros-domain-{int(domain_id)}.lock')
        self._fd: Optional[int] = None

    def acquire(self) -> str:
        """'' when this run holds the domain now, else who holds it (or why it cannot
        be locked)."""
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        except PermissionError:
            try:
                fd = os.open(self.path, os.O_RDONLY)    # another user's file: lock it read
            except OSError as exc:
                return f'its lock file {self.path} cannot be opened ({exc.strerror})'
        except OSError as exc:
            return f'its lock file {self.path} cannot be opened ({exc.strerror})'
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                holder = os.pread(fd, 200, 0).decode(errors='replace').strip()
            except OSError:
                holder = ''
            os.close(fd)
            return f"another run holds it ({holder or 'lock ' + self.path})"
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (f'run pid {os.getpid()} since '
                           f"{datetime.datetime.now().isoformat(timespec='seconds')}\n"
                           ).encode(), 0)
        except OSError:
            pass    # a read-only lock file: locked all the same
        self._fd = fd
        return ''

    def release(self) -> None:
        if self._fd is not None:
            try:
                os.close(self._fd)
            finally:
                self._fd = None

    def __del__(self) -> None:
        self.release()


__all__: Sequence[str] = ('DomainLock',
    'EXIT_DISTURBED', 'WATCH_PERIOD_S', 'PIN_WINDOW_S', 'NEWCOMER_GRACE_S', 'UNNAMED_GRACE_S',
    'START_CLEAR_S', 'OWN_GRAPH_CLEAR_S',
    'RUNNER_NODE',
    'PROBE_NODE', 'runner_node_name', 'runner_stamp', 'qualified', 'Publisher', 'Slot',
    'Stranger', 'Verdict', 'label_role', 'process_slots', 'graph_slots', 'GraphWatch',
    'observe', 'domain_use')
