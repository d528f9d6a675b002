"""io.bag.BagWriter writes what rosbags' own rosbag2 writer writes (version 9, mcap), byte for
byte, without importing rosbags.rosbag2 or ruamel.yaml; the cached writer typestore equals the
Kilted store for the contract's types."""

from __future__ import annotations

import json
from importlib.metadata import version
from io import StringIO

import pytest

from crane_sim.io import msgtypes
from crane_sim.io import topics as tp
from crane_sim.io.bag import BagWriter, _yaml, offered_qos, read_messages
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


def _rosbags_bag(path, messages, chunk_bytes: int) -> None:
    """The same bag through rosbags.rosbag2.Writer (what BagWriter wrapped before)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections = {}
    for topic, msgtype, stamp, raw in messages:
        if topic not in connections:
            spec = tp.BY_NAME[topic]
            connections[topic] = writer.add_connection(
                topic,
                msgtype,
                typestore=msgtypes.typestore(),
                offered_qos_profiles=[offered_qos(spec)],
            )
        writer.write(connections[topic], stamp, raw)
        storage = writer.storage
        if storage.chunk.bio.tell() >= chunk_bytes:
            storage.close_chunk()
    writer.close()


@pytest.mark.parametrize("chunk_bytes", [4096, 64 * 1024])
def test_bag_equals_the_rosbags_writers_byte_for_byte(tmp_path, chunk_bytes):
    messages = _messages()
    ours, theirs = tmp_path / "a" / "bag", tmp_path / "b" / "bag"
    _rosbags_bag(theirs, messages, chunk_bytes)
    with BagWriter(ours, chunk_bytes=chunk_bytes, library=f"rosbags-{version('rosbags')}") as bag:
        for topic, _msgtype, stamp, raw in messages:
            bag.write(topic, stamp, raw)
    assert (ours / "bag.mcap").read_bytes() == (theirs / "bag.mcap").read_bytes()
    assert (ours / "metadata.yaml").read_text() == (theirs / "metadata.yaml").read_text()
    got = read_messages(ours, [tp.INCLINOMETER.name])[tp.INCLINOMETER.name]
    assert len(got) == 300 and got[5][1].roll == pytest.approx(5e-3)


def test_yaml_equals_ruamel_safe_dump():
    """What rosbags writes metadata.yaml with: ruamel's safe dumper, block style."""
    from ruamel.yaml import YAML

    def ruamel(data) -> str:
        dumper = YAML(typ="safe")
        dumper.default_flow_style = False
        stream = StringIO()
        dumper.dump(data, stream)
        return stream.getvalue()

    long = "RIHS01_" + "ab12" * 16
    cases = [
        {"a": {"type_description_hash": long, "n": 3, "ok": False, "none": None, "e": ""}},
        {"topics": [{"name": "/crane/state", "hash": long}, {"x": [long, "b" * 90]}]},
        [{"depth": 5, "history": "keep_last", "deadline": {"sec": 9223372036}}],
        {"with space": "a b " + "c" * 80, "quoted": "yes", "num": "1.5", "colon": "a: b"},
        {f"k{n:02d}" + "k" * 28: "v" * n for n in range(40, 60)},
    ]
    for data in cases:
        assert _yaml(data) == ruamel(data)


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
