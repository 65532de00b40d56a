"""The session log as researchers open it: the 3D scene decoded with the schemas' own decoders (mcap's reader with
mcap-protobuf-support, and foxglove-schemas-protobuf's classes), frames chained to the root and agreeing with the
robot's kinematics, colours in range, poses finite; the reader API (controller.logs) on a new log and on a log of
the format before issue 14 (tests/data); CSV export; repair of a log cut short."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cache_lock import cache_lock
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from app.cli import main as cli
from controller.control.log_reader import read_log, summarize
from controller.logs import LogReadError, open_log, repair_log

OLD_LOG = Path(__file__).parent / "data" / "session_log_json_v0.mcap"  # JSON topics only, 0.2 s at 200 Hz


@pytest.fixture(scope="module")
def new_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 4 s exp3 session of the simulated patient at 500 Hz (it enters a zone at 1.5 s), as fast as it runs."""
    from app.cli import build_parser
    from app.cli.session import config_from_args
    from controller.control.session import run_session

    path = tmp_path_factory.mktemp("logs") / "session.mcap"
    args = build_parser().parse_args(["session", "run", "--profile", "demo", "--scenario", "exp3", "--duration", "4",
                                      "--rate", "500", "--fast", "--log", str(path)])  # fmt: skip
    outcome = run_session(config_from_args(args))
    assert outcome.reason == "duration", outcome
    return path


def decoded(path: Path, topic: str) -> list[tuple[int, Any]]:
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.log_time, proto) for _, _, m, proto in reader.iter_decoded_messages(topics=[topic])]


def _quat_to_R(q: Any) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def _in_root(transforms: dict[str, Any], frame: str) -> tuple[np.ndarray, np.ndarray]:
    """(R_base_frame, p_base_frame) by walking the chain up to the root."""
    R, p = np.eye(3), np.zeros(3)
    seen = set()
    while frame != "base":
        assert frame not in seen, f"a cycle at {frame}"
        seen.add(frame)
        tf = transforms[frame]
        R_parent = _quat_to_R(tf.rotation)
        p_parent = np.array([tf.translation.x, tf.translation.y, tf.translation.z])
        R, p = R_parent @ R, R_parent @ p + p_parent
        frame = tf.parent_frame_id
    return R, p


def test_the_scene_topics_carry_foxglove_schemas(new_log: Path) -> None:
    with open(new_log, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    expected = {"/tf": "foxglove.FrameTransforms", "/arm/actual": "foxglove.PoseInFrame",
                "/arm/reference": "foxglove.PoseInFrame", "/scene/arm": "foxglove.SceneUpdate",
                "/scene/strain_sphere": "foxglove.SceneUpdate", "/scene/robot": "foxglove.SceneUpdate"}  # fmt: skip
    for topic, name in expected.items():
        assert schemas[topic].name == name and schemas[topic].encoding == "protobuf", topic
    assert schemas["/joint_state"].encoding == "jsonschema"  # the project's own topics keep their schemas
    with open(new_log, "rb") as f:
        attachments = {a.name: a for a in make_reader(f).iter_attachments()}
    assert b"<robot" in attachments["iiwa7_brace.urdf"].data and b'link name="arm"' in attachments[
        "iiwa7_brace.urdf"
    ].data.replace(b"'", b'"')


def test_every_frame_chains_to_the_root_and_the_arm_frame_is_the_logged_pose(new_log: Path) -> None:
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms

    frames = decoded(new_log, "/tf")
    poses = dict(decoded(new_log, "/arm/actual"))
    # 30 Hz; a session faster than real time can outrun its writer, which then drops frames and says how many
    assert len(frames) + _dropped_in(open_log(new_log)) >= 4.0 * 30 - 2 and len(frames) >= 30
    for t_ns, message in frames:
        by_child = {tf.child_frame_id: tf for tf in message.transforms}
        assert len(by_child) == len(message.transforms), "a frame with two parents"
        for tf in message.transforms:
            values = [tf.translation.x, tf.translation.y, tf.translation.z, tf.rotation.x, tf.rotation.y,
                      tf.rotation.z, tf.rotation.w]  # fmt: skip
            assert np.all(np.isfinite(values))
            assert abs(np.linalg.norm(values[3:]) - 1.0) < 1e-5
            _in_root(by_child, tf.child_frame_id)  # reaches "base", no cycle
        assert {"link_1", "link_7", "flange", "brace", "arm", "shoulder", "arm_reference"} <= by_child.keys()
        R, p = _in_root(by_child, "arm")
        pose = poses[t_ns].pose  # the same tick's foxglove.PoseInFrame
        assert np.allclose(p, [pose.position.x, pose.position.y, pose.position.z], atol=3e-5)  # steps of 7.6 um
        assert np.allclose(R, _quat_to_R(pose.orientation), atol=3e-5)
    # the package's own class decodes the raw bytes the same way
    with open(new_log, "rb") as f:
        _, _, raw = next(make_reader(f).iter_messages(topics=["/tf"]))
    assert len(FrameTransforms.FromString(raw.data).transforms) == len(frames[0][1].transforms)


def test_the_arm_poses_follow_the_robot_kinematics(new_log: Path) -> None:
    from controller.robot.model import RobotModel

    robot = RobotModel()
    joints = {t: m for t, m in open_log(new_log).dicts("/joint_state")}
    poses = decoded(new_log, "/arm/actual")
    for t_ns, message in poses[::10]:
        assert message.frame_id == "base"
        R, p = robot.arm_pose(joints[t_ns]["q"])  # q logged to 1e-6 rad
        position = [message.pose.position.x, message.pose.position.y, message.pose.position.z]
        assert np.allclose(position, p, atol=2e-5)  # q to 1e-6 rad, positions to 7.6 um
        assert np.allclose(_quat_to_R(message.pose.orientation), R, atol=2e-5)


def test_scene_colours_are_in_range_and_the_sphere_is_a_mesh_of_the_grid(new_log: Path) -> None:
    sphere = decoded(new_log, "/scene/strain_sphere")
    assert len(sphere) >= 1
    unsafe_seen = False
    for _, update in sphere:
        (entity,) = update.entities
        mesh = entity.triangles[0]
        n = len(mesh.points)
        assert n == 45 * 36 and len(mesh.colors) == n  # the demo maps' PE x SE grid
        assert max(mesh.indices) < n and len(mesh.indices) % 3 == 0
        rgba = np.array([[c.r, c.g, c.b, c.a] for c in mesh.colors])
        assert np.all((rgba >= 0.0) & (rgba <= 1.0))
        assert np.all(np.isfinite([[p.x, p.y, p.z] for p in mesh.points]))
        unsafe_seen |= len(entity.lines) > 0  # a zone's outline
    assert unsafe_seen, "the zones of exp3's maps are drawn on the sphere"
    for topic in ("/scene/arm", "/scene/robot"):
        for _, update in decoded(new_log, topic):
            for entity in update.entities:
                colours = [p.color for p in (*entity.lines, *entity.spheres, *entity.cylinders)]
                assert colours and all(0.0 <= v <= 1.0 for c in colours for v in (c.r, c.g, c.b, c.a))
    (robot,) = [u for _, u in decoded(new_log, "/scene/robot")]
    assert {e.frame_id for e in robot.entities} == {f"link_{i}" for i in range(1, 8)}
    assert all(e.frame_locked for e in robot.entities)


def test_the_json_topics_keep_their_stated_precision(new_log: Path) -> None:
    from controller.control.log_precision import DECIMALS

    table = open_log(new_log).table("/joint_state")
    for name in ("q", "dq", "tau_cmd", "tau_measured"):
        scale = 10.0 ** DECIMALS["/joint_state"][name]
        assert np.allclose(table[name] * scale, np.round(table[name] * scale), atol=1e-6), name
    assert np.all(np.isfinite(table["q"]))


def test_the_reader_gives_topics_as_arrays_and_frames_and_the_config_and_zones(new_log: Path) -> None:
    log = open_log(new_log)
    assert log.complete
    topics = log.topics
    assert topics["/joint_state"].encoding == "json" and topics["/tf"].schema == "foxglove.FrameTransforms"
    strain = log.table("/strain")
    n = topics["/strain"].messages
    assert strain["t_s"].shape == (n,) and strain["tendons"].shape == (n, 4)
    assert 0.0 <= strain["t_s"][0] < strain["t_s"][-1] <= 4.1
    assert np.allclose(strain["combined"], strain["tendons"].max(axis=1), atol=1e-4)
    safety = log.table("/safety")
    assert safety["unsafe"].dtype == bool and safety["unsafe"].any()
    assert safety["maps[0].index"].dtype.kind == "i"
    arm = log.table("/arm/actual")  # foxglove.PoseInFrame read as the older logs' JSON Pose
    assert arm["position"].shape[1] == 3 and arm["orientation"].shape[1] == 4
    pd = pytest.importorskip("pandas")
    df = log.dataframe("/joint_state")
    assert isinstance(df, pd.DataFrame) and list(df.columns[:3]) == ["t_s", "q_0", "q_1"] and len(df) > 1900
    assert log.config["threshold"] == 2.4 and log.session["profile"] == "demo"
    (zones,) = log.zones
    assert zones.version == 1 and zones.t_s == 0.0 and zones.zones.count > 0
    with pytest.raises(LogReadError, match="no topic '/nope'"):
        log.table("/nope")


def test_a_log_of_the_format_before_the_scene_still_reads(tmp_path: Path) -> None:
    log = open_log(OLD_LOG)
    assert log.topics["/arm/actual"].encoding == "json" and "/tf" not in log.topics
    assert log.table("/arm/actual")["position"].shape == (40, 3)
    assert log.table("/joint_state")["q"].shape == (241, 7)
    assert log.zones[0].zones.count > 0 and log.config["rate_hz"] == 200.0
    s = summarize(read_log(OLD_LOG))
    assert s["complete"] and s["ticks"] == 40 and s["stop_reason"] == "duration"
    assert cli(["log", "summary", str(OLD_LOG)]) == 0
    assert cli(["log", "export", str(OLD_LOG), "--csv", str(tmp_path / "csv")]) == 0
    assert (tmp_path / "csv" / "arm_actual.csv").is_file()


def test_export_writes_one_csv_per_topic_with_every_message(new_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "csv"
    assert cli(["log", "export", str(new_log), "--csv", str(out)]) == 0
    log = open_log(new_log)
    with open(out / "joint_state.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    assert header[:3] == ["t_s", "q_0", "q_1"] and len(body) == log.topics["/joint_state"].messages
    q = log.table("/joint_state")["q"]
    assert np.array_equal(np.array([[float(v) for v in r[1:8]] for r in body]), q)  # numbers written in full
    assert (out / "tf.csv").is_file() and not (out / "scene_strain_sphere.csv").exists()
    session = json.loads((out / "session.json").read_text())
    assert session["metadata"]["profile"] == "demo" and session["config"]["rate_hz"] == 500.0
    assert (out / "zones-v1.json").is_file()


def test_repair_writes_a_complete_copy_of_a_log_cut_mid_chunk(new_log: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    shutil.copy(new_log, cut)
    with open(cut, "r+b") as f:
        f.truncate(int(new_log.stat().st_size * 0.6))  # inside a chunk, no summary, no footer
    with pytest.raises(Exception):  # noqa: B017 (whatever make_reader raises for a file without its footer)
        with open(cut, "rb") as f:
            list(make_reader(f).iter_messages())
    kept = open_log(cut)
    assert not kept.complete
    n = sum(info.messages for info in kept.topics.values())
    repaired = tmp_path / "repaired.mcap"
    assert cli(["log", "repair", str(cut), "--out", str(repaired)]) == 0
    with open(repaired, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == n
        assert {a.name for a in reader.iter_attachments()} >= {"config.json", "zones-v1.json"}
    assert open_log(repaired).complete
    assert cli(["log", "repair", str(cut), "--out", str(repaired)]) == 2  # never overwritten
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a log at all")
    with pytest.raises(LogReadError):
        repair_log(junk, tmp_path / "x.mcap")
    assert not (tmp_path / "x.mcap").exists()  # nothing left behind


def test_the_foxglove_layout_plots_fields_the_log_has(new_log: Path) -> None:
    import re

    layout = json.loads((Path(__file__).parents[1] / "docs" / "foxglove-layout.json").read_text())
    panels = layout["configById"]
    assert any(p.startswith("3D!") for p in panels) and layout["layout"]["first"].startswith("3D!")
    log = open_log(new_log)
    paths = [p["value"] for cfg in panels.values() for p in cfg.get("paths", [])]
    assert len(paths) >= 8
    for path in paths:  # /topic.field[index]
        match = re.fullmatch(r"(/[\w/]+)\.(\w+)\[(\d+)\]", path)
        assert match, path
        topic, field, index = match.group(1), match.group(2), int(match.group(3))
        assert log.table(topic)[field].shape[1] > index, path
    for topic in panels["3D!cuffguard"]["topics"]:
        assert log.topics[topic].schema.startswith("foxglove."), topic


MCAP_TS = {"@mcap/core": "2.2.2", "fzstd": "0.1.1", "protobufjs": "7.5.4"}


def test_foxglove_s_own_mcap_reader_opens_the_log_and_decodes_the_scene(new_log: Path) -> None:
    """@mcap/core (the TypeScript reader Foxglove uses) with its indexes, and protobufjs on the stored schemas;
    installed from the npm registry at test time into .cache/ (skipped without npm or the registry)."""
    import shutil
    import subprocess

    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("no node and npm (apt-get install npm) for Foxglove's TypeScript MCAP reader")
    cache = Path(__file__).parents[1] / ".cache" / "foxglove-reader"
    with cache_lock(cache):  # one install at a time (pytest-xdist workers, another test run)
        cache.mkdir(parents=True, exist_ok=True)
        if not (cache / "node_modules" / "@mcap" / "core").is_dir():
            done = subprocess.run([npm, "install", "--no-audit", "--no-fund", "--silent", "--prefix", str(cache),
                                   *(f"{k}@{v}" for k, v in MCAP_TS.items())],
                                  capture_output=True, text=True, timeout=300)  # fmt: skip
            if done.returncode != 0:
                pytest.skip(f"npm install failed: {done.stderr.strip()[-300:]}")
        script = cache / "read_log.mjs"  # beside its node_modules, so that its imports resolve
        shutil.copy(Path(__file__).parent / "foxglove_reader" / "read_log.mjs", script)
    done = subprocess.run([node, str(script), str(new_log)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    log = open_log(new_log)
    assert report["counts"] == {t: i.messages for t, i in log.topics.items() if i.messages}
    assert "base->base_link" in report["tf_frames"] and "flange->arm" in report["tf_frames"]
    assert report["sphere_points"] == 45 * 36 and report["colours_in_range"]
    assert report["strain"]["threshold"] == [2.4] * 4


def test_a_fault_in_the_scene_stops_the_scene_only(tmp_path: Path) -> None:
    """A drawing must never end a session: the scene's topics stop, a warning event says why, the rest goes on."""
    import io as _io

    from controller.control.log_writer import LogWriter

    class BrokenScene:
        def prepare(self) -> None:
            pass

        def messages(self, t_ns: int, packed: list, draw: bool) -> Any:
            raise ValueError("a bad ellipse")

    class Status:
        def send(self, _: object) -> None:
            pass

    rows: dict[str, dict[str, Any]] = {
        "/strain": {"tendons": [1.0], "combined": 1.0},
        "/arm/actual": {"frame_id": "base"},
    }
    f = _io.BytesIO()
    status: Any = Status()
    scene: Any = BrokenScene()
    writer = LogWriter(f, status, lambda packed: rows, scene, 0.25, 0)
    writer.start({"start_ns": "0"}, {}, 0)
    for k in range(10):
        writer.frame("t", "", k * 2_000_000, [])
    writer.finish()
    path = tmp_path / "broken.mcap"
    path.write_bytes(f.getvalue())
    log = open_log(path)
    assert log.complete and log.topics["/strain"].messages == 10
    assert log.topics["/arm/actual"].messages == 0  # no JSON in the protobuf channel
    (warning,) = [m for _, m in log.dicts("/events")]
    assert warning["kind"] == "warning" and "a bad ellipse" in warning["reason"]


def _demo_writer_parts() -> tuple[Any, Any]:
    """The demo patient's tick builder and 3D scene (no zones), as a session hands them to its log writer."""
    from controller.control.log_scene import SceneBuilder
    from controller.control.records import TickMessageBuilder
    from controller.control.strain_probe import StrainProbe
    from controller.maps import StrainMapSet
    from controller.shoulder import ShoulderFrame

    repo = Path(__file__).resolve().parents[1]
    maps = StrainMapSet.load(repo / "profiles" / "demo" / "strainmaps.npz")
    shoulder = ShoulderFrame(np.eye(3), np.array([0.6, 0.0, 0.4]), 0.3)
    scene = SceneBuilder(shoulder, maps.ar, maps.pe, maps.se, maps.strain, tuple(maps.tendons),
                         {"threshold": 2.4, "zones": []})  # fmt: skip
    return TickMessageBuilder(StrainProbe(maps), shoulder), scene


def _packed_tick(k: int) -> list:
    """A tick in records.pack_tick's layout (an arm at rest at [-60, 95, 60], k only moves the joints a little)."""
    R, p = np.eye(3).ravel().tolist(), [0.6, 0.0, 0.1]
    maps = [[7, -62.0, 0.5, 95.0, 60.0, False], [8, -58.0, 0.5, 95.0, 60.0, False]]
    return [[1e-4 * k] * 7, [0.0] * 7, [0.0] * 7, [0.0] * 7, [-60.0, 95.0, 60.0], [-60.0, 95.0, 60.0],
            [-60.0, 95.0, 60.0], R, p, R, p, [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3, False, False, False,
            maps, 1]  # fmt: skip


def _dropped_in(log: Any) -> int:
    reasons = [m["reason"] for _, m in log.dicts("/events") if m["kind"] == "warning"]
    return sum(int(r.split("dropped ")[1].split(" frames")[0]) for r in reasons if "3D scene dropped" in r)


def _frames_due(ticks_ns: list[int]) -> int:
    """How many SCENE_HZ frames a writer that keeps up draws for these tick times (log_scene's schedule)."""
    from controller.control.log_scene import SCENE_HZ

    period, next_ns, n = round(1e9 / SCENE_HZ), None, 0
    for t in ticks_ns:
        if next_ns is None or t >= next_ns:
            next_ns, n = t + period, n + 1
    return n


def test_a_writer_behind_the_loop_drops_the_scene_first_counts_it_and_keeps_every_state_tick(tmp_path: Path) -> None:
    """The loop hands its writer 4 s of ticks at once (far faster than the writer draws them): the writer is behind,
    so it drops the 3D scene's 30 Hz frames on the ticks it is late on (log_writer.SCENE_MAX_LAG_S) and says how
    many in /events; every state topic and the arm poses still have every tick, and the drawings are back once it
    has caught up (the last tick drawn is within the bound of the end)."""
    from controller.control.log_writer import SCENE_MAX_LAG_S
    from controller.control.session_log import SessionLog

    builder, scene = _demo_writer_parts()
    path = tmp_path / "behind.mcap"
    n, dt_ns = 2000, 2_000_000
    with SessionLog(path, {"profile": "test"}, start_ns=0, builder=builder, scene=scene) as log:
        for k in range(n):
            log.write_tick(k * 0.002, _packed_tick(k))
        assert log.healthy, log.failure
    read = open_log(path)
    assert read.complete
    for topic in ("/joint_state", "/shoulder/angles", "/strain", "/safety", "/wrench", "/shoulder/torques",
                  "/arm/actual", "/arm/reference"):  # fmt: skip
        assert read.topics[topic].messages == n, topic
    dropped, due = _dropped_in(read), _frames_due([k * dt_ns for k in range(n)])
    assert dropped > due // 4, (dropped, due)  # the writer was behind for most of the burst and dropped those
    assert read.topics["/tf"].messages + dropped == due and read.topics["/scene/arm"].messages + dropped == due
    assert read.topics["/scene/robot"].messages == 1 and read.topics["/scene/strain_sphere"].messages >= 1
    t_tf, t_end = read.table("/tf")["t_s"][-1], read.table("/joint_state")["t_s"][-1]
    assert t_end - t_tf <= SCENE_MAX_LAG_S + 1 / 30, (t_tf, t_end)  # caught up: the drawings are back


def test_the_scene_is_dropped_exactly_where_the_writer_lags_more_than_its_bound(tmp_path: Path) -> None:
    """The rule itself, in the writer: on a tick more than SCENE_MAX_LAG_S older than the newest frame read, a scene
    frame due is dropped (counted before the flush, so a kill keeps the count with its chunk); within it, drawn."""
    import io as _io

    from controller.control.log_writer import SCENE_MAX_LAG_S, LogWriter

    class Status:
        def send(self, _: object) -> None:
            pass

    builder, scene = _demo_writer_parts()
    f = _io.BytesIO()
    status: Any = Status()
    writer = LogWriter(f, status, builder, scene, 0.25, 0)
    writer.start({"start_ns": "0"}, {}, 0)
    dt_ns, batch = 2_000_000, 100  # 500 Hz; each batch read at once: its newest frame is 0.198 s after its first
    lag_ns = int(SCENE_MAX_LAG_S * 1e9)
    for first in range(0, 300, batch):
        writer.newest_ns = (first + batch - 1) * dt_ns
        for k in range(first, first + batch):
            writer.frame("t", "", k * dt_ns, _packed_tick(k))
    writer.finish()
    path = tmp_path / "rule.mcap"
    path.write_bytes(f.getvalue())
    log = open_log(path)
    assert log.topics["/strain"].messages == log.topics["/arm/actual"].messages == 300
    # the schedule of a writer that keeps up, split by the rule: due frames on late ticks dropped, the others drawn
    period, next_ns, drawn, dropped = round(1e9 / 30.0), None, 0, 0
    for k in range(300):
        t = k * dt_ns
        if next_ns is None or t >= next_ns:
            next_ns = t + period
            late = ((k // batch) * batch + batch - 1) * dt_ns - t > lag_ns
            dropped, drawn = dropped + late, drawn + (not late)
    assert dropped > 0 and drawn > 0
    assert log.topics["/tf"].messages == drawn and _dropped_in(log) == dropped == writer.scene_frames_dropped
