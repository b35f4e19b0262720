"""rosbag2 bags of K11 runs, without ROS: write, read, inspect and repair (``rosbags``).

The format is rosbag2's (metadata version 9, what Jazzy's ``ros2 bag`` writes and
reads): a bag is a folder with ``metadata.yaml`` and one storage file, MCAP
(default; zstd-compressed chunks, every message definition embedded as an MCAP
schema, so Foxglove or the ``mcap`` tools open it without our sources) or
sqlite3 (``.db3``). Each topic keeps its type, its RIHS01 type hash and the QoS
profiles its publishers offered (``offered_qos_profiles``), so a replay can offer
the same.

Messages are CDR bytes end to end: the recorder hands over what rclpy received
(``raw=True`` subscriptions), the reader gives them back for a replay to publish
as they are; ``deserialize=True`` decodes them with the type store for tools.

Types: the Jazzy type store of ``rosbags`` (standard messages) plus ``k11_msgs``
registered at run time from its ``.msg`` files (:func:`make_typestore`).

Bad input is a :class:`BagError` naming the file and the problem: a folder with
no ``metadata.yaml``, a truncated or corrupt storage file, a topic whose type is
unknown here, a type whose definition changed since recording (its hash in the
bag differs from the current one). Reading never writes anything.

Crash safety (MCAP): rosbags' writer keeps the open chunk in memory and writes
the index, footer and ``metadata.yaml`` at ``close()``. :meth:`BagWriter.flush`
writes the open chunk out (the recorder calls it every second of wall time and
at each sync block), so a process killed with SIGKILL leaves a file whose
complete chunks hold everything up to the last flush, but no footer and no
``metadata.yaml``: the readers refuse it with a message that says so, and
:func:`repair` rewrites the complete chunks into a new, closed bag (the original
is left as it is). sqlite3 bags commit only at close: a killed sqlite3
recording keeps nothing (use MCAP for recordings).
"""
from __future__ import annotations

import os
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, ReaderError, Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ['BagError', 'BagWriter', 'BagReader', 'BagMessage', 'BagInfo', 'TopicInfo',
           'make_typestore', 'k11_msg_dirs', 'qos_profile', 'header_stamp_ns', 'choose_log_time',
           'info', 'format_info', 'repair', 'RepairReport', 'STORAGES', 'COMPRESSIONS',
           'METADATA_VERSION', 'count_shortfall']

STORAGES = ('mcap', 'sqlite3')
COMPRESSIONS = ('zstd', 'none')
METADATA_VERSION = 9
"""rosbag2 metadata version written (Jazzy's): QoS profiles as a YAML list, ros_distro."""
_MCAP_MAGIC = b'\x89MCAP0\r\n'
_INFINITE_NS = 2 ** 63 - 1
_TYPESTORE_CACHE: Dict[Tuple[str, ...], Any] = {}


class BagError(ValueError):
    """A bag that cannot be read, written or repaired: the message names the file and why."""


# ----------------------------------------------------------------------------
# Types
# ----------------------------------------------------------------------------

def k11_msg_dirs() -> List[Path]:
    """Where the ``k11_msgs`` ``.msg`` files are: the install space first
    (``<prefix>/share/k11_msgs/msg`` on ``AMENT_PREFIX_PATH``, what the nodes' classes
    were generated from), else the source tree (``<workspace>/k11_msgs/msg``)."""
    found = []
    for prefix in filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)):
        candidate = Path(prefix, 'share', 'k11_msgs', 'msg')
        if candidate.is_dir():
            found.append(candidate)
            break
    source = Path(__file__).resolve().parents[3] / 'k11_msgs' / 'msg'
    if not found and source.is_dir():
        found.append(source)
    return found


def make_typestore(msg_dirs: Optional[Sequence[os.PathLike]] = None) -> Any:
    """The Jazzy type store of ``rosbags`` with every ``<pkg>/msg/*.msg`` of ``msg_dirs``
    (default :func:`k11_msg_dirs`) registered; the package name is the folder above
    ``msg``. Cached per folder list (a type store is not changed after this)."""
    dirs = [Path(d) for d in (k11_msg_dirs() if msg_dirs is None else msg_dirs)]
    key = tuple(str(d.resolve()) for d in dirs)
    if key in _TYPESTORE_CACHE:
        return _TYPESTORE_CACHE[key]
    store = get_typestore(Stores.ROS2_JAZZY)
    types: Dict[str, Any] = {}
    for folder in dirs:
        package = folder.resolve().parent.name
        files = sorted(folder.glob('*.msg'))
        if not files:
            raise BagError(f'{folder}: no .msg files (expected a <package>/msg folder)')
        for path in files:
            try:
                types.update(get_types_from_msg(path.read_text(encoding='utf-8'),
                                                f'{package}/msg/{path.stem}'))
            except Exception as exc:  # rosbags raises its own parse errors
                raise BagError(f'{path}: cannot parse the message definition: {exc}') from None
    store.register(types)
    _TYPESTORE_CACHE[key] = store
    return store


def _types_from_msgdef(msgtype: str, text: str) -> Dict[str, Any]:
    """The types of a concatenated ROS 2 message definition (rosbag2/MCAP ``ros2msg``:
    the top type, then ``====`` separated ``MSG: pkg/Name`` blocks)."""
    sep = '=' * 80 + '\n'
    blocks = text.split(sep)
    types = dict(get_types_from_msg(blocks[0], msgtype))
    for block in blocks[1:]:
        head, _, body = block.partition('\n')
        name = head.removeprefix('MSG: ').strip()
        if '/msg/' not in name:
            pkg, _, stem = name.partition('/')
            name = f'{pkg}/msg/{stem}'
        types.update(get_types_from_msg(body, name))
    return types


def header_stamp_ns(typestore: Any, msgtype: str, data: bytes) -> Optional[int]:
    """The ``header.stamp`` (or a leading ``builtin_interfaces/Time``, as in
    ``rosgraph_msgs/Clock``) of a CDR message, ns, read from its first 12 bytes
    without decoding the message; None when the type starts with neither."""
    first = _first_field_type(typestore, msgtype)
    if first not in ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time') or len(data) < 12:
        return None
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    return sec * 1_000_000_000 + nanosec


_FIRST_FIELD: Dict[Tuple[int, str], Optional[str]] = {}


def _first_field_type(typestore: Any, msgtype: str) -> Optional[str]:
    key = (id(typestore), msgtype)
    if key not in _FIRST_FIELD:
        fields = typestore.fielddefs.get(msgtype, ((), ()))[1]
        desc = fields[0][1] if fields else None
        _FIRST_FIELD[key] = desc[1] if desc and isinstance(desc[1], str) else None
    return _FIRST_FIELD[key]


def choose_log_time(stamp_ns: Optional[int], clock_ns: int, max_skew_ns: int) -> int:
    """A message's time in the bag, ns: its header stamp when it has one within
    ``max_skew_ns`` of the recorder's clock (simulated time in a simulated run), else
    the clock. A stamp far from the clock (a wall-clock stamp in a simulated run, an
    unset zero stamp late in a run) would put the message in the wrong place."""
    if stamp_ns is not None and stamp_ns >= 0 and abs(stamp_ns - clock_ns) <= max_skew_ns:
        return int(stamp_ns)
    return int(clock_ns)


def qos_profile(reliability: str = 'reliable', durability: str = 'volatile',
                history: str = 'keep_last', depth: int = 10) -> Qos:
    """A QoS profile as rosbag2 stores it (``reliable``/``best_effort``,
    ``volatile``/``transient_local``, ``keep_last``/``keep_all``); deadline, lifespan
    and lease infinite (0 = unset, as rmw reports a default profile), liveliness
    automatic."""
    def pick(enum: Any, value: str, what: str) -> Any:
        try:
            return enum[str(value).upper()]
        except KeyError:
            names = ', '.join(m.name.lower() for m in enum)
            raise ValueError(f'qos {what} {value!r}: expected one of {names}') from None
    if int(depth) < 0:
        raise ValueError(f'qos depth {depth}: expected >= 0')
    zero = QosTime(0, 0)
    return Qos(pick(QosHistory, history, 'history'), int(depth),
               pick(QosReliability, reliability, 'reliability'),
               pick(QosDurability, durability, 'durability'), zero, zero,
               QosLiveliness.AUTOMATIC, zero, False)


def count_shortfall(recorded: Mapping[str, int], published: Mapping[str, int]) -> Dict[str, Tuple[
        int, int]]:
    """topic -> (recorded, published) for every topic of ``published`` the bag holds
    fewer messages of than its publishers sent (empty: nothing lost)."""
    return {t: (int(recorded.get(t, 0)), int(n)) for t, n in published.items()
            if int(recorded.get(t, 0)) < int(n)}


# ----------------------------------------------------------------------------
# Writing
# ----------------------------------------------------------------------------

class BagWriter:
    """Write one rosbag2 bag (a new folder ``path``): topics added once, messages as
    CDR bytes with their time in ns. Use as a context manager, or ``close()``.

    ``storage``: ``mcap`` (default) or ``sqlite3``; ``compression``: ``zstd`` (MCAP:
    compressed chunks; sqlite3: per message) or ``none``. ``custom_data``: strings
    kept in ``metadata.yaml`` (``custom_data``), e.g. scenario and seed. Times on a
    topic never go backwards in the bag (a time earlier than the topic's previous
    one is raised to it), so each topic reads back in the order it was written.
    """

    def __init__(self, path: os.PathLike, storage: str = 'mcap', compression: str = 'zstd',
                 typestore: Any = None, custom_data: Optional[Mapping[str, str]] = None) -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage {storage!r}: expected one of {', '.join(STORAGES)}")
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression {compression!r}: expected one of "
                             f"{', '.join(COMPRESSIONS)}")
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: exists already; a bag is written into a new folder')
        self.storage = storage
        self.compression = compression
        self.typestore = make_typestore() if typestore is None else typestore
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=METADATA_VERSION, storage_plugin=plugin)
        if compression == 'zstd':
            mode = CompressionMode.STORAGE if storage == 'mcap' else CompressionMode.MESSAGE
            self._writer.set_compression(mode, CompressionFormat.ZSTD)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(str(key), str(value))
        try:
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f'{self.path}: cannot create the bag: {exc}') from None
        self._connections: Dict[str, Any] = {}
        self._last_ns: Dict[str, int] = {}
        self.counts: Dict[str, int] = {}
        self._closed = False

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *_: Any) -> None:
        # Closed on an error too: what was written stays a readable bag.
        self.close()

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        """Declare ``topic`` of ``msgtype`` (``pkg/msg/Name``) with the QoS profiles its
        publishers offered. A type the type store does not know is a BagError."""
        msgtype = _normal_type(msgtype)
        if topic in self._connections:
            raise BagError(f'{self.path}: topic {topic} added twice')
        if msgtype not in self.typestore.fielddefs:
            raise BagError(f'{self.path}: topic {topic}: unknown message type {msgtype!r} '
                           '(neither k11_msgs nor a Jazzy standard type)')
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore, offered_qos_profiles=list(qos))
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """One message: CDR bytes (``rclpy.serialization.serialize_message`` or a raw
        subscription's bytes) at ``stamp_ns``."""
        conn = self._connections.get(topic)
        if conn is None:
            raise BagError(f'{self.path}: topic {topic} was not added')
        stamp_ns = max(int(stamp_ns), self._last_ns.get(topic, 0))
        self._last_ns[topic] = stamp_ns
        self._writer.write(conn, stamp_ns, data)
        self.counts[topic] += 1

    def write_message(self, topic: str, stamp_ns: int, message: Any) -> None:
        """A message object of the type store (tools, tests): serialised here."""
        conn = self._connections[topic]
        self.write(topic, stamp_ns, bytes(self.typestore.serialize_cdr(message, conn.msgtype)))

    def flush(self) -> None:
        """Put everything written so far on disk as complete records (MCAP: close the
        open chunk and flush the file; sqlite3: commit), so that a crash loses only
        what comes after."""
        storage = getattr(self._writer, 'storage', None)
        if storage is None:
            return
        if self.storage == 'mcap':
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
        else:
            storage.conn.commit()

    def close(self) -> None:
        """Finish the storage file and write ``metadata.yaml`` (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()

    def abort(self) -> None:
        """Stop without finishing (what a crash leaves, for tests)."""
        self._closed = True
        self._writer.abort()


def _normal_type(msgtype: str) -> str:
    """``pkg/Name`` -> ``pkg/msg/Name``."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return msgtype


# ----------------------------------------------------------------------------
# Reading
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    count: int
    qos: Tuple[Qos, ...]
    type_hash: str
    status: str = 'ok'
    """``ok``, ``unknown type`` or ``changed since recording`` (against this type store)."""


@dataclass(frozen=True)
class BagInfo:
    path: str
    storage: str
    version: int
    compression: str
    files: Tuple[str, ...]
    size_bytes: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: Tuple[TopicInfo, ...]
    custom_data: Dict[str, str] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) * 1e-9


@dataclass(frozen=True)
class BagMessage:
    topic: str
    msgtype: str
    stamp_ns: int
    data: bytes
    message: Any = None
    """The decoded message (``deserialize=True``), a type-store object."""


def _storage_file(path: Path) -> str:
    files = [p.name for p in sorted(path.iterdir()) if p.suffix in ('.mcap', '.db3')]
    return str(path / files[0]) if files else str(path)


def _reader_error(path: Path, exc: BaseException) -> BagError:
    text = str(exc).strip() or type(exc).__name__
    if isinstance(exc, FileNotFoundError) and 'metadata' in text:
        return BagError(f'{path}: no metadata.yaml (a recording cut short, e.g. by SIGKILL, '
                        f'leaves none): try `tools/bag.py repair {path}`')
    target = _storage_file(path) if path.is_dir() else str(path)
    if 'magic' in text.lower() or 'footer' in text.lower() or 'summary' in text.lower():
        return BagError(f'{target}: not a complete MCAP file ({text}): truncated or corrupt '
                        f'(a recording cut short?); try `tools/bag.py repair {path}`')
    return BagError(f'{target}: cannot read the bag: {text}')


_READ_ERRORS = (ReaderError, OSError, ValueError, KeyError, EOFError, struct.error,
                IndexError, AssertionError)


def _zstd_module() -> Any:
    try:
        from backports import zstd
    except ImportError:  # Python >= 3.14
        from compression import zstd  # type: ignore[no-redef]
    return zstd


_ZSTD_ERRORS: Tuple[type, ...] = (_zstd_module().ZstdError,)


class BagReader:
    """Read a bag folder (or a bare ``.mcap`` / ``.db3`` file). Opening checks the
    metadata and the storage file; every error is a :class:`BagError`.

    ``check_types``: the topics read (``messages(topics=...)``) must have types this
    type store knows, with the same RIHS01 hash as recorded (a changed ``.msg`` file
    would decode the bytes wrongly); a topic that fails is a BagError naming it.
    """

    def __init__(self, path: os.PathLike, typestore: Any = None, check_types: bool = True):
        self.path = Path(path)
        self.typestore = make_typestore() if typestore is None else typestore
        self.check_types = check_types
        if not self.path.exists():
            raise BagError(f'{self.path}: no such bag (folder or file)')
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except BagError:
            raise
        except (*_READ_ERRORS, *_ZSTD_ERRORS) as exc:
            raise _reader_error(self.path, exc) from None
        except Exception as exc:  # sqlite (apsw) and other storage errors
            raise _reader_error(self.path, exc) from None
        self._conns = {c.topic: c for c in self._reader.connections}

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *_: Any) -> None:
        self.close()

    def close(self) -> None:
        if getattr(self, '_reader', None) is not None and self._reader.is_open:
            self._reader.close()

    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time) if self._reader.message_count else 0

    @property
    def end_ns(self) -> int:
        """One past the last message's time (rosbags' convention)."""
        return int(self._reader.end_time) if self._reader.message_count else 0

    @property
    def custom_data(self) -> Dict[str, str]:
        return dict(self._reader.storage.metadata.custom or {})

    def topics(self) -> Dict[str, str]:
        """topic -> message type."""
        return {t: c.msgtype for t, c in self._conns.items()}

    def counts(self) -> Dict[str, int]:
        return {t: int(c.msgcount) for t, c in self._conns.items()}

    def qos(self, topic: str) -> Tuple[Qos, ...]:
        """The QoS profiles the topic's publishers offered when it was recorded."""
        return tuple(self._conn(topic).ext.offered_qos_profiles)

    def type_hash(self, topic: str) -> str:
        return str(self._conn(topic).digest or '')

    def type_status(self, topic: str) -> str:
        conn = self._conn(topic)
        if conn.msgtype not in self.typestore.fielddefs:
            return 'unknown type'
        if conn.digest and conn.digest != self.typestore.hash_rihs01(conn.msgtype):
            return 'changed since recording'
        return 'ok'

    def check_topic(self, topic: str) -> None:
        """BagError when ``topic``'s type is unknown here or changed since recording."""
        conn = self._conn(topic)
        status = self.type_status(topic)
        if status == 'unknown type':
            raise BagError(f'{self.path}: topic {topic} has type {conn.msgtype!r}, which is '
                           'not known here (neither k11_msgs nor a Jazzy standard type)')
        if status != 'ok':
            raise BagError(
                f'{self.path}: topic {topic}: type {conn.msgtype!r} changed since recording '
                f'(hash in the bag {conn.digest}, current .msg files '
                f'{self.typestore.hash_rihs01(conn.msgtype)}); its messages would decode '
                'wrongly')

    def _conn(self, topic: str) -> Any:
        try:
            return self._conns[topic]
        except KeyError:
            raise BagError(f"{self.path}: no topic {topic} in the bag (topics: "
                           f"{', '.join(sorted(self._conns)) or 'none'})") from None

    def messages(self, topics: Optional[Iterable[str]] = None, start_offset_s: float = 0.0,
                 duration_s: Optional[float] = None,
                 deserialize: bool = False) -> Iterator[BagMessage]:
        """The messages in time order (ties in the order written): of ``topics`` (None:
        all), from ``start_offset_s`` after the bag's first message, for ``duration_s``
        (None: to the end)."""
        if start_offset_s < 0 or (duration_s is not None and duration_s < 0):
            raise ValueError(f'start_offset_s {start_offset_s} and duration_s {duration_s} '
                             'must be >= 0')
        names = list(self._conns) if topics is None else list(topics)
        conns = [self._conn(t) for t in names]
        if self.check_types or deserialize:
            for t in names:
                self.check_topic(t)
        if not conns:
            return
        start = self.start_ns + int(round(start_offset_s * 1e9))
        stop = None if duration_s is None else start + int(round(duration_s * 1e9))
        store = self.typestore
        try:
            for conn, stamp, data in self._reader.messages(conns, start=start, stop=stop):
                raw = bytes(data)
                msg = store.deserialize_cdr(raw, conn.msgtype) if deserialize else None
                yield BagMessage(conn.topic, conn.msgtype, int(stamp), raw, msg)
        except BagError:
            raise
        except (*_READ_ERRORS, *_ZSTD_ERRORS) as exc:
            raise _reader_error(self.path, exc) from None


def info(path: os.PathLike, typestore: Any = None) -> BagInfo:
    """What ``ros2 bag info`` shows: storage, files and size, start, duration, and per
    topic type, count, QoS, hash and whether this type store can decode it."""
    path = Path(path)
    with BagReader(path, typestore, check_types=False) as reader:
        meta = reader._reader
        files = [f.name for f in sorted(path.iterdir()) if f.is_file()] if path.is_dir() \
            else [path.name]
        size = sum((path / f).stat().st_size for f in files) if path.is_dir() \
            else path.stat().st_size
        storage_obj = meta.storage
        version = 0
        storage = 'mcap' if str(_storage_file(path)).endswith('.mcap') else 'sqlite3'
        if path.is_dir():
            from ruamel.yaml import YAML
            doc = YAML(typ='safe').load((path / 'metadata.yaml').read_text())
            bag = doc['rosbag2_bagfile_information']
            version = int(bag.get('version', 0))
            storage = str(bag.get('storage_identifier', storage))
        compression = 'none'
        if storage == 'mcap':
            comp = {getattr(c, 'compression', '') for s in getattr(storage_obj, 'storages',
                                                                      [storage_obj])
                    for c in getattr(s, 'chunks', [])}
            compression = ','.join(sorted(c for c in comp if c)) or 'none'
        elif meta.compression_mode:
            compression = f'{meta.compression_format} ({meta.compression_mode})'
        topics = tuple(TopicInfo(t, reader.topics()[t], reader.counts()[t], reader.qos(t),
                                 reader.type_hash(t), reader.type_status(t))
                       for t in sorted(reader.topics()))
        return BagInfo(str(path), storage, version, compression, tuple(files), size,
                       reader.start_ns, reader.end_ns, int(meta.message_count), topics,
                       reader.custom_data)


def _qos_text(profiles: Sequence[Qos]) -> str:
    if not profiles:
        return '-'
    q = profiles[0]
    hist = 'all' if q.history == QosHistory.KEEP_ALL else f'last {q.depth}'
    more = f' (+{len(profiles) - 1})' if len(profiles) > 1 else ''
    return f'{q.reliability.name.lower()}/{q.durability.name.lower()}/{hist}{more}'


def format_info(bag: BagInfo) -> str:
    lines = [f'bag:          {bag.path}',
             f'storage:      {bag.storage} (metadata version {bag.version or "-"}), '
             f'compression {bag.compression}',
             f"files:        {', '.join(bag.files)}  ({bag.size_bytes / 1e6:.3f} MB)",
             f'start:        {bag.start_ns * 1e-9:.3f} s',
             f'duration:     {bag.duration_s:.3f} s',
             f'messages:     {bag.message_count}']
    for key, value in sorted(bag.custom_data.items()):
        lines.append(f'custom_data:  {key} = {value}')
    width = max((len(t.name) for t in bag.topics), default=5)
    lines.append(f"{'topic':<{width}}  {'count':>7}  type  qos  status")
    for t in bag.topics:
        lines.append(f'{t.name:<{width}}  {t.count:>7}  {t.msgtype}  {_qos_text(t.qos)}  '
                     f'{t.status}')
    return '\n'.join(lines)


# ----------------------------------------------------------------------------
# Repair (MCAP)
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class RepairReport:
    source: str
    output: str
    messages: int
    chunks: int
    topics: Dict[str, int]
    dropped_bytes: int
    """Bytes after the last complete record (the part a crash cut off)."""


def _mcap_file(path: Path) -> Path:
    if path.is_file():
        return path
    files = sorted(path.glob('*.mcap'))
    if not files:
        raise BagError(f'{path}: no .mcap file to repair (repair handles MCAP bags; a '
                       'killed sqlite3 recording keeps nothing)')
    if len(files) > 1:
        raise BagError(f"{path}: several .mcap files ({', '.join(f.name for f in files)}); "
                       'repair one at a time')
    return files[0]


def _str(buf: memoryview, pos: int) -> Tuple[str, int]:
    (n,) = struct.unpack_from('<I', buf, pos)
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8'), pos + 4 + n


def _scan_records(buf: memoryview, pos: int, end: int, out: Dict[str, Any]) -> int:
    """Walk MCAP records in ``buf[pos:end]`` (schemas, channels, messages, chunks);
    returns where the last complete record ends."""
    while pos + 9 <= end:
        opcode = buf[pos]
        (length,) = struct.unpack_from('<Q', buf, pos + 1)
        body = pos + 9
        if body + length > end:
            break
        rec = buf[body:body + length]
        if opcode == 0x03:  # schema: id, name, encoding, data
            (sid,) = struct.unpack_from('<H', rec, 0)
            name, p = _str(rec, 2)
            encoding, p = _str(rec, p)
            (n,) = struct.unpack_from('<I', rec, p)
            out['schemas'][sid] = (name, encoding, bytes(rec[p + 4:p + 4 + n]).decode())
        elif opcode == 0x04:  # channel: id, schema id, topic, encoding, metadata map
            cid, sid = struct.unpack_from('<HH', rec, 0)
            topic, p = _str(rec, 4)
            encoding, p = _str(rec, p)
            (n,) = struct.unpack_from('<I', rec, p)
            p += 4
            meta, stop = {}, p + n
            while p < stop:
                k, p = _str(rec, p)
                v, p = _str(rec, p)
                meta[k] = v
            out['channels'][cid] = (sid, topic, encoding, meta)
        elif opcode == 0x05:  # message: channel, sequence, log time, publish time, data
            cid, _seq, log_time = struct.unpack_from('<HIQ', rec, 0)
            out['messages'].append((log_time, cid, bytes(rec[22:])))
        elif opcode == 0x06:  # chunk
            _start, _end, usize, _crc = struct.unpack_from('<QQQI', rec, 0)
            compression, p = _str(rec, 28)
            (csize,) = struct.unpack_from('<Q', rec, p)
            data = bytes(rec[p + 8:p + 8 + csize])
            if compression == 'zstd':
                data = _zstd_decompress(data)
            elif compression == 'lz4':
                import lz4.frame
                data = lz4.frame.decompress(data)
            elif compression:
                raise BagError(f'unsupported chunk compression {compression!r}')
            if len(data) != usize:
                raise BagError('a chunk decompresses to the wrong size')
            out['compression'].add(compression)
            inner = memoryview(data)
            if _scan_records(inner, 0, len(inner), out) != len(inner):
                raise BagError('a chunk holds an incomplete record')
            out['chunks'] += 1
        elif opcode == 0x02:  # footer: a complete file
            return body + length
        pos = body + length
    return pos


def _zstd_decompress(data: bytes) -> bytes:
    return _zstd_module().decompress(data)


def repair(path: os.PathLike, output: Optional[os.PathLike] = None,
           typestore: Any = None) -> RepairReport:
    """Rewrite the complete records of an MCAP bag (say, one whose recorder was killed:
    no footer, no ``metadata.yaml``) into a new, closed bag at ``output`` (default:
    ``<bag>.repaired``), with the QoS profiles and message definitions the file holds.
    The source is not touched. A BagError when nothing can be recovered or ``output``
    exists."""
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag (folder or file)')
    source = _mcap_file(path)
    out_path = Path(output) if output is not None else path.with_name(path.name + '.repaired')
    if out_path.exists():
        raise BagError(f'{out_path}: exists already; choose another output')
    raw = source.read_bytes()
    if not raw.startswith(_MCAP_MAGIC):
        raise BagError(f'{source}: not an MCAP file (no MCAP magic at the start)')
    found: Dict[str, Any] = {'schemas': {}, 'channels': {}, 'messages': [], 'chunks': 0,
                             'compression': set()}
    buf = memoryview(raw)
    try:
        end = _scan_records(buf, len(_MCAP_MAGIC), len(raw), found)
    except BagError as exc:
        raise BagError(f'{source}: {exc}') from None
    except (struct.error, UnicodeDecodeError, *_ZSTD_ERRORS) as exc:
        raise BagError(f'{source}: corrupt record ({exc}); nothing repaired') from None
    if not found['channels']:
        raise BagError(f'{source}: no complete chunk with channels (cut short before the '
                       'first flush); nothing to repair')
    store = make_typestore() if typestore is None else typestore
    compression = 'zstd' if 'zstd' in found['compression'] else 'none'
    counts: Dict[str, int] = {}
    # Written beside the output and renamed at the end: a failure leaves nothing.
    # (the storage file takes its folder's name, so the folder's name is kept).
    tmp_dir = out_path.with_name(f'.{out_path.name}.partial')
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    tmp_path = tmp_dir / out_path.name
    writer = BagWriter(tmp_path, 'mcap', compression, store,
                       custom_data={'k11.repaired_from': str(source)})
    try:
        conns = {}
        for cid, (sid, topic, _enc, meta) in sorted(found['channels'].items()):
            if sid not in found['schemas']:
                raise BagError(f'{source}: channel {topic} names schema {sid}, which the '
                               'file does not hold')
            msgtype, _senc, msgdef = found['schemas'][sid]
            qos = parse_qos(meta.get('offered_qos_profiles', ''))
            try:
                recorded = get_typestore(Stores.EMPTY)
                recorded.register(_types_from_msgdef(msgtype, msgdef))
                rihs01 = recorded.hash_rihs01(msgtype)
            except Exception:  # a definition rosbags cannot parse: hash the current one
                rihs01 = store.hash_rihs01(msgtype) if msgtype in store.fielddefs else ''
            conns[cid] = writer._writer.add_connection(topic, msgtype, msgdef=msgdef,
                                                       rihs01=rihs01 or 'RIHS01_' + '0' * 64,
                                                       offered_qos_profiles=qos)
        for log_time, cid, data in sorted(found['messages'], key=lambda m: m[0]):
            conn = conns.get(cid)
            if conn is None:
                continue
            writer._writer.write(conn, log_time, data)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
        writer.close()
        tmp_path.rename(out_path)
        tmp_dir.rmdir()
    except BaseException:
        writer.abort()
        shutil.rmtree(tmp_dir, ignore_errors=True)
        raise
    return RepairReport(str(source), str(out_path), sum(counts.values()), found['chunks'],
                        counts, len(raw) - end)



# ----------------------------------------------------------------------------
# Replay schedules (the replay node's bookkeeping, ROS-free)
# ----------------------------------------------------------------------------

def iter_blocks(messages: Iterable[BagMessage], period_s: float,
                start_ns: int = 0) -> Iterator[Tuple[int, int, List[BagMessage]]]:
    """Cut a time-ordered message stream into sync blocks as the simulator makes them:
    block k holds the messages with time in [end(k-1), end(k)), end(k) = k * period.
    Yields ``(k, end_ns, messages)`` from the first block that ends after ``start_ns``
    (its first block collects everything before its end) to the block of the last
    message; empty blocks in between are yielded too (time advances through them)."""
    if not period_s > 0:
        raise ValueError(f'block period_s {period_s}: expected > 0')
    period_ns = int(round(period_s * 1e9))
    index = max(0, start_ns) // period_ns + 1
    held: List[BagMessage] = []
    for msg in messages:
        while msg.stamp_ns >= index * period_ns:
            yield index, index * period_ns, held
            held = []
            index += 1
        held.append(msg)
    if held:
        yield index, index * period_ns, held


class PlaybackClock:
    """Bag time as a function of wall time for a timed replay: ``rate`` bag seconds per
    wall second from ``start_ns`` on, stopped while paused. Times in ns."""

    def __init__(self, start_ns: int, rate: float, wall_ns: int) -> None:
        if not rate > 0:
            raise ValueError(f'rate {rate}: expected > 0')
        self.rate = float(rate)
        self._bag_ns = int(start_ns)
        self._wall_ns = int(wall_ns)
        self.paused = False

    def now(self, wall_ns: int) -> int:
        if self.paused:
            return self._bag_ns
        return self._bag_ns + int((wall_ns - self._wall_ns) * self.rate)

    def set_paused(self, paused: bool, wall_ns: int) -> None:
        if paused == self.paused:
            return
        self._bag_ns = self.now(wall_ns)
        self._wall_ns = int(wall_ns)
        self.paused = paused
