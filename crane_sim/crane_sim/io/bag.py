"""rosbag2 bags (storage ``mcap``, CDR, message definitions embedded), written and read
without ROS.

The recorder node writes the serialized bytes exactly as received; the offline mode writes
bytes serialized by the rosbags typestore. Both go through :class:`BagWriter`, so both bags
have the same layout. Chunks are flushed to the OS as soon as they close, so after a hard
kill everything up to the last complete chunk is on disk (``crane-sim bag repair`` rebuilds
the index and metadata.yaml from it).

:class:`BagWriter` writes the MCAP file through ``io.mcap_writer`` (the ``mcap`` package's
records, laid out as its writer and rosbag2's mcap storage plugin lay them out, with a bare
record per message) and metadata.yaml itself (rosbag2 metadata version 9) once at
close. Reading goes through ``rosbags``; a killed bag is salvaged with ``mcap``'s stream reader
and rebuilt with ``rosbags``' writer.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Iterator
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
"""who wrote the bag: the MCAP header's library field is ``crane_sim; mcap-python/<version>``."""
ROS_DISTRO = "kilted"
"""metadata.yaml's ros_distro: the distribution whose message definitions we record."""


def message_definition(msgtype: str) -> tuple[str, str]:
    """(ros2msg definition with its dependencies, RIHS01 hash) of ``msgtype``: the schema a
    bag records for it (and the live view advertises)."""
    known = contract_types().definitions.get(msgtype)
    if known is not None:
        return known
    # not a contract type (a recorder may record others): the full store
    return (
        typestore().generate_msgdef(msgtype, ros_version=2)[0],
        typestore().hash_rihs01(msgtype),
    )


class _FlushingFile:
    """A binary file handed to the MCAP writer: every write goes to the OS at once.

    The writer writes whole records (a closed chunk in one write, then its message index),
    so after a hard kill every chunk it has closed is on disk."""

    def __init__(self, path: Path):
        self._file = path.open("xb")

    def write(self, data: bytes) -> int:
        n = self._file.write(data)
        self._file.flush()
        return n

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()


class BagWriter:
    """Write a rosbag2 directory ``path`` (must not exist) with one ``.mcap`` file.

    ``write(topic, stamp_ns, raw_cdr)``; topics are registered on first use from
    :mod:`crane_sim.io.topics` (or explicitly with :meth:`add_topic`). Call :meth:`close`
    (or use as a context manager) to write the MCAP summary and metadata.yaml.

    The MCAP file is written by ``io.mcap_writer.ChunkedMcapWriter`` (the bytes the ``mcap``
    package's writer writes) as rosbag2's mcap storage plugin writes it: profile ``ros2``,
    schemas ``ros2msg``, messages ``cdr``, channel metadata ``offered_qos_profiles`` and
    ``topic_type_hash``, a ``rosbag2`` metadata record with the serialized bag metadata,
    chunked (``chunk_bytes``), uncompressed, indexed.
    """

    VERSION = 9
    """rosbag2 metadata version."""

    def __init__(self, path: str | Path, chunk_bytes: int = CHUNK_BYTES, library: str = LIBRARY):
        from mcap.writer import LIBRARY_IDENTIFIER

        from crane_sim.io.mcap_writer import ChunkedMcapWriter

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
        self._file = _FlushingFile(self.mcap_path)
        self._mcap = ChunkedMcapWriter(self._file, chunk_bytes)
        self._mcap.start(profile="ros2", library=f"{library}; {LIBRARY_IDENTIFIER}")
        self._schemas: dict[str, int] = {}  # msgtype -> schema id
        self._connections: dict[str, int] = {}  # topic -> channel id
        self._topics: list[tuple[str, str, list[Qos], str]] = []  # topic, type, qos, hash
        self._counts_by_id: dict[int, int] = {}
        # channel ids of the contract's latched topics: transient-local with a history of one,
        # the topics sent once (config, track, controller config)
        self._latched: set[int] = set()
        self.counts: dict[str, int] = {}
        self._min_stamp = 2**63 - 1
        self._max_stamp = 0
        self._closed = False

    def add_topic(self, topic: str, msgtype: str, qos: Qos | None = None) -> None:
        if topic in self._connections:
            return
        spec = BY_NAME.get(topic)
        if qos is None and spec is not None and spec.msgtype == msgtype:
            qos = offered_qos(spec)
        msgdef, rihs01 = message_definition(msgtype)
        profiles = [qos] if qos else []
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            schema_id = self._schemas[msgtype] = self._mcap.register_schema(
                name=msgtype, encoding="ros2msg", data=msgdef.encode()
            )
        channel_id = self._mcap.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={"offered_qos_profiles": _qos_yaml(profiles), "topic_type_hash": rihs01},
        )
        self._topics.append((topic, msgtype, profiles, rihs01))
        self._connections[topic] = channel_id
        if spec is not None and spec.durability == "transient_local" and spec.depth == 1:
            # not the periodic transient-local topics (setpoint, leveling status, /rosout:
            # a history of 100 or more): a chunk closed for each of their messages made
            # thousands of tiny chunks and grew the writer's chunk index by 2 MiB a simulated
            # minute (make soak, 2026-12-25)
            self._latched.add(channel_id)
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
        stamp = int(stamp_ns)
        if stamp < self._min_stamp:
            self._min_stamp = stamp
        if stamp > self._max_stamp:
            self._max_stamp = stamp
        self._counts_by_id[channel_id] += 1
        self.counts[topic] += 1
        self._mcap.add_message(channel_id, stamp, raw)
        if channel_id in self._latched:
            # a latched message (the run's config, track, controller config) is sent once: its
            # chunk goes to disk at once, so that a recorder killed later (bag repair) keeps it
            # (a loaded host delivers the large /crane/track late, into a chunk still open)
            self._mcap.flush()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        info = self._metadata()
        self._mcap.flush()  # the last chunk, before the metadata record (as rosbag2)
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": _yaml(info)})
        self._mcap.finish()
        self._file.close()
        partial = self.path / "metadata.yaml.tmp"
        partial.write_text(_yaml({"rosbag2_bagfile_information": info}), "utf8")
        partial.replace(self.path / "metadata.yaml")

    def _metadata(self) -> dict[str, Any]:
        """rosbag2_bagfile_information, version 9, the fields in rosbag2's order."""
        count = sum(self._counts_by_id.values())
        start = self._min_stamp  # 2**63 - 1 without messages, as rosbag2
        duration = self._max_stamp - self._min_stamp if count else 0
        name = self.mcap_path.name
        return {
            "version": self.VERSION,
            "storage_identifier": "mcap",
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
            "relative_file_paths": [name],
            "files": [
                {
                    "path": name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": {},
            "ros_distro": ROS_DISTRO,
        }

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _qos_dict(qos: Qos) -> dict[str, Any]:
    """A QoS profile as rosbag2 metadata version 9 stores it (enums as lower-case names,
    durations as sec/nsec, infinite = rmw's 9223372036 s 854775807 ns)."""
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


def _qos_yaml(profiles: list[Qos]) -> str:
    """The channel's offered_qos_profiles metadata: the profiles' YAML list (rosbag2's
    serialize_rclcpp_qos_vector)."""
    return _yaml([_qos_dict(q) for q in profiles])


def _yaml(data: Any) -> str:
    """Block-style YAML, keys in the given order (PyYAML, LibYAML's emitter when present)."""
    import yaml

    return yaml.dump(
        data,
        Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper),
        default_flow_style=False,
        sort_keys=False,
    )


def serialize(msg, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (of a type of ``writer_typestore``)."""
    return bytes(writer_typestore().serialize_cdr(msg, msgtype))


def open_reader(path: str | Path) -> Reader:
    """Open a bag directory for reading; every failure is a one-line :class:`BagError`."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: bag not found")
    if path.is_file() and path.suffix == ".mcap":
        # a bag is the directory (metadata.yaml and the .mcap file)
        repair = (
            ""
            if (path.parent / "metadata.yaml").is_file()
            else f" (it has no metadata.yaml: try 'crane-sim bag repair {path.parent}')"
        )
        raise BagError(f"{path}: an MCAP file; give its bag directory {path.parent}{repair}")
    if path.is_file():
        raise BagError(f"{path}: a file, not a bag (a bag is a directory: metadata.yaml, .mcap)")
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
                f"{path}: truncated or corrupt data ({exc.__class__.__name__}: {exc}; "
                f"try 'crane-sim bag repair {path}')"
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


FAILED_MARKER = "run_failed.txt"
"""The file ``crane-sim run`` leaves in the bag directory of a run that failed (a node exited,
a bench's unit never answered): one line, why. ``crane-sim run --overwrite`` replaces only a
bag that has it; ``crane-sim bag remove`` deletes any bag."""


def mark_failed(path: str | Path, reason: str) -> None:
    """Mark the bag directory ``path`` as left by a failed run (:data:`FAILED_MARKER`)."""
    path = Path(path)
    if path.is_dir():
        (path / FAILED_MARKER).write_text(reason.strip().splitlines()[0] + "\n", "utf8")


def failed_reason(path: str | Path) -> str | None:
    """Why the run that left the bag directory ``path`` failed, or None (not marked failed)."""
    marker = Path(path) / FAILED_MARKER
    if not marker.is_file():
        return None
    try:
        return marker.read_text("utf8", errors="replace").strip() or "no reason recorded"
    except OSError:
        return "no reason recorded"


def is_bag_directory(path: str | Path) -> bool:
    """``path`` is a directory holding a bag's files (metadata.yaml, an .mcap file, a damaged
    copy) or a failed run's marker: what ``crane-sim bag remove`` may delete."""
    path = Path(path)
    if not path.is_dir():
        return False
    return any(
        next(path.glob(pattern), None) is not None
        for pattern in ("metadata.yaml", "*.mcap", "*.mcap.damaged*", FAILED_MARKER)
    )


def remove(path: str | Path) -> list[Path]:
    """Delete the bag directory ``path`` and its run's log folder ``<path>.logs`` beside it
    (when there is one); returns what was deleted. BagError (nothing deleted) for a path
    that is not a bag directory."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: bag not found")
    if not path.is_dir():
        raise BagError(f"{path}: a file, not a bag (a bag is a directory: metadata.yaml, .mcap)")
    if not is_bag_directory(path):
        raise BagError(
            f"{path}: not a bag (no metadata.yaml, .mcap file or {FAILED_MARKER}): not removed"
        )
    removed = [path]
    shutil.rmtree(path)
    logs = path.with_name(f"{path.name}.logs")
    if logs.is_dir():
        shutil.rmtree(logs)
        removed.append(logs)
    return removed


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


def damaged_copy_name(mcap: Path) -> Path:
    """Where the damaged ``mcap`` is kept: ``<name>.mcap.damaged``, or ``.damaged.2``, ``.3``
    ... beside an earlier one (an earlier damaged copy is never overwritten)."""
    candidate = mcap.with_name(mcap.name + ".damaged")
    n = 1
    while candidate.exists():
        n += 1
        candidate = mcap.with_name(f"{mcap.name}.damaged.{n}")
    return candidate


def is_intact(path: Path, mcap: Path) -> bool:
    """The bag reads as it is: the MCAP file complete to its footer and a readable
    metadata.yaml (nothing to repair)."""
    if not (path / "metadata.yaml").is_file() or not salvage_records(mcap)[3]:
        return False
    try:
        open_reader(path).close()
    except BagError:
        return False
    return True


def repair(path: str | Path) -> dict | None:
    """Rebuild a bag directory's MCAP summary and metadata.yaml from its data.

    An intact bag is left untouched (returns None). Otherwise the damaged file is kept beside
    the repaired one (:func:`damaged_copy_name`) and the result is {topic: message count} of
    what was recovered.
    """
    import tempfile

    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    if path.is_file() and path.suffix == ".mcap":
        path = path.parent  # the bag of this file
    if not path.is_dir():
        raise BagError(f"{path}: bag directory not found")
    files = sorted(p for p in path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: no .mcap file to repair")
    if len(files) > 1:
        raise BagError(f"{path}: {len(files)} .mcap files; repair handles one")
    damaged = files[0]
    if is_intact(path, damaged):
        return None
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
        damaged.replace(damaged_copy_name(damaged))
        (rebuilt / f"{rebuilt.name}.mcap").replace(path / f"{damaged.stem}.mcap")
        (rebuilt / "metadata.yaml").replace(path / "metadata.yaml")
    return counts
