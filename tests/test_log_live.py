"""The session live in Foxglove (controller.control.log_live, app/api/routes/foxglove_proxy.py): real sessions
with foxglove-sdk's WebSocket server on, and a client speaking Foxglove's WebSocket protocol (advertise ->
subscribe -> binary message data) with the `websockets` package, on loopback and through the authenticated
proxy; the messages decoded with foxglove-schemas-protobuf's classes and compared with the log byte for byte.
A client that stalls or drops its connection does not touch the session or its log; off by default."""

from __future__ import annotations

import base64
import json
import math
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from api_server import REPO, ServerProcess, login, patient_body
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.message import Message
from mcap.reader import make_reader
from test_api_sessions import DEMO, token_of, wait_status
from test_api_viewer import listening_addresses
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect
from websockets.sync.connection import Connection

from app.core.config import Settings
from app.core.origins import FOXGLOVE_WEB_APP as WEB_APP
from app.core.origins import parse_origins
from controller.control.log_live import SUBPROTOCOL, ChannelSpec, LiveServer
from controller.control.log_writer import LogWriter
from controller.logs import open_log

SCENE: dict[str, type[Message]] = {"/tf": FrameTransforms, "/arm/actual": PoseInFrame, "/scene/arm": SceneUpdate,
         "/scene/robot": SceneUpdate, "/scene/strain_sphere": SceneUpdate}  # fmt: skip
LOOPBACK = "0100007F"  # 127.0.0.1 in /proc/net/tcp
# real-time sessions (200 Hz, the wall clock gives the clients their time) that must end by their duration, not
# in the safe state for deadline misses: alone on the cores (the two tests without a session take a second)
pytestmark = pytest.mark.exclusive_cpu


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run_session(log: Path, seconds: float, *flags: str) -> subprocess.Popen[str]:
    """`cuffguard session run` in real time at 200 Hz (the wall clock gives the clients their time)."""
    cmd = [sys.executable, "-m", "app.cli", "session", "run", "--duration", str(seconds), "--rate", "200",
           "--log", str(log), "--quiet", *flags]  # fmt: skip
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def connect_when_up(url: str, timeout_s: float = 30.0, **kwargs: Any) -> ClientConnection:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=None, **kwargs)  # type: ignore[list-item]
        except (OSError, InvalidStatus) as exc:  # the proxy: 503 until the session's live server is up
            if isinstance(exc, InvalidStatus) and exc.response.status_code != 503:
                raise
            assert time.monotonic() < deadline, f"nothing listens at {url}"
            time.sleep(0.1)


class FoxgloveClient:
    """The client side of Foxglove's WebSocket protocol, as Foxglove's app speaks it (the parts used here)."""

    def __init__(self, ws: Connection) -> None:
        self.ws = ws
        assert ws.subprotocol == SUBPROTOCOL
        info = json.loads(ws.recv(timeout=10))
        assert info["op"] == "serverInfo", info
        self.channels: dict[int, dict[str, Any]] = {}
        while not self.channels:
            self.handle(ws.recv(timeout=10))
        self.subscriptions: dict[int, str] = {}

    def handle(self, message: str | bytes) -> tuple[str, int, bytes] | None:
        if isinstance(message, str):
            op = json.loads(message)
            if op["op"] == "advertise":
                self.channels.update({c["id"]: c for c in op["channels"]})
            return None
        if message[0] != 1:  # 2: the server's time
            return None
        subscription = int.from_bytes(message[1:5], "little")
        return self.subscriptions[subscription], int.from_bytes(message[5:13], "little"), bytes(message[13:])

    def subscribe(self, topics: Iterator[str] | list[str] | None = None) -> None:
        wanted = set(topics) if topics is not None else {c["topic"] for c in self.channels.values()}
        subs = [{"id": cid, "channelId": cid} for cid, c in self.channels.items() if c["topic"] in wanted]
        self.subscriptions.update({s["id"]: self.channels[s["channelId"]]["topic"] for s in subs})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def receive(self, until: Callable[[dict[str, list]], bool], timeout_s: float = 20.0) -> dict[str, list]:
        """topic -> [(log time ns, payload)] until until(it) holds."""
        got: dict[str, list] = {}
        deadline = time.monotonic() + timeout_s
        while not until(got):
            assert time.monotonic() < deadline, {t: len(m) for t, m in got.items()}
            item = self.handle(self.ws.recv(timeout=max(0.1, deadline - time.monotonic())))
            if item is not None:
                got.setdefault(item[0], []).append(item[1:])
        return got


def has_scene(got: dict[str, list]) -> bool:
    return all(got.get(topic) for topic in SCENE) and len(got.get("/joint_state", [])) >= 50


def numbers_and_colours(message: Message) -> Iterator[tuple[str, float]]:
    """Every float of a protobuf message, named by its field ("color.r" for a colour's)."""
    for field, value in message.ListFields():
        values = value if field.is_repeated else [value]
        for v in values:
            if isinstance(v, Message):
                prefix = "color." if v.DESCRIPTOR.full_name == "foxglove.Color" else ""
                for name, number in numbers_and_colours(v):
                    yield (prefix + name if prefix else name), number
            elif isinstance(v, float):
                yield field.name, v


def check_scene(got: dict[str, list]) -> None:
    """The scene as a Foxglove client decodes it: frames finite, unit quaternions, chained to base; colours in
    [0, 1]; every number finite."""
    for topic, cls in SCENE.items():
        for _, payload in got[topic]:
            message = cls.FromString(payload)
            for name, number in numbers_and_colours(message):
                assert math.isfinite(number), (topic, name)
                if name.startswith("color."):
                    assert 0.0 <= number <= 1.0, (topic, name, number)
    for _, payload in got["/tf"]:
        transforms = {tf.child_frame_id: tf for tf in FrameTransforms.FromString(payload).transforms}
        assert {"brace", "arm", "shoulder", "link_7"} <= transforms.keys()
        for frame, tf in transforms.items():
            q = tf.rotation
            assert abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1.0) < 1e-5, frame
            seen = set()
            while frame != "base":
                assert frame not in seen and frame in transforms, f"{frame} is not chained to base"
                seen.add(frame)
                frame = transforms[frame].parent_frame_id
    spheres = [SceneUpdate.FromString(p) for _, p in got["/scene/strain_sphere"]]
    assert any(len(e.triangles) for s in spheres for e in s.entities), "the strain sphere's mesh"
    robot = [SceneUpdate.FromString(p) for _, p in got["/scene/robot"]]
    assert any(len(e.cylinders) for r in robot for e in r.entities), "the robot's links"


def log_messages(path: Path) -> dict[tuple[str, int], list[bytes]]:
    with open(path, "rb") as f:
        out: dict[tuple[str, int], list[bytes]] = {}
        for _, channel, message in make_reader(f).iter_messages():
            out.setdefault((channel.topic, message.log_time), []).append(bytes(message.data))
        return out


def log_channels(path: Path) -> dict[str, tuple[str, str, str, bytes]]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    out = {}
    for c in summary.channels.values():
        schema = summary.schemas[c.schema_id]
        out[c.topic] = (c.message_encoding, schema.name, schema.encoding, bytes(schema.data))
    return out


def advertised(channel: dict[str, Any]) -> tuple[str, str, str, bytes]:
    """A channel as advertised: protobuf schemas in base64, JSON Schemas as text."""
    data = channel["schema"]
    raw = base64.b64decode(data) if channel["schemaEncoding"] == "protobuf" else data.encode()
    return channel["encoding"], channel["schemaName"], channel["schemaEncoding"], raw


def finished(proc: subprocess.Popen[str], timeout_s: float = 60.0) -> str:
    out, _ = proc.communicate(timeout=timeout_s)
    assert proc.returncode == 0, out
    return out


def process_tree(pid: int) -> list[int]:
    pids, i = [pid], 0
    while i < len(pids):
        for task in Path(f"/proc/{pids[i]}/task").glob("*"):
            children = (task / "children").read_text().split() if (task / "children").exists() else []
            pids.extend(int(c) for c in children if int(c) not in pids)
        i += 1
    return pids


def listening_of(pids: list[int]) -> set[tuple[str, int]]:
    """(local address hex, port) of every TCP socket the processes hold open in LISTEN state."""
    inodes: set[str] = set()
    for pid in pids:
        for fd in Path(f"/proc/{pid}/fd").glob("*"):
            try:
                target = os.readlink(fd)
            except OSError:
                continue  # closed meanwhile
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    out: set[tuple[str, int]] = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, port = fields[1].rsplit(":", 1)
            if fields[3] == "0A" and fields[9] in inodes:
                out.add((address, int(port, 16)))
    return out


def test_a_session_is_served_live_with_the_logs_topics_schemas_and_bytes(tmp_path: Path) -> None:
    port, log = free_port(), tmp_path / "live.mcap"
    proc = run_session(log, 4.0, "--foxglove-port", str(port))
    try:
        with connect_when_up(f"ws://127.0.0.1:{port}") as ws:
            client = FoxgloveClient(ws)
            assert listening_addresses(port) == {LOOPBACK}  # 127.0.0.1 and nothing else
            client.subscribe()
            got = client.receive(has_scene)
    finally:
        out = finished(proc)
    assert f"ws://127.0.0.1:{port}" in out
    check_scene(got)
    channels = log_channels(log)
    assert {c["topic"]: advertised(c) for c in client.channels.values()} == channels  # the same channels
    in_log = log_messages(log)
    for topic, messages in got.items():  # every message received is the log's, to the byte, at its log time
        for t_ns, payload in messages:
            assert payload in in_log.get((topic, t_ns), []), (topic, t_ns)
    assert open_log(log).complete


def test_a_client_that_stalls_or_drops_does_not_touch_the_session_or_its_log(tmp_path: Path) -> None:
    port, log = free_port(), tmp_path / "stalled.mcap"
    proc = run_session(log, 5.0, "--foxglove-port", str(port))
    stalled = socket.socket()
    stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a small window: the server's side fills soon
    try:
        deadline = time.monotonic() + 30
        while stalled.connect_ex(("127.0.0.1", port)) != 0:
            assert time.monotonic() < deadline
            time.sleep(0.1)
        connected = time.monotonic()  # the writer is up: the loop has run for a second at most
        # max_queue 1: websockets stops reading the socket after one frame, and this client never reads
        with connect(f"ws://127.0.0.1:{port}", sock=stalled, subprotocols=[SUBPROTOCOL], max_queue=1,  # type: ignore[list-item]
                     max_size=None, open_timeout=10, close_timeout=0.5) as never_reads:  # fmt: skip
            FoxgloveClient(never_reads).subscribe()
            time.sleep(1.5)  # the loop runs on, and the stalled client's queue fills
            dropping = connect_when_up(f"ws://127.0.0.1:{port}")
            FoxgloveClient(dropping).subscribe()
            dropping.socket.shutdown(socket.SHUT_RDWR)  # gone without a closing handshake
            dropping.socket.close()
            with connect_when_up(f"ws://127.0.0.1:{port}") as ws:  # and a client that reads is served meanwhile
                reader = FoxgloveClient(ws)
                reader.subscribe(["/tf", "/joint_state"])
                got = reader.receive(lambda g: len(g.get("/tf", [])) >= 5 and len(g.get("/joint_state", [])) >= 50)
            assert proc.poll() is None, "the session ended early"
            out = finished(proc)  # with the stalled client still connected
            # its 5 s, the hold, and the live server's stop bounded (log_live.STOP_S), not waiting for the client
            assert time.monotonic() - connected < 15.0  # (waited for, it took 50 s)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "session ended (duration)" in out, out
    ticks = int(out.split("): ", 1)[1].split(" ticks")[0])
    t_tf = [t for t, _ in got["/tf"]]
    assert t_tf == sorted(t_tf)
    opened = open_log(log)
    assert opened.complete
    assert opened.topics["/joint_state"].messages == ticks  # every tick logged
    events = opened.table("/events")
    assert not [r for r in events["reason"] if "Foxglove" in r], "the live server never stopped"


def test_a_late_subscriber_gets_the_latest_robot_and_sphere_at_their_log_time() -> None:
    spec = ChannelSpec("protobuf", "foxglove.SceneUpdate", "protobuf", b"")
    live = LiveServer(0)
    port = live.start({"/scene/robot": spec, "/scene/strain_sphere": spec, "/events": spec})
    try:
        live.publish("/scene/robot", 10, b"robot")  # drawn once, before anyone is connected
        live.publish("/scene/strain_sphere", 20, b"sphere, first")
        live.publish("/scene/strain_sphere", 30, b"sphere, now")
        with connect_when_up(f"ws://127.0.0.1:{port}") as ws:
            client = FoxgloveClient(ws)
            client.subscribe()
            got: dict[str, list] = {}
            deadline, t_ns = time.monotonic() + 10, 40
            while not (got.get("/scene/robot") and got.get("/scene/strain_sphere")):
                assert time.monotonic() < deadline, got
                live.publish("/events", t_ns, b"event")  # the writer's next message carries the latched ones along
                t_ns += 1
                try:
                    item = client.handle(ws.recv(timeout=0.05))
                except TimeoutError:
                    continue
                if item is not None:
                    got.setdefault(item[0], []).append(item[1:])
        assert got["/scene/robot"] == [(10, b"robot")]
        assert got["/scene/strain_sphere"][-1] == (30, b"sphere, now")
    finally:
        live.stop()


def test_a_live_server_that_cannot_start_leaves_the_log_whole(tmp_path: Path) -> None:
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    path = tmp_path / "taken.mcap"
    with open(path, "wb") as f, taken:
        writer = LogWriter(f, None, None, None, 0.25, 0, live=LiveServer(taken.getsockname()[1]))  # type: ignore[arg-type]
        writer.start({"profile": "test"}, {}, 1_000)
        writer.frame("w", "/events", 2_000, {"kind": "start", "state": "running", "reason": "test", "detail": ""})
        writer.finish()
    log = open_log(path)
    assert log.complete
    reasons = list(log.table("/events")["reason"])
    assert reasons[-1] == "test" and "Address already in use" in reasons[0], reasons


def test_off_by_default_the_session_listens_on_no_port(tmp_path: Path) -> None:
    proc = run_session(tmp_path / "off.mcap", 2.0)
    seen: set[tuple[str, int]] = set()
    processes = 0
    try:
        while proc.poll() is None:
            pids = process_tree(proc.pid)
            processes = max(processes, len(pids))
            seen |= listening_of(pids)
            time.sleep(0.2)
    finally:
        finished(proc)
    assert processes >= 2, "the log writer process was not seen"
    assert seen == set()


# through the server -------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    proc = ServerProcess(tmp_path_factory.mktemp("live-data"), env={"CUFFGUARD_FOXGLOVE_LIVE": "1"}).start()
    yield proc
    proc.stop()


def refusal(url: str, **kwargs: Any) -> Any:
    """The HTTP answer that refused the upgrade."""
    with pytest.raises(InvalidStatus) as refused:
        connect(url, subprotocols=[SUBPROTOCOL], open_timeout=10, **kwargs)  # type: ignore[list-item]
    return refused.value.response


def refused_with(url: str, **kwargs: Any) -> int:
    return int(refusal(url, **kwargs).status_code)


def test_through_the_proxy_with_the_sessions_rules(live_server: ServerProcess) -> None:
    with login(live_server.url) as api:
        sid = api.post("/api/sessions", json={**DEMO, "duration_s": 60.0}).json()["id"]
        waiting = api.post("/api/sessions", json=DEMO).json()["id"]  # created, never started: not live
        patient = api.post("/api/patients", json=patient_body()).json()
        api.post("/api/users", json={"username": "livepat", "password": "long-enough-password", "role": "patient",
                                     "patient_id": patient["id"]})  # fmt: skip
        assert api.post(f"/api/sessions/{sid}/start").status_code == 200
        try:
            wait_status(api, sid, ("running",))
            config = json.loads((live_server.data_dir / "sessions" / f"{sid}.json").read_text())
            port = config["foxglove_port"]
            base = live_server.url.replace("http://", "ws://") + "/api/sessions"
            url = f"{base}/{sid}/foxglove"
            no_token = refusal(url)
            assert no_token.status_code == 401 and "token" in json.loads(no_token.body)["detail"]
            assert no_token.headers["x-content-type-options"] == "nosniff"  # the security headers, as on every answer
            assert refused_with(f"{url}?token=garbage") == 401
            with login(live_server.url, "livepat", "long-enough-password") as patient_client:
                assert refused_with(f"{url}?token={token_of(patient_client)}") == 403  # another patient's session
            token = token_of(api)
            assert refused_with(f"{base}/999999/foxglove?token={token}") == 404
            assert refused_with(f"{base}/{waiting}/foxglove?token={token}") == 409
            for origin in ("http://evil.example", "file://", "null", "https://app.foxglove.dev.evil.example"):
                other = refusal(f"{url}?token={token}", additional_headers={"Origin": origin})  # not allowed
                assert other.status_code == 409 and "another origin" in json.loads(other.body)["detail"], origin
            for cookie in (f"cuffguard_viewer={token}", f"token={token}"):  # never a cookie: nothing to borrow
                for page in ({}, {"Origin": WEB_APP}):
                    assert refused_with(url, additional_headers={"Cookie": cookie, **page}) == 401, (cookie, page)
            with connect_when_up(f"{url}?token={token}", additional_headers={"Origin": WEB_APP}) as ws:
                client = FoxgloveClient(ws)  # as Foxglove's web app opens it (the default allowed origin)
                client.subscribe()
                got = client.receive(has_scene)
            check_scene(got)
            assert listening_addresses(port) == {LOOPBACK}  # the writer's own server, on loopback only
            with connect_when_up(url, additional_headers={"Authorization": f"Bearer {token}"}) as ws:  # a script
                script = FoxgloveClient(ws)
                script.subscribe(["/joint_state"])
                script.receive(lambda g: len(g.get("/joint_state", [])) >= 10)
                assert api.post(f"/api/sessions/{sid}/stop").status_code == 200
                with pytest.raises(ConnectionClosed):  # the relay closes with the session
                    script.receive(lambda g: False, timeout_s=30)
        finally:
            api.post(f"/api/sessions/{sid}/stop")
        wait_status(api, sid, ("finished",))
        assert refused_with(f"{url}?token={token}") == 409  # ended: its log, not live
    assert token not in live_server.output() and "foxglove?token=[redacted]" in live_server.output()  # the log hides it


def values_of(data: Any) -> Iterator[Any]:
    """Every scalar of a JSON document."""
    if isinstance(data, dict):
        for value in data.values():
            yield from values_of(value)
    elif isinstance(data, list):
        for value in data:
            yield from values_of(value)
    else:
        yield data


def test_a_session_says_while_it_is_served_live_and_never_its_port(live_server: ServerProcess) -> None:
    with login(live_server.url) as api:
        sid = api.post("/api/sessions", json={**DEMO, "duration_s": 60.0}).json()["id"]
        assert api.get(f"/api/sessions/{sid}").json()["foxglove_live"] is False  # created: nothing to watch yet
        assert api.post(f"/api/sessions/{sid}/start").status_code == 200
        try:
            wait_status(api, sid, ("running",))
            port = json.loads((live_server.data_dir / "sessions" / f"{sid}.json").read_text())["foxglove_port"]
            answers = {"read": api.get(f"/api/sessions/{sid}").json(),
                       "listed": next(s for s in api.get("/api/sessions").json() if s["id"] == sid)}  # fmt: skip
            assert api.post(f"/api/sessions/{sid}/pause").status_code == 200
            answers["paused"] = wait_status(api, sid, ("paused",))  # the relay serves it paused too
            for what, row in answers.items():
                assert row["foxglove_live"] is True, (what, row["status"])
                assert "foxglove_port" not in row and port not in list(values_of(row)), what  # the loopback port
                assert not any(isinstance(v, str) and str(port) in v for v in values_of(row)), what
        finally:
            api.post(f"/api/sessions/{sid}/stop")
        ended = wait_status(api, sid, ("finished",))
        assert ended["foxglove_live"] is False  # its log now, no longer live


def test_the_origins_allowed_are_a_setting_checked_at_start(tmp_path: Path) -> None:
    assert Settings.from_env({}).foxglove_origins == (WEB_APP,)  # exactly Foxglove's web app, by default
    given = "https://App.Foxglove.dev:443, null,file://,http://10.0.0.2:8080,NULL"  # written as browsers send them
    assert parse_origins(given) == (WEB_APP, "null", "file://", "http://10.0.0.2:8080")
    assert parse_origins("http://viewer.example:80,https://[::1]:8443") == (
        "http://viewer.example",
        "https://[::1]:8443",
    )
    bad = {
        "https://*.foxglove.dev": "no wildcards",
        "*": "no wildcards",
        "https://app.foxglove.dev/": "no path, query or fragment; write https://app.foxglove.dev",
        "https://app.foxglove.dev/studio?x=1": "no path",
        "app.foxglove.dev": "is not an origin",
        "https://app.foxglove.dev,,null": "an empty origin",
        "https://user@app.foxglove.dev": "no user name",
        "https://app.foxglove.dev:70000": "the port must be 1..65535",
        "https://app..foxglove.dev": "is not a host name",
    }
    for value, message in bad.items():
        with pytest.raises(ValueError, match="CUFFGUARD_FOXGLOVE_ORIGINS") as refused:
            Settings.from_env({"CUFFGUARD_FOXGLOVE_ORIGINS": value})
        assert message in str(refused.value), (value, str(refused.value))
    starts: list[tuple[dict[str, str], list[str]]] = [
        ({"CUFFGUARD_FOXGLOVE_ORIGINS": "https://*.foxglove.dev"}, []),  # in the environment
        ({}, ["--foxglove-origins", "*"]),  # as the flag
    ]
    for env, flags in starts:
        cmd = [sys.executable, "-m", "app.cli", "serve", "--data", str(tmp_path / "data"), "--port", "0", *flags]
        done = subprocess.run(cmd, cwd=REPO, env={**os.environ, **env}, capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and "no wildcards" in done.stderr, (done.returncode, done.stderr)
        assert not (tmp_path / "data").exists()  # refused before anything started


def test_an_origin_the_admin_adds_is_let_through_and_the_default_no_longer(tmp_path: Path) -> None:
    server = ServerProcess(tmp_path, env={"CUFFGUARD_FOXGLOVE_LIVE": "1"}, args=("--foxglove-origins", "null")).start()
    try:
        url = server.url.replace("http://", "ws://") + "/api/sessions/1/foxglove"
        own = server.url  # the server's own origin, always
        for origin, status in (("null", 401), (own, 401), (WEB_APP, 409), ("file://", 409)):
            # the origin is checked first: 401 (no token) means the origin was let through
            assert refused_with(url, additional_headers={"Origin": origin}) == status, origin
    finally:
        server.stop()
