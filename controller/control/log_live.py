"""The session live in Foxglove: the log writer's own messages, also served over Foxglove's WebSocket protocol.

Off by default (SessionConfig.foxglove_port None). When on, the log writer process (controller.control.log_writer,
never the control loop) starts foxglove-sdk's WebSocket server on 127.0.0.1 only, at the session's port, with one
channel per log topic: the same topic names, message encodings and schemas as the MCAP log (the project's topics
as JSON with their JSON Schemas, the 3D scene as protobuf with Foxglove's FileDescriptorSets), and every message
the log gets, with the same bytes and log time. The server is reached from the network only through the session
server's authenticated proxy (app/api/routes/foxglove_proxy.py); docs/logs.md#live-in-foxglove.

What a client cannot stall: the SDK queues each client's messages in its own threads and drops the oldest when a
client's queue (BACKLOG_MESSAGES) is full, so `publish` never waits for a client; a channel no client subscribes
to costs one check. The server's stop waits for its clients to close, and a client that does not read would
hold it: `stop` waits STOP_S at most, after the log is closed (log_writer ends its process then).

The scene's topics drawn only now and then (the robot once, the strain sphere when it changes: LATCHED_TOPICS)
are sent again, their latest message, when a client subscribes to them, so a client that connects mid-session
sees the whole scene. A fault here stops only the live server (LiveServerError, said in the log's
events by the writer); the session and its log go on.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import TYPE_CHECKING, NamedTuple

from controller.errors import ControllerError

if TYPE_CHECKING:  # imported where a server is made (the writer process), not by the control process
    import foxglove
    import foxglove.websocket

HOST = "127.0.0.1"  # loopback only: the network reaches it through the server's proxy
SUBPROTOCOL = "foxglove.sdk.v1"  # the WebSocket subprotocol foxglove-sdk's server speaks
BACKLOG_MESSAGES = 4096  # per client, the oldest dropped past it (0.8 s of every topic at 500 Hz: 10 a tick)
LATCHED_TOPICS = frozenset({"/scene/robot", "/scene/strain_sphere"})  # sent again to each new subscriber
TIME_STEP_NS = 50_000_000  # the session's clock is broadcast (Foxglove's Time capability) this often, log time
STOP_S = 1.0  # the server's stop waits for its clients to close; one that stalls is not waited for longer


class LiveServerError(ControllerError):
    """The live Foxglove server cannot start or publish (a taken port, ...)."""


class ChannelSpec(NamedTuple):
    """One topic as the log writes it: message encoding ("json", "protobuf") and schema (name, encoding, data)."""

    message_encoding: str
    schema_name: str
    schema_encoding: str  # "jsonschema" or "protobuf"
    schema_data: bytes  # a JSON Schema, or a serialized FileDescriptorSet


def _resubscriptions(due: set[str]) -> foxglove.websocket.ServerListener:
    """A server listener that notes in `due` the latched topics a client subscribed to (called on the SDK's
    threads; the writer takes them from the set: one set operation each, atomic under the GIL)."""
    from foxglove.websocket import ChannelView, Client, ServerListener

    class Resubscriptions(ServerListener):
        def on_subscribe(self, client: Client, channel: ChannelView) -> None:
            if channel.topic in LATCHED_TOPICS:
                due.add(channel.topic)

    return Resubscriptions()


class LiveServer:
    """foxglove-sdk's WebSocket server on 127.0.0.1:port, one channel per log topic. port 0: any free port."""

    def __init__(self, port: int, name: str = "cuffguard session") -> None:
        import foxglove

        if not 0 <= port <= 65535:
            raise LiveServerError(f"the Foxglove port must be 0..65535, got {port}")
        self.requested_port = port
        self.name = name
        self.port: int | None = None  # bound, once started
        self._context = foxglove.Context()
        self._channels: dict[str, foxglove.Channel] = {}  # the SDK's, by topic
        self._latest: dict[str, tuple[int, bytes]] = {}  # latched topic -> (log time ns, message)
        self._due: set[str] = set()  # latched topics a client subscribed to since the last publish
        self._server: foxglove.WebSocketServer | None = None
        self._time_sent_ns: int | None = None

    def start(self, channels: Mapping[str, ChannelSpec]) -> int:
        """Advertise `channels` (topic -> spec) and listen; the bound port. LiveServerError if it cannot."""
        import foxglove
        from foxglove.websocket import Capability

        try:
            for topic, spec in channels.items():
                schema = foxglove.Schema(name=spec.schema_name, encoding=spec.schema_encoding, data=spec.schema_data)
                self._channels[topic] = foxglove.Channel(
                    topic, schema=schema, message_encoding=spec.message_encoding, context=self._context
                )
            self._server = foxglove.start_server(
                name=self.name,
                host=HOST,
                port=self.requested_port,
                capabilities=[Capability.Time],
                server_listener=_resubscriptions(self._due),
                context=self._context,
                message_backlog_size=BACKLOG_MESSAGES,
            )
        except Exception as exc:  # the SDK raises RuntimeError (a taken port) or ValueError
            self.stop()
            where = f"{HOST}:{self.requested_port}"
            raise LiveServerError(f"the live Foxglove server on {where} did not start: {exc}") from exc
        self.port = int(self._server.port)
        return self.port

    def publish(self, topic: str, t_ns: int, data: bytes) -> None:
        """One message of the log, at its log time (ns). Never waits for a client."""
        if topic in LATCHED_TOPICS:
            self._latest[topic] = (t_ns, data)
        while self._due:  # a client subscribed to a latched topic: its latest message again
            again = self._due.pop()
            if again in self._latest and again != topic:
                self._channels[again].log(self._latest[again][1], log_time=self._latest[again][0])
        channel = self._channels.get(topic)
        if channel is None or not channel.has_sinks():
            return
        channel.log(data, log_time=t_ns)
        if self._server is not None and (self._time_sent_ns is None or t_ns - self._time_sent_ns >= TIME_STEP_NS):
            self._server.broadcast_time(t_ns)
            self._time_sent_ns = t_ns

    def stop(self, timeout_s: float = STOP_S) -> bool:
        """Close the channels and the server (its clients are disconnected). Idempotent. False if the server had
        not stopped within timeout_s (a client that does not read blocks its close): it then stops in the
        background, or with the process."""
        server, self._server = self._server, None
        for channel in self._channels.values():
            channel.close()
        self._channels.clear()
        if server is None:
            return True
        stopping = threading.Thread(target=server.stop, name="cuffguard-live-stop", daemon=True)
        stopping.start()
        stopping.join(timeout_s)
        return not stopping.is_alive()
