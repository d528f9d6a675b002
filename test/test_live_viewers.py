"""Issue 38, item 6: the live view as viewers of both generations see it. Foxglove's own client
(npm ``@foxglove/ws-protocol``, which asks for ``foxglove.websocket.v1``, the protocol's older
name, as viewers built before December 2025 do) and the ``websockets`` package asking for
either name, against a :class:`LiveServer` and a lockstep ``crane-sim run --live`` whose
"live on" line is the moment a viewer connects (one attempt, no retry).

The reference for what a client receives is what was written to the server, and for a run
its bag read by the mcap library: the very bytes. Everything listens on and connects to
127.0.0.1 only. The npm client is installed by ``make setup`` (``npm ci`` against the
committed tools/foxglove-client/package-lock.json), or here when it is missing."""

from __future__ import annotations

import base64
import json
import os
import queue
import shutil
import signal
import subprocess
import threading
import time

import pytest
from scenario_util import REPO, short_scenario

pytestmark = pytest.mark.graph

CLIENT_DIR = REPO / "tools" / "foxglove-client"
SDK = "foxglove.sdk.v1"
LEGACY = "foxglove.websocket.v1"


@pytest.fixture(scope="module")
def foxglove_client() -> list[str]:
    """argv of Foxglove's client (tools/foxglove-client/client.mjs), installed if missing."""
    node, npm = shutil.which("node"), shutil.which("npm")
    assert node and npm, "Node.js and npm are needed for Foxglove's client (make setup)"
    if not (CLIENT_DIR / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        subprocess.run(
            [npm, "ci", "--no-audit", "--no-fund", "--loglevel=error"],
            cwd=CLIENT_DIR,
            check=True,
            timeout=600,
        )
    return [node, str(CLIENT_DIR / "client.mjs")]


def npm_client(argv: list[str], url: str, subprotocol: str, topic: str, count: int) -> dict:
    """Foxglove's client's result (client.mjs): ``count`` messages of ``topic``."""
    proc = subprocess.run(
        [*argv, url, subprotocol, topic, str(count), "60"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def python_client(port: int, subprotocol: str):
    """A websockets connection asking for ``subprotocol``: one attempt."""
    from websockets.sync.client import connect

    return connect(
        f"ws://127.0.0.1:{port}", subprotocols=[subprotocol], max_size=None, open_timeout=10
    ).__enter__()


def python_messages(ws, topic: str, count: int) -> list[tuple[int, bytes]]:
    """Subscribe ``topic`` once advertised; (log time ns, payload) of ``count`` messages."""
    import struct

    channel = None
    got: list[tuple[int, bytes]] = []
    deadline = time.monotonic() + 60.0
    while len(got) < count:
        assert time.monotonic() < deadline, "timed out waiting for the server"
        try:
            frame = ws.recv(timeout=1.0)
        except TimeoutError:
            continue
        if isinstance(frame, str):
            message = json.loads(frame)
            if message["op"] == "advertise" and channel is None:
                found = [c["id"] for c in message["channels"] if c["topic"] == topic]
                if found:
                    channel = found[0]
                    subscription = {"id": 7, "channelId": channel}
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [subscription]}))
        elif frame[0] == 1 and struct.unpack_from("<I", frame, 1)[0] == 7:
            got.append((struct.unpack_from("<Q", frame, 5)[0], bytes(frame[13:])))
    return got


def test_a_live_server_speaks_to_both_names_of_the_protocol_and_both_clients(foxglove_client):
    from crane_sim.io.live import LiveServer

    server = LiveServer("127.0.0.1", 0, "crane-sim test")
    server.add_channel("/crane/note", "std_msgs/msg/String", "string data\n")
    written: dict[int, bytes] = {}
    stop = threading.Event()

    def feed() -> None:  # a message every 20 ms while the test runs: each client takes some
        k = 0
        while not stop.is_set():
            raw = b"\x00\x01\x00\x00" + (5).to_bytes(4, "little") + f"n{k:03d}".encode() + b"\x00"
            written[10_000 + k] = raw
            server.write("/crane/note", 10_000 + k, raw)
            k += 1
            time.sleep(0.02)

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    url = f"ws://127.0.0.1:{server.port}"
    try:
        for subprotocol in (LEGACY, SDK):
            ws = python_client(server.port, subprotocol)
            try:
                assert ws.subprotocol == subprotocol
                for stamp, payload in python_messages(ws, "/crane/note", 3):
                    assert written[stamp] == payload
            finally:
                ws.close()
        for asked, expected in (("default", LEGACY), (SDK, SDK)):
            result = npm_client(foxglove_client, url, asked, "/crane/note", 3)
            assert result["subprotocol"] == expected, result
            assert result["serverInfo"]["name"] == "crane-sim test"
            (channel,) = result["channels"]
            assert (channel["topic"], channel["encoding"], channel["schemaEncoding"]) == (
                "/crane/note",
                "cdr",
                "ros2msg",
            )
            for message in result["messages"]:
                assert written[int(message["logTime"])] == base64.b64decode(message["data"])
        # a name neither speaks is still refused
        from websockets.exceptions import InvalidStatus

        with pytest.raises(InvalidStatus):
            python_client(server.port, "foxglove.other.v9")
    finally:
        stop.set()
        feeder.join()
        server.close()


def test_a_lockstep_live_run_says_live_on_once_a_viewer_gets_in(tmp_path, foxglove_client):
    """The "live on" line of a lockstep run with --live-wait: a viewer connecting at that
    moment, once, is taken (both clients); Foxglove's client starts the run and both get
    /crane/state messages whose bytes the bag has at the same time."""
    from mcap.reader import make_reader

    track = {"gauge": 1.435, "segments": [{"type": "straight", "length": 14000.0}]}
    scenario = short_scenario(tmp_path, 1200.0, track=track, leveling={"enabled": False})
    out = tmp_path / "bag"
    port = _free_port()
    proc = subprocess.Popen(
        ["crane-sim", "run", "--scenario", str(scenario), "--mode", "lockstep", "--out",
         str(out), "--live", str(port), "--live-wait"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    lines: queue.Queue[str] = queue.Queue()
    err: list[str] = []

    def read_stderr() -> None:
        for line in proc.stderr:  # type: ignore[union-attr]
            err.append(line)
            lines.put(line)

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 120.0
        while True:
            try:
                line = lines.get(timeout=max(deadline - time.monotonic(), 0.1))
            except queue.Empty:
                raise AssertionError(f"no live line: {''.join(err)}") from None
            if line.startswith("crane-sim run: live on"):
                break
        assert line.strip() == (
            f"crane-sim run: live on ws://127.0.0.1:{port}; waiting for a viewer to subscribe "
            "to a topic before the run starts (--live-wait)"
        ), line
        ws = python_client(port, SDK)  # at once, one attempt
        try:
            result = npm_client(
                foxglove_client, f"ws://127.0.0.1:{port}", "default", "/crane/state", 3
            )
            assert result["subprotocol"] == LEGACY
            ours = python_messages(ws, "/crane/state", 3)
        finally:
            ws.close()
        os.killpg(proc.pid, signal.SIGINT)  # a run of 1200 s: stopped here, the bag closed
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    reader.join(timeout=10)
    assert proc.returncode == 130, "".join(err)
    (mcap,) = out.glob("*.mcap")
    with open(mcap, "rb") as stream:
        in_bag = {
            m.log_time: bytes(m.data)
            for _s, _c, m in make_reader(stream).iter_messages(topics=["/crane/state"])
        }
    theirs = [(int(m["logTime"]), base64.b64decode(m["data"])) for m in result["messages"]]
    # every sample a viewer got is in the bag with the viewers' bytes, the last ones too:
    # the interrupted plant waits for the recorder's acks before it exits (before that
    # wait, one loaded fresh-clone run in four lost the viewer's last sample, 2026-12-24)
    for stamp, payload in theirs + ours:
        assert in_bag.get(stamp) == payload, stamp


def _free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]
