"""rosbag2 bags (storage ``mcap``, CDR, message definitions embedded), written and read
without ROS.

The recorder node writes the serialized bytes exactly as received; the offline mode writes
bytes serialized by the rosbags typestore. Both go through :class:`BagWriter`, so both bags
have the same layout. Chunks are flushed to the OS as soon as they close, so after a hard
kill everything up to the last complete chunk is on disk (``crane-sim bag repair`` rebuilds
the index and metadata.yaml from it).

:class:`BagWriter` writes the MCAP file and metadata.yaml itself, record for record what
``rosbags.rosbag2.Writer`` (version 9, storage mcap, no compression) writes (test_bag checks
the files byte for byte), without importing ``rosbags.rosbag2`` and ruamel.yaml and without
dumping YAML per topic (about 0.2 s of a run). Reading goes through ``rosbags``.
"""

from __future__ import annotations

import re
import shutil
import struct
from collections.abc import Iterable, Iterator
from io import BytesIO
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from crane_sim.io.msgtypes import (
    contract_types,
    typestore,
    typestore_for_definition,
    writer_typestore,
)
from crane_sim.io.topics import BY_NAME, TopicSpec

if TYPE_CHECKING:  # pragma: no cover
    from rosbags.rosbag2 import Reader

#: bytes of uncompressed messages after which a chunk is closed and flushed
CHUNK_BYTES = 64 * 1024


class BagError(RuntimeError):
    """A bag is missing, truncated, corrupt or lacks a topic. ``str()`` is one line."""


def offered_qos(spec: TopicSpec) -> Qos:
    """The QoS profile a live publisher of ``spec`` offers (as rosbag2 records it)."""
    infinite = QosTime(9223372036, 854775807)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=spec.depth,
        reliability=(
            QosReliability.RELIABLE
            if spec.reliability == "reliable"
            else QosReliability.BEST_EFFORT
        ),
        durability=(
            QosDurability.TRANSIENT_LOCAL
            if spec.durability == "transient_local"
            else QosDurability.VOLATILE
        ),
        deadline=infinite,
        lifespan=infinite,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=infinite,
        avoid_ros_namespace_conventions=False,
    )


LIBRARY = "crane_sim"
"""the MCAP header's library field of the bags we write."""
_MCAP_MAGIC = b"\x89MCAP\x30\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")
_ROSBAGS_CHUNK_LIMIT = 2**20
"""bytes after which rosbags' writer closes a chunk (ours closes earlier, ``chunk_bytes``)."""


def _u16(value: int) -> bytes:
    return value.to_bytes(2, "little")


def _u32(value: int) -> bytes:
    return value.to_bytes(4, "little")


def _u64(value: int) -> bytes:
    return value.to_bytes(8, "little")


def _str(text: str) -> bytes:
    data = text.encode()
    return _u32(len(data)) + data


def _record(op: int, body: bytes) -> bytes:
    return bytes((op,)) + _u64(len(body)) + body


class _Chunk:
    """The pending MCAP chunk: its records, time range and message index."""

    def __init__(self) -> None:
        self.bio = BytesIO()
        self.start = 2**63 - 1
        self.end = 0
        self.index: dict[int, list[tuple[int, int]]] = {}


class BagWriter:
    """Write a rosbag2 directory ``path`` (must not exist) with one ``.mcap`` file.

    ``write(topic, stamp_ns, raw_cdr)``; topics are registered on first use from
    :mod:`crane_sim.io.topics` (or explicitly with :meth:`add_topic`). Call :meth:`close`
    (or use as a context manager) to write the MCAP summary and metadata.yaml.
    """

    VERSION = 9
    """rosbag2 metadata version."""

    def __init__(self, path: str | Path, chunk_bytes: int = CHUNK_BYTES, library: str = LIBRARY):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path}: output bag already exists (refusing to overwrite)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except FileExistsError:
            raise BagError(
                f"{self.path}: output bag already exists (refusing to overwrite)"
            ) from None
        self.mcap_path = self.path / f"{self.path.name}.mcap"
        self._file = self.mcap_path.open("xb")
        self._file.write(_MCAP_MAGIC + _record(0x01, _str("ros2") + _str(library)))
        self._schemas: dict[str, int] = {}  # msgtype -> schema id
        self._schema_records: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._chunk = _Chunk()
        self._connections: dict[str, int] = {}  # topic -> channel id
        self._topics: list[tuple[str, str, list[Qos], str]] = []  # topic, type, qos, hash
        self._counts_by_id: dict[int, int] = {}
        self.counts: dict[str, int] = {}
        self._chunk_bytes = chunk_bytes
        self._min_stamp = 2**63 - 1
        self._max_stamp = 0
        self._closed = False

    def add_topic(self, topic: str, msgtype: str, qos: Qos | None = None) -> None:
        if topic in self._connections:
            return
        spec = BY_NAME.get(topic)
        if qos is None and spec is not None and spec.msgtype == msgtype:
            qos = offered_qos(spec)
        known = contract_types().definitions.get(msgtype)
        if known is not None:
            msgdef, rihs01 = known
        else:  # not a contract type (a recorder may record others): the full store
            msgdef, rihs01 = (
                typestore().generate_msgdef(msgtype, ros_version=2)[0],
                typestore().hash_rihs01(msgtype),
            )
        profiles = [qos] if qos else []
        channel_id = len(self._topics) + 1
        if msgtype not in self._schemas:
            self._schemas[msgtype] = schema_id = len(self._schemas) + 1
            record = _record(0x03, _u16(schema_id) + _str(msgtype) + _str("ros2msg") + _str(msgdef))
            self._schema_records.append(record)
            self._chunk.bio.write(record)
        metadata = _str("offered_qos_profiles") + _str(_qos_yaml(profiles))
        record = _record(
            0x04,
            _u16(channel_id)
            + _u16(self._schemas[msgtype])
            + _str(topic)
            + _str("cdr")
            + _u32(len(metadata))
            + metadata,
        )
        self._channel_records.append(record)
        self._chunk.bio.write(record)
        self._topics.append((topic, msgtype, profiles, rihs01))
        self._connections[topic] = channel_id
        self._counts_by_id[channel_id] = 0
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, raw: bytes | memoryview) -> None:
        channel_id = self._connections.get(topic)
        if channel_id is None:
            spec = BY_NAME.get(topic)
            if spec is None:
                raise BagError(f"{self.path}: topic {topic} has no known type; add_topic() first")
            self.add_topic(topic, spec.msgtype)
            channel_id = self._connections[topic]
        if not isinstance(raw, bytes):
            raw = bytes(raw)
        stamp = int(stamp_ns)
        if stamp < self._min_stamp:
            self._min_stamp = stamp
        if stamp > self._max_stamp:
            self._max_stamp = stamp
        self._counts_by_id[channel_id] += 1
        self.counts[topic] += 1
        chunk = self._chunk
        if stamp < chunk.start:
            chunk.start = stamp
        if stamp > chunk.end:
            chunk.end = stamp
        bio = chunk.bio
        entries = chunk.index.get(channel_id)
        if entries is None:
            entries = chunk.index[channel_id] = []
        entries.append((stamp, bio.tell()))
        # a Message record: op, length, channel, sequence 0, log and publish time, data
        bio.write(_MESSAGE.pack(0x05, 22 + len(raw), channel_id, 0, stamp, stamp))
        bio.write(raw)
        # rosbags closes chunks at 1 MiB; close them earlier and push them to the OS so a
        # killed recorder loses at most one small chunk.
        size = bio.tell()
        if size > _ROSBAGS_CHUNK_LIMIT:
            self._close_chunk()
        elif size >= self._chunk_bytes:
            self._close_chunk()
            self._file.flush()

    def _close_chunk(self) -> None:
        chunk, out = self._chunk, self._file
        records = chunk.bio.getvalue()
        body = (
            _u64(chunk.start)
            + _u64(chunk.end)
            + _u64(len(records))
            + _u32(0)
            + _str("")
            + _u64(len(records))
            + records
        )
        chunk_start = out.tell()
        out.write(_record(0x06, body))
        chunk_end = out.tell()
        offsets = []
        for channel_id, entries in chunk.index.items():
            offsets.append((channel_id, out.tell()))
            index = b"".join(_u64(stamp) + _u64(offset) for stamp, offset in entries)
            out.write(_record(0x07, _u16(channel_id) + _u32(len(index)) + index))
        self._chunk_indexes.append(
            _u64(chunk.start)
            + _u64(chunk.end)
            + _u64(chunk_start)
            + _u64(chunk_end - chunk_start)
            + _u32(len(offsets) * 10)
            + b"".join(_u16(cid) + _u64(offset) for cid, offset in offsets)
            + _u64(out.tell() - chunk_end)
            + _str("")
            + _u64(len(records))
            + _u64(len(records))
        )
        self._chunk = _Chunk()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._chunk.bio.tell():
            self._close_chunk()
        info = self._metadata()
        self._write_summary(_yaml(info).strip())
        partial = self.path / "metadata.yaml.tmp"
        partial.write_text(_yaml({"rosbag2_bagfile_information": info}), "utf8")
        partial.replace(self.path / "metadata.yaml")

    def _metadata(self) -> dict[str, Any]:
        """rosbag2_bagfile_information (version 9), as rosbags' writer fills it."""
        duration = max(0, self._max_stamp - self._min_stamp)
        start, count = self._min_stamp, sum(self._counts_by_id.values())
        name = self.mcap_path.name
        return {
            "version": self.VERSION,
            "storage_identifier": "mcap",
            "relative_file_paths": [name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": topic,
                        "type": msgtype,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": [_qos_dict(q) for q in profiles],
                        "type_description_hash": rihs01,
                    },
                    "message_count": self._counts_by_id[i + 1],
                }
                for i, (topic, msgtype, profiles, rihs01) in enumerate(self._topics)
            ],
            "compression_format": "",
            "compression_mode": "",
            "files": [
                {
                    "path": name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": None,
            "ros_distro": "rosbags",
        }

    def _write_summary(self, metadata: str) -> None:
        """The metadata record, data end, summary section, summary offsets and footer."""
        out = self._file
        metadata_start = out.tell()
        entry = _str("serialized_metadata") + _str(metadata)
        out.write(_record(0x0C, _str("rosbag2") + _u32(len(entry)) + entry))
        metadata_end = out.tell()
        out.write(_record(0x0F, _u32(0)))
        schema_start = out.tell()
        out.write(b"".join(self._schema_records))
        channel_start = out.tell()
        out.write(b"".join(self._channel_records))
        chunk_start = out.tell()
        out.write(b"".join(_record(0x08, index) for index in self._chunk_indexes))
        metadata_index_start = out.tell()
        out.write(
            _record(
                0x0D,
                _u64(metadata_start) + _u64(metadata_end - metadata_start) + _str("rosbag2"),
            )
        )
        statistics_start = out.tell()
        stats = sorted(self._counts_by_id.items())
        out.write(
            _record(
                0x0B,
                _u64(sum(self._counts_by_id.values()))
                + _u16(len(self._schema_records))
                + _u32(len(self._channel_records))
                + _u32(0)  # attachments
                + _u32(1)  # metadata
                + _u32(len(self._chunk_indexes))
                + _u64(self._min_stamp)
                + _u64(self._max_stamp)
                + _u32(len(stats) * 10)
                + b"".join(_u16(cid) + _u64(n) for cid, n in stats),
            )
        )
        summary_offset_start = out.tell()
        for op, start, end in (
            (0x03, schema_start, channel_start),
            (0x04, channel_start, chunk_start),
            (0x08, chunk_start, metadata_index_start),
        ):
            if start != end:
                out.write(_record(0x0E, bytes((op,)) + _u64(start) + _u64(end - start)))
        out.write(
            _record(
                0x0E,
                b"\x0d"
                + _u64(metadata_index_start)
                + _u64(statistics_start - metadata_index_start),
            )
        )
        out.write(
            _record(
                0x0E,
                b"\x0b" + _u64(statistics_start) + _u64(summary_offset_start - statistics_start),
            )
        )
        out.write(_record(0x02, _u64(schema_start) + _u64(summary_offset_start) + _u32(0)))
        out.write(_MCAP_MAGIC)
        out.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _qos_dict(qos: Qos) -> dict[str, Any]:
    """A QoS profile as rosbag2 metadata version 9 stores it (rosbags' dump_qos_v9)."""
    return {
        "history": qos.history.name.lower(),
        "depth": qos.depth,
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": {"sec": qos.deadline.sec, "nsec": qos.deadline.nsec},
        "lifespan": {"sec": qos.lifespan.sec, "nsec": qos.lifespan.nsec},
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": {
            "sec": qos.liveliness_lease_duration.sec,
            "nsec": qos.liveliness_lease_duration.nsec,
        },
        "avoid_ros_namespace_conventions": qos.avoid_ros_namespace_conventions,
    }


_QOS_YAML: dict[tuple, str] = {}


def _qos_yaml(profiles: list[Qos]) -> str:
    """The offered_qos_profiles channel metadata (YAML, as rosbags writes it); cached."""
    key = tuple(tuple(sorted(_flat(_qos_dict(q)))) for q in profiles)
    text = _QOS_YAML.get(key)
    if text is None:
        text = _QOS_YAML[key] = _yaml([_qos_dict(q) for q in profiles]).strip()
    return text


def _flat(d: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flat(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


_PLAIN = re.compile(r"[A-Za-z0-9_./:=+@-]*\Z")
_LONG_VALUE = re.compile(r"( *)((?:- )?)([^ '\"\n][^:\n]*): ([^ '\"\n][^ \n]*)\Z")
_WIDTH = 80


def _yaml(data: Any) -> str:
    """Block-style YAML, keys sorted, exactly as ruamel.yaml's safe dumper writes it (what
    rosbags writes metadata.yaml with): PyYAML's output (LibYAML when present), with a plain
    mapping value that passes column 80 moved to the next line as ruamel does. Data with a
    string PyYAML and ruamel might treat differently (spaces, quotes) goes through ruamel."""
    if not all(_PLAIN.match(s) for s in _strings(data)):
        from io import StringIO

        from ruamel.yaml import YAML

        dumper = YAML(typ="safe")
        dumper.default_flow_style = False
        stream = StringIO()
        dumper.dump(data, stream)
        return stream.getvalue()
    import yaml

    text = yaml.dump(
        data, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), default_flow_style=False
    )
    lines = []
    for line in text.splitlines():
        match = _LONG_VALUE.match(line) if len(line) > _WIDTH else None
        if match is None:
            lines.append(line)
            continue
        indent, dash, key, value = match.groups()
        lines.append(f"{indent}{dash}{key}: ")
        lines.append(" " * (len(indent) + len(dash) + 2) + value)
    return "\n".join(lines) + "\n"


def _strings(data: Any) -> Iterator[str]:
    if isinstance(data, str):
        yield data
    elif isinstance(data, dict):
        for k, v in data.items():
            yield from _strings(k)
            yield from _strings(v)
    elif isinstance(data, list):
        for v in data:
            yield from _strings(v)


def serialize(msg, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (of a type of ``writer_typestore``)."""
    return bytes(writer_typestore().serialize_cdr(msg, msgtype))


def open_reader(path: str | Path) -> Reader:
    """Open a bag directory for reading; every failure is a one-line :class:`BagError`."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: bag not found")
    if not (path / "metadata.yaml").is_file():
        raise BagError(
            f"{path}: no metadata.yaml (not a rosbag2 directory, or the recorder was "
            f"killed: try 'crane-sim bag repair {path}')"
        )
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types for corrupt bags
        raise BagError(f"{path}: cannot be read ({exc})") from None
    return reader


def read_messages(path: str | Path, topics: Iterable[str]) -> dict[str, list[tuple[int, object]]]:
    """All messages of ``topics`` as {topic: [(bag_timestamp_ns, message), ...]}, deserialized.

    Raises BagError when a topic is missing or the data is truncated or corrupt.
    """
    topics = list(topics)
    reader = open_reader(path)
    try:
        available = {c.topic for c in reader.connections}
        missing = [t for t in topics if t not in available]
        if missing:
            raise BagError(
                f"{path}: topic {missing[0]} not in the bag "
                f"(has: {', '.join(sorted(available)) or 'nothing'})"
            )
        result: dict[str, list[tuple[int, object]]] = {t: [] for t in topics}
        conns = [c for c in reader.connections if c.topic in result]
        stores = {c.id: connection_typestore(c) for c in conns}
        try:
            for conn, stamp, raw in reader.messages(connections=conns):
                store = stores.get(conn.id) or stores.setdefault(
                    conn.id, connection_typestore(conn)
                )
                result[conn.topic].append((stamp, store.deserialize_cdr(raw, conn.msgtype)))
        except Exception as exc:
            raise BagError(
                f"{path}: truncated or corrupt data ({exc.__class__.__name__}: {exc})"
            ) from None
        return result
    finally:
        reader.close()


def connection_typestore(connection):
    """The typestore for a connection: its recorded message definition if it has one."""
    msgdef = connection.msgdef
    text = msgdef.data if msgdef is not None else ""
    ours = contract_types().definitions.get(connection.msgtype)
    if ours is not None and text == ours[0]:
        return writer_typestore()  # recorded as we write it: the contract's 22 types suffice
    if not text or not connection.msgtype.startswith("crane_msgs/"):
        return typestore()
    return typestore_for_definition(connection.msgtype, text)


def iter_raw(path: str | Path) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, msgtype, timestamp_ns, raw) of every message, in time order."""
    reader = open_reader(path)
    try:
        for conn, stamp, raw in reader.messages():
            yield conn.topic, conn.msgtype, stamp, raw
    finally:
        reader.close()


def remove_bag(path: str | Path) -> None:
    """Delete a (partial) bag directory written by us."""
    shutil.rmtree(path, ignore_errors=True)


def salvage_records(mcap_path: Path):
    """Schemas, channels and messages readable from a possibly truncated MCAP file.

    Reads records in file order and stops at the first incomplete or corrupt one (a killed
    writer leaves a partial chunk and no summary). Returns (schemas, channels, messages,
    complete) with messages as (channel_id, log_time_ns, data) in file order.
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels, messages = {}, {}, []
    complete = False
    with open(mcap_path, "rb") as handle:
        try:
            for record in StreamReader(handle, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append((record.channel_id, record.log_time, bytes(record.data)))
            complete = True
        except Exception:  # truncated or corrupt tail: keep what came before it
            pass
    return schemas, channels, messages, complete


def repair(path: str | Path) -> dict:
    """Rebuild a bag directory's MCAP summary and metadata.yaml from its data.

    The damaged file is kept beside the repaired one as ``<name>.mcap.damaged``. Returns
    {topic: message count} of what was recovered.
    """
    import tempfile

    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    if not path.is_dir():
        raise BagError(f"{path}: bag directory not found")
    files = sorted(p for p in path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: no .mcap file to repair")
    if len(files) > 1:
        raise BagError(f"{path}: {len(files)} .mcap files; repair handles one")
    damaged = files[0]
    schemas, channels, messages, _complete = salvage_records(damaged)
    if not channels:
        raise BagError(f"{damaged}: no channel record could be read (nothing to recover)")
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=f".{path.name}.repair-") as tmp:
        rebuilt = Path(tmp) / damaged.stem  # rosbags names the file after its directory
        writer = Writer(rebuilt, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        store = typestore()
        conns = {}
        counts: dict[str, int] = {}
        for cid, channel in sorted(channels.items()):
            schema = schemas.get(channel.schema_id)
            if schema is None:
                continue
            msgtype = schema.name
            spec = BY_NAME.get(channel.topic)
            qos = [offered_qos(spec)] if spec is not None and spec.msgtype == msgtype else []
            try:
                rihs01 = store.hash_rihs01(msgtype)
            except Exception:  # a type we do not know: keep its definition, no hash
                rihs01 = "RIHS01_" + "0" * 64
            conns[cid] = writer.add_connection(
                channel.topic,
                msgtype,
                msgdef=schema.data.decode("utf-8"),
                rihs01=rihs01,
                offered_qos_profiles=qos,
            )
            counts[channel.topic] = 0
        for cid, log_time, data in messages:
            if cid in conns:
                writer.write(conns[cid], log_time, data)
                counts[conns[cid].topic] += 1
        writer.close()
        damaged.replace(damaged.with_name(damaged.name + ".damaged"))
        (rebuilt / f"{rebuilt.name}.mcap").replace(path / f"{damaged.stem}.mcap")
        (rebuilt / "metadata.yaml").replace(path / "metadata.yaml")
    return counts
