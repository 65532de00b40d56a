"""SessionSupervisor: launches the control processes, relays their telemetry, sends them commands, watches
them end, and after a server restart adopts the ones still running.

Per session, in DATA/sessions/: <id>.json (the SessionConfig), <id>.mcap (the log, written by the control
process itself), <id>.out and <id>.err (its stdout, with the outcome JSON, and stderr; files rather than pipes,
so the process never blocks on, or dies with, the server). The process runs in its own process group
(start_new_session), so a signal to the server's group does not reach it; if the server dies, the session goes
on to its own end (a deliberate stop of the server stops its sessions: see stop()).

Commands and telemetry are authenticated (controller.control.channel): at launch the server makes a session
key, hands it to the control process in that process's environment only, and keeps it in DATA/sessions/<id>.key
(owner-only, in the owner-only sessions folder; deleted when the session ends) so that a restarted server can
adopt the session. Every command is sealed with it (a CommandSender per session); every telemetry datagram is
checked with it, and one that is forged, replayed, malformed or oversized is counted (`link_status`, and
`telemetry_rejected` in every relayed message) and dropped: never relayed, and no sign of life either. A stop
that the control process has not acknowledged in its telemetry (`command_counter`) within STOP_ACK_S (a flood
on its command port could crowd it out) is followed by SIGTERM, which ends the session through the same hold.

Telemetry: the server binds a UDP port per session on 127.0.0.1 (its number goes into the config) and a
thread relays every authenticated datagram to the session's WebSocket subscribers (each an asyncio queue that drops its
oldest message when full: a slow browser never slows the relay, and UDP never blocks the control process).
No datagram for UNRESPONSIVE_S (3 s) while running or paused (both send telemetry) marks the session
`unresponsive` (it is not killed).

The watcher thread (every 0.2 s) sees a process end (its exit status, or for an adopted one its PID gone),
waits for the log writer to close the log, and records the outcome (app.sessions.outcome) and the summary.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker

from app.core.config import Settings
from app.core.errors import Conflict
from app.models.threshold import ThresholdBase
from app.sessions import outcome
from app.store import sessions as store
from app.store.tables import SessionRecord, StrainMapFile, utc_now
from controller.control.channel import KEY_ENV, ChannelError, Opener, new_key, parse_key
from controller.control.commands import Command, operator_command, threshold_command
from controller.control.telemetry import CommandSender, open_telemetry
from controller.maps import TENDONS

POLL_S = 0.2
UNRESPONSIVE_S = 3.0
STARTUP_GRACE_S = 20.0  # before the first datagram (the process loads its maps and model: ~2 s)
QUEUE_SIZE = 256
STOP_ACK_S = 1.0  # telemetry this long after a stop, and the stop not acknowledged in it: SIGTERM (the same hold)
REPO = Path(__file__).resolve().parents[2]


@dataclass(eq=False)
class Subscriber:
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue[str] = field(default_factory=lambda: asyncio.Queue(QUEUE_SIZE))

    def offer(self, message: str) -> None:  # on the subscriber's event loop
        if self.queue.full():
            self.queue.get_nowait()
        self.queue.put_nowait(message)


@dataclass(eq=False)
class Watched:
    session_id: int
    pid: int
    command_port: int
    config_path: Path
    proc: subprocess.Popen[bytes] | None = None  # None: adopted after a restart (not our child)
    sock: socket.socket | None = None
    last_rx: float = field(default_factory=time.monotonic)  # liveness clock (also reset while stopping)
    telemetry_at: float = 0.0  # when the last authentic telemetry came (never reset: the stop fallback's evidence)
    seen: bool = False  # a datagram came
    unresponsive: bool = False
    key: bytes | None = None  # the session key (None: adopted without one; no commands, no telemetry)
    sender: CommandSender | None = None
    opener: Opener | None = None
    acked_counter: int = 0  # the last command counter the control process said it took
    commands_rejected: int = 0  # as the control process last said
    stop_counter: int = 0  # of the last stop sent, and when
    stop_sent_at: float = 0.0
    signalled: bool = False

    def __post_init__(self) -> None:
        if self.key is not None:
            self.sender = CommandSender(self.command_port, self.key)
            self.opener = Opener(self.key, "telemetry")

    def send(self, command: dict[str, object]) -> int:
        if self.sender is None:
            raise Conflict(f"session {self.session_id} has no session key on this server: it cannot be commanded")
        counter = self.sender.send(command)
        if command.get("command") == Command.STOP and not self.stop_counter:
            self.stop_counter, self.stop_sent_at = counter, time.monotonic()
        return counter

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
        if self.sender is not None:
            self.sender.close()


def _bind_udp(port: int = 0) -> socket.socket | None:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("127.0.0.1", port))
    except OSError:
        sock.close()
        return None
    sock.settimeout(0.5)
    return sock


def _free_tcp_port() -> int:
    """A TCP port free on 127.0.0.1 now (the kernel's choice; another program could take it before it is bound)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def pid_runs(pid: int, config_path: Path) -> bool:
    """Whether `pid` is a live (not zombie) control process of this config (guards against PID reuse)."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z" and str(config_path).encode() in cmdline


class SessionSupervisor:
    def __init__(self, sessions: sessionmaker[Session], settings: Settings) -> None:
        self._sessions = sessions
        self._dir = store.sessions_dir(settings.data_dir)
        self._foxglove_live = settings.foxglove_live  # each session served live to Foxglove on a port of its own
        self._lock = threading.Lock()
        self._watched: dict[int, Watched] = {}
        self._subscribers: dict[int, set[Subscriber]] = {}
        self._listeners: list[Callable[[int, str], None]] = []
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="cuffguard-sessions", daemon=True)

    # lifecycle ------------------------------------------------------------------------------------------------
    def start(self) -> list[int]:
        """Reconcile the sessions the store has as active, then watch; returns the ids adopted or ended."""
        self._dir.mkdir(mode=0o700, exist_ok=True)
        with self._sessions() as db:
            rows = store.active_sessions(db)
            for row in rows:
                path = self._dir / f"{row.id}.json"
                if row.pid and row.command_port and pid_runs(row.pid, path):
                    sock = _bind_udp(row.telemetry_port or 0) if row.telemetry_port else None
                    key = self._read_key(row.id)
                    self._adopt(Watched(row.id, row.pid, row.command_port, path, sock=sock, key=key))
                else:
                    self._record_end(db, row, None)
        self._thread.start()
        return [row.id for row in rows]

    def stop(self, timeout_s: float = 8.0) -> None:
        """A deliberate server stop ends its sessions safely: `stop` to each (the hold, then the log closed),
        and their outcomes are recorded (within timeout_s; any left are reconciled at the next start). A
        server that dies instead leaves them running to their own end."""
        self._stopping.set()
        self._thread.join(5.0)
        for w in list(self._watched.values()):
            with contextlib.suppress(OSError, Conflict):
                w.send(operator_command(Command.STOP))
        deadline = time.monotonic() + timeout_s
        while self._watched and time.monotonic() < deadline:
            for w in list(self._watched.values()):
                with contextlib.suppress(Exception):
                    self._check(w)
            time.sleep(POLL_S)
        with self._lock:
            for w in self._watched.values():
                w.close()

    # sessions ---------------------------------------------------------------------------------------------------
    def launch(self, db: Session, row: SessionRecord) -> None:
        """Start the created session `row`: Conflict if it is not created or its robot is busy."""
        with self._lock:
            db.refresh(row)  # as the last start left it (two starts at once: the second sees the first's)
            store.check_can_start(db, row)
            sock = _bind_udp()
            command_sock = _bind_udp()
            if sock is None or command_sock is None:
                for s in (sock, command_sock):
                    if s is not None:
                        s.close()
                raise Conflict("no free UDP port for the session's telemetry and commands")
            # The command socket is bound here and inherited by the control process: commands sent before it
            # has started (a stop right after the start) wait in the socket instead of being lost.
            telemetry_port, command_port = sock.getsockname()[1], command_sock.getsockname()[1]
            config = {**row.config, "telemetry_port": telemetry_port, "command_port": command_port,
                      "command_fd": command_sock.fileno()}  # fmt: skip
            if self._foxglove_live:  # a free loopback port now; the log writer binds it (log_live; a taken one: off)
                config["foxglove_port"] = _free_tcp_port()
            path = self._dir / f"{row.id}.json"
            path.write_text(json.dumps(config), encoding="utf-8")
            key = new_key()  # in the child's environment only, and kept owner-only for a restarted server
            self._write_key(row.id, key)
            try:
                with open(self._dir / f"{row.id}.out", "wb") as out, open(self._dir / f"{row.id}.err", "wb") as err:
                    proc = subprocess.Popen(
                        [sys.executable, "-m", "controller.control", "--config", str(path)],
                        stdin=subprocess.DEVNULL, stdout=out, stderr=err, cwd=REPO, start_new_session=True,
                        pass_fds=(command_sock.fileno(),), env={**os.environ, KEY_ENV: key.hex()},
                    )  # fmt: skip
            except BaseException:
                sock.close()
                self._key_path(row.id).unlink(missing_ok=True)  # no process: no session to adopt
                raise
            finally:
                command_sock.close()  # the control process has its own copy
            row.status, row.pid, row.started_at = "running", proc.pid, utc_now()
            row.telemetry_port, row.command_port, row.config = telemetry_port, command_port, config
            db.commit()
            self._adopt(Watched(row.id, proc.pid, command_port, path, proc=proc, sock=sock, key=key))

    def _key_path(self, session_id: int) -> Path:
        return self._dir / f"{int(session_id)}.key"

    def _write_key(self, session_id: int, key: bytes) -> None:
        path = self._key_path(session_id)
        path.unlink(missing_ok=True)  # a stale one from an earlier start
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(key.hex())

    def _read_key(self, session_id: int) -> bytes | None:
        path = self._key_path(session_id)
        try:
            if path.stat().st_mode & 0o077:
                print(f"cuffguard: {path} is readable by others: session {session_id} not commanded", file=sys.stderr)
                return None
            return parse_key(path.read_text(encoding="ascii"))
        except (OSError, ValueError, ChannelError):
            return None

    def link_status(self, session_id: int) -> dict[str, object] | None:
        """The authenticated link to a session's control process: datagrams refused each way (by reason, for
        telemetry), the telemetry taken; None when this server does not watch the session."""
        w = self._watched.get(session_id)
        if w is None:
            return None
        opener = w.opener
        return {
            "authenticated": w.key is not None,
            "telemetry_accepted": 0 if opener is None else opener.accepted,
            "telemetry_rejected": {} if opener is None else dict(opener.rejected),
            "commands_rejected": w.commands_rejected,
            "command_counter": w.acked_counter,
        }

    def command(self, db: Session, row: SessionRecord, command: Command) -> None:
        """pause | resume | stop, sent to the control process; the status follows (Conflict if it cannot)."""
        allowed = {
            Command.PAUSE: ("running",),
            Command.RESUME: ("paused",),
            Command.STOP: ("running", "paused", "stopping"),
        }
        if row.status not in allowed[command]:
            raise Conflict(f"session {row.id} is {row.status}; {command} needs it {' or '.join(allowed[command])}")
        watched = self._watched.get(row.id)
        if watched is None:
            raise Conflict(f"session {row.id} has no control process this server watches")
        watched.send(operator_command(command))
        row.status = {Command.PAUSE: "paused", Command.RESUME: "running", Command.STOP: "stopping"}[command]
        db.commit()

    def set_threshold(self, db: Session, row: SessionRecord, threshold: ThresholdBase) -> None:
        """A new threshold for a running or paused session: the control process computes the new zones off its
        loop and fades them in (docs/control.md); the session's record keeps the latest one sent."""
        watched = self._watched.get(row.id)
        if row.status not in ("running", "paused") or watched is None:
            raise Conflict(f"session {row.id} is {row.status}; a threshold change needs it running or paused")
        maps = db.get(StrainMapFile, row.map_id) if row.map_id is not None else None
        tendons = tuple(maps.tendons) if maps is not None else TENDONS
        watched.send(threshold_command(threshold.for_zones(tendons)))
        row.request = {**row.request, "threshold": threshold.model_dump(mode="json")}
        db.commit()

    def subscribe(self, session_id: int) -> Subscriber:
        sub = Subscriber(asyncio.get_running_loop())
        with self._lock:
            self._subscribers.setdefault(session_id, set()).add(sub)
        return sub

    def add_listener(self, listener: Callable[[int, str], None]) -> None:
        """listener(session_id, message) for every telemetry datagram of every session, on the relay thread
        (it must be quick: it delays the WebSocket subscribers of that session)."""
        with self._lock:
            self._listeners.append(listener)

    def unsubscribe(self, session_id: int, sub: Subscriber) -> None:
        with self._lock:
            self._subscribers.get(session_id, set()).discard(sub)

    def pid(self, session_id: int) -> int | None:
        watched = self._watched.get(session_id)
        return None if watched is None else watched.pid

    # internals --------------------------------------------------------------------------------------------------
    def _adopt(self, watched: Watched) -> None:
        self._watched[watched.session_id] = watched
        if watched.sock is not None:
            name = f"cuffguard-telemetry-{watched.session_id}"
            threading.Thread(target=self._relay, args=(watched,), name=name, daemon=True).start()

    def _relay(self, w: Watched) -> None:
        sock = w.sock
        assert sock is not None
        while not self._stopping.is_set():
            try:
                data = sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:  # closed: the session ended
                return
            if w.opener is None:
                continue  # no key: nothing this server can trust
            decoded = open_telemetry(w.opener, data)
            if decoded is None:  # forged, replayed, malformed: counted, dropped, and no sign of life
                continue
            w.last_rx = w.telemetry_at = time.monotonic()
            w.seen = True
            counter, rejected = decoded.get("command_counter"), decoded.get("commands_rejected")
            if isinstance(counter, int) and counter > w.acked_counter:
                w.acked_counter = counter
                if w.sender is not None:
                    w.sender.sealer.advance_past(counter)  # a restarted server goes on above the last one taken
            if isinstance(rejected, int):
                w.commands_rejected = rejected
            decoded["telemetry_rejected"] = w.opener.rejected_total
            message = json.dumps(decoded)
            with self._lock:
                subscribers = list(self._subscribers.get(w.session_id, ()))
                listeners = list(self._listeners)
            for sub in subscribers:
                with contextlib.suppress(RuntimeError):  # its loop closed
                    sub.loop.call_soon_threadsafe(sub.offer, message)
            for listener in listeners:
                try:
                    listener(w.session_id, message)
                except Exception as exc:  # a listener must never stop the relay
                    print(f"cuffguard: telemetry listener failed: {exc!r}", file=sys.stderr)

    def _loop(self) -> None:
        while not self._stopping.wait(POLL_S):
            for w in list(self._watched.values()):
                try:
                    self._check(w)
                except Exception as exc:  # the watcher must go on for the other sessions
                    print(f"cuffguard: watching session {w.session_id} failed: {exc!r}", file=sys.stderr)

    def _check(self, w: Watched) -> None:
        if w.proc is not None:
            exit_code = w.proc.poll()
            ended = exit_code is not None
        else:
            exit_code, ended = None, not pid_runs(w.pid, w.config_path)
        with self._sessions() as db:
            row = store.get_session(db, w.session_id)
            if ended:
                self._record_end(db, row, exit_code)
                with self._lock:
                    self._watched.pop(w.session_id, None)
                    w.close()
                return
            if (w.stop_counter and w.acked_counter < w.stop_counter and not w.signalled
                    and w.telemetry_at - w.stop_sent_at > STOP_ACK_S):  # fmt: skip
                # the process is alive (its own telemetry came STOP_ACK_S after the stop), and never took the stop
                # (a flood crowded it out, or it was lost): the same hold, by signal. Not `last_rx`: it is reset
                # while stopping, and a process still starting (no telemetry yet) has the stop waiting in its
                # socket; a SIGTERM then would kill it before its handler exists (found: a stop right after start
                # ended "failed, killed by SIGTERM" on a loaded machine)
                w.signalled = True
                print(f"cuffguard: session {w.session_id} did not acknowledge its stop: SIGTERM", file=sys.stderr)
                with contextlib.suppress(ProcessLookupError):
                    os.kill(w.pid, signal.SIGTERM)
            if row.status not in ("running", "paused"):  # stopping: the hold ends the process soon anyway
                w.last_rx = time.monotonic()
            silent = time.monotonic() - w.last_rx > (UNRESPONSIVE_S if w.seen else STARTUP_GRACE_S)
            if silent != row.unresponsive:
                row.unresponsive = silent
                row.reason = f"no telemetry for more than {UNRESPONSIVE_S:g} s" if silent else ""
                db.commit()

    def _record_end(self, db: Session, row: SessionRecord, exit_code: int | None) -> None:
        log = store.log_path(self._dir.parent, row.id)
        if log.exists():
            outcome.wait_for_complete_log(log)
        summary = outcome.log_summary(log, row.id)
        ended = outcome.decide(exit_code, self._dir / f"{row.id}.out", self._dir / f"{row.id}.err", summary)
        row.summary = summary
        store.mark_ended(db, row, ended.status, ended.reason, exit_code)
        # every end passes here (watched, or reconciled at a start): the key has nothing left to authenticate
        self._key_path(row.id).unlink(missing_ok=True)
