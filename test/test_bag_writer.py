"""io.bag.BagWriter writes rosbag2 bags (metadata version 9, storage mcap) through the mcap
package's writer: rosbags' reader and mcap's reader read back every message, topic, type, QoS
and definition; metadata.yaml has rosbag2's version 9 fields and the right counts and times;
every chunk the writer has closed is on the OS's disk before close (a killed writer loses at
most the open chunk, and ``crane-sim bag repair`` rebuilds the rest). The cached writer
typestore equals the Kilted store for the contract's types."""

from __future__ import annotations

import json
import shutil

import pytest
import yaml
from mcap.reader import make_reader

from crane_sim.io import msgtypes
from crane_sim.io import topics as tp
from crane_sim.io.bag import BagWriter, offered_qos, read_messages, repair, salvage_records
from crane_sim.io.messages import Stamp, clock, encode, inclinometer, linkage_angle

pytestmark = pytest.mark.unit


def _messages() -> list[tuple[str, str, int, bytes]]:
    """(topic, msgtype, stamp, cdr): a few hundred messages of three topics, enough for
    several small chunks."""
    out = []
    for k in range(300):
        stamp = Stamp(k * 40_000_000 + 7)
        sensors = type("S", (), {"roll": 1e-3 * k, "pitch": -2e-4 * k, "linkage_angle": 0.1})
        out.append((tp.CLOCK.name, tp.CLOCK.msgtype, stamp.nanoseconds, clock(stamp)))
        out.append(
            (
                tp.INCLINOMETER.name,
                tp.INCLINOMETER.msgtype,
                stamp.nanoseconds,
                inclinometer(stamp, sensors),
            )
        )
        if k % 3 == 0:
            out.append(
                (
                    tp.LINKAGE_ANGLE.name,
                    tp.LINKAGE_ANGLE.msgtype,
                    stamp.nanoseconds,
                    linkage_angle(stamp, sensors),
                )
            )
    return [(t, m, s, encode(m, f)) for t, m, s, f in out]


def _write(path, messages, chunk_bytes: int) -> None:
    with BagWriter(path, chunk_bytes=chunk_bytes) as bag:
        for topic, _msgtype, stamp, raw in messages:
            bag.write(topic, stamp, raw)


def _by_topic(messages) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _msgtype, stamp, raw in messages:
        out.setdefault(topic, []).append((stamp, raw))
    return out


@pytest.mark.parametrize("chunk_bytes", [4096, 64 * 1024])
def test_rosbags_reader_reads_back_everything(tmp_path, chunk_bytes):
    from rosbags.rosbag2 import Reader

    messages = _messages()
    _write(tmp_path / "bag", messages, chunk_bytes)
    full = msgtypes.typestore()  # the Kilted store: definitions and hashes, independent
    got: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(tmp_path / "bag") as reader:
        assert reader.message_count == len(messages)
        assert reader.start_time == messages[0][2]
        assert reader.end_time == messages[-1][2] + 1  # rosbags: one past the last stamp
        for conn in reader.connections:
            spec = tp.BY_NAME[conn.topic]
            assert conn.msgtype == spec.msgtype
            assert conn.msgdef.data == full.generate_msgdef(spec.msgtype, ros_version=2)[0]
            assert conn.ext.serialization_format == "cdr"
            assert conn.ext.offered_qos_profiles == [offered_qos(spec)]
            assert conn.digest == full.hash_rihs01(spec.msgtype)
        for conn, stamp, raw in reader.messages():
            got.setdefault(conn.topic, []).append((stamp, bytes(raw)))
    assert got == _by_topic(messages)
    inclinometer_ = read_messages(tmp_path / "bag", [tp.INCLINOMETER.name])[tp.INCLINOMETER.name]
    assert len(inclinometer_) == 300 and inclinometer_[5][1].roll == pytest.approx(5e-3)


@pytest.mark.parametrize("chunk_bytes", [4096, 64 * 1024])
def test_mcap_reader_reads_back_everything(tmp_path, chunk_bytes):
    from mcap.reader import make_reader
    from rosbags.rosbag2.metadata import parse_qos

    messages = _messages()
    _write(tmp_path / "bag", messages, chunk_bytes)
    full = msgtypes.typestore()
    total = sum(len(raw) for *_, raw in messages)
    with open(tmp_path / "bag" / "bag.mcap", "rb") as handle:
        reader = make_reader(handle)
        header = reader.get_header()
        assert header.profile == "ros2"
        assert header.library.startswith("crane_sim; mcap-python/")
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(messages)
        # uncompressed chunks of about chunk_bytes each (one closes past chunk_bytes)
        assert {c.compression for c in summary.chunk_indexes} == {""}
        assert len(summary.chunk_indexes) >= total // (chunk_bytes + 1024)
        assert all(c.uncompressed_size < chunk_bytes + 1024 for c in summary.chunk_indexes)
        for channel in summary.channels.values():
            spec = tp.BY_NAME[channel.topic]
            schema = summary.schemas[channel.schema_id]
            assert (schema.name, schema.encoding) == (spec.msgtype, "ros2msg")
            assert schema.data.decode() == full.generate_msgdef(spec.msgtype, ros_version=2)[0]
            assert channel.message_encoding == "cdr"
            assert channel.metadata["topic_type_hash"] == full.hash_rihs01(spec.msgtype)
            assert parse_qos(channel.metadata["offered_qos_profiles"]) == [offered_qos(spec)]
        got: dict[str, list[tuple[int, bytes]]] = {}
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            got.setdefault(channel.topic, []).append((message.log_time, bytes(message.data)))
        assert got == _by_topic(messages)
        (record,) = list(reader.iter_metadata())
        assert record.name == "rosbag2"
        embedded = yaml.safe_load(record.metadata["serialized_metadata"])
        assert embedded["message_count"] == len(messages)


def test_metadata_yaml_has_rosbag2_version_9_fields(tmp_path):
    messages = _messages()
    _write(tmp_path / "bag", messages, 64 * 1024)
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    # the keys rosbag2's metadata_io decodes for version 9 (rosbag2_storage/yaml.hpp)
    assert set(info) == {
        "version",
        "storage_identifier",
        "duration",
        "starting_time",
        "message_count",
        "topics_with_message_count",
        "compression_format",
        "compression_mode",
        "relative_file_paths",
        "files",
        "custom_data",
        "ros_distro",
    }
    first, last = messages[0][2], messages[-1][2]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["duration"] == {"nanoseconds": last - first}
    assert info["starting_time"] == {"nanoseconds_since_epoch": first}
    assert info["message_count"] == len(messages) == 300 + 300 + 100
    assert info["relative_file_paths"] == ["bag.mcap"]
    assert info["files"] == [
        {
            "path": "bag.mcap",
            "starting_time": {"nanoseconds_since_epoch": first},
            "duration": {"nanoseconds": last - first},
            "message_count": len(messages),
        }
    ]
    assert (info["compression_format"], info["compression_mode"]) == ("", "")
    assert isinstance(info["custom_data"], dict) and isinstance(info["ros_distro"], str)
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert counts == {tp.CLOCK.name: 300, tp.INCLINOMETER.name: 300, tp.LINKAGE_ANGLE.name: 100}
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        spec = tp.BY_NAME[meta["name"]]
        assert set(meta) == {
            "name",
            "type",
            "serialization_format",
            "offered_qos_profiles",
            "type_description_hash",
        }
        assert (meta["type"], meta["serialization_format"]) == (spec.msgtype, "cdr")
        (qos,) = meta["offered_qos_profiles"]  # version 9: a list of mappings, not a string
        assert qos["depth"] == spec.depth
        assert qos["reliability"] == spec.reliability
        assert qos["durability"] == spec.durability
        assert qos["history"] == "keep_last"
        # rmw's infinite duration
        assert qos["deadline"] == {"sec": 9223372036, "nsec": 854775807}


def test_a_latched_message_is_on_disk_at_once(tmp_path):
    """A transient-local topic's message (/crane/config: sent once) is on disk as soon as it is
    written, even in a chunk that is far from full, so a recorder killed later keeps it (a
    loaded host delivered it late, into the open chunk, and a killed recorder lost it); a
    periodic message waits for its chunk to fill."""
    bag = BagWriter(tmp_path / "bag", chunk_bytes=1 << 20)
    bag.write("/crane/state", 1, b"\x00" * 64)
    bag.write("/crane/config", 2, b"\x00\x01\x00\x00" + b"run config")
    bag.write("/crane/state", 3, b"\x00" * 64)
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copyfile(tmp_path / "bag" / "bag.mcap", killed / "killed.mcap")
    _schemas, channels, salvaged, complete = salvage_records(killed / "killed.mcap")
    topic_of = {cid: c.topic for cid, c in channels.items()}
    assert not complete
    assert [(topic_of[c], stamp) for c, stamp, _raw in salvaged] == [
        ("/crane/state", 1),
        ("/crane/config", 2),
    ]
    bag.close()


def test_a_periodic_transient_local_message_waits_for_its_chunk(tmp_path):
    """The setpoint and the leveling status are transient-local too, but sent every period
    (a history of 100): their messages fill a chunk as the state does, and do not close one
    each (that made two chunks a period, and a chunk index growing without bound)."""
    spec = tp.BY_NAME["/crane/cylinder_setpoint"]
    assert spec.durability == "transient_local" and spec.depth > 1
    bag = BagWriter(tmp_path / "bag", chunk_bytes=1 << 20)
    for k in range(50):
        bag.write("/crane/state", 2 * k, b"\x00" * 64)
        bag.write("/crane/cylinder_setpoint", 2 * k + 1, b"\x00\x01\x00\x00" + b"setpoint")
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copyfile(tmp_path / "bag" / "bag.mcap", killed / "killed.mcap")
    _schemas, _channels, salvaged, complete = salvage_records(killed / "killed.mcap")
    assert not complete
    assert salvaged == []  # all 100 messages still in the open chunk
    bag.close()
    with open(tmp_path / "bag" / "bag.mcap", "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and len(summary.chunk_indexes) == 1


def test_closed_chunks_are_on_disk_before_close(tmp_path):
    """What a SIGKILL leaves: the file as the OS has it while the writer is still open."""
    messages = _messages()
    bag = BagWriter(tmp_path / "bag", chunk_bytes=4096)
    for topic, _msgtype, stamp, raw in messages:
        bag.write(topic, stamp, raw)
    killed = tmp_path / "killed"
    killed.mkdir()
    # another open file reads what is on the OS's side, not the writer's buffers
    shutil.copyfile(tmp_path / "bag" / "bag.mcap", killed / "killed.mcap")
    _schemas, channels, salvaged, complete = salvage_records(killed / "killed.mcap")
    assert not complete  # no summary, no footer yet
    assert {c.topic for c in channels.values()} == {t for t, *_ in messages}
    # all but the open chunk (< 4096 + one message of bytes) is there, in order
    lost = messages[len(salvaged) :]
    assert sum(len(raw) for *_, raw in lost) < 4096 + 1024
    topic_of = {cid: c.topic for cid, c in channels.items()}
    expected = [(t, s, raw) for t, _m, s, raw in messages[: len(salvaged)]]
    assert [(topic_of[c], s, raw) for c, s, raw in salvaged] == expected
    bag.close()
    # exactly the chunks closed before the "kill" were on disk: the file ended where the
    # chunk that close() wrote last begins
    from mcap.reader import make_reader

    with open(tmp_path / "bag" / "bag.mcap", "rb") as handle:
        chunks = make_reader(handle).get_summary().chunk_indexes
    assert len(chunks) > 5
    assert (killed / "killed.mcap").stat().st_size == chunks[-1].chunk_start_offset
    counts = repair(killed)
    assert sum(counts.values()) == len(salvaged)
    back = read_messages(killed, [tp.INCLINOMETER.name])[tp.INCLINOMETER.name]
    assert len(back) == sum(1 for t, *_ in expected if t == tp.INCLINOMETER.name)


def test_contract_types_equal_the_kilted_store(tmp_path, monkeypatch):
    full = msgtypes.typestore()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))

    def check() -> None:
        msgtypes.contract_types.cache_clear()
        msgtypes.writer_typestore.cache_clear()
        types = msgtypes.contract_types()
        assert types.fielddefs == msgtypes.contract_fielddefs(full)
        for spec in tp.BY_NAME.values():
            msgdef, rihs01 = types.definitions[spec.msgtype]
            assert msgdef == full.generate_msgdef(spec.msgtype, ros_version=2)[0]
            assert rihs01 == full.hash_rihs01(spec.msgtype)
        store = msgtypes.writer_typestore()
        assert store.hash_rihs01(tp.STATE.msgtype) == full.hash_rihs01(tp.STATE.msgtype)

    check()  # built and cached
    (cached,) = (tmp_path / "crane_sim").glob("msgtypes_*.json")
    assert "crane_msgs/msg/CraneState" in json.loads(cached.read_text())["fielddefs"]
    check()  # loaded from the cache
    cached.write_text("{broken")  # a damaged cache is rebuilt, not trusted
    check()
    msgtypes.contract_types.cache_clear()
    msgtypes.writer_typestore.cache_clear()
