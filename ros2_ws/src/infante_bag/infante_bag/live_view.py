"""The live view node: the running stack served over the Foxglove WebSocket protocol.

It subscribes to the stack's topics (:mod:`infante_ros.topics`) serialized, as the recorder
does, and logs each message, as it came (CDR), on a channel of Foxglove's own Python SDK
(``foxglove-sdk``): ``ros2msg`` schemas with the same text as the bags' (rosbag2's
``get_full_text``), log time the header stamp (sim time), else the receive time. Foxglove
(``Open connection`` -> ``Foxglove WebSocket`` -> ``ws://127.0.0.1:8765``) then shows the 3-D
view, the plots and the rest of the layout in ``foxglove/infante.json`` live.

Binds to 127.0.0.1 unless ``host`` says otherwise; ``port`` 0 takes a free port (the node's
``port`` attribute then says which).

Late clients: the node keeps the latest message of every transient-local topic (``/tf_static``,
the path, the hull) and logs it again to the client that subscribes to its channel, and to it
only (the SDK's ``ServerListener.on_subscribe``, and ``Channel.log``'s ``sink_id``: see
:func:`client_sink_id`), so a viewer that connects after start-up still gets the path, the marine
frames and the hull, and the viewers already connected do not get them twice.
Sim time: the server advertises the ``time`` capability and
broadcasts each ``/clock`` (at most every ``TIME_PERIOD_NS`` of sim time), so Foxglove's clock
is the simulator's, not the wall.
"""

from __future__ import annotations

import sys

from infante_core.errors import InputError
from rclpy.node import Node

import foxglove
from infante_bag.bag_writer import MessageDefinitions, stamp_from_cdr, stamp_offset
from infante_bag.recorder_node import message_class
from infante_ros import topics as stack_topics
from infante_ros.parameters import guard_parameters, int_range, string_list, text
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_ros.vehicle import vehicle_of, vehicles_specs

DEFAULT_PORT = 8765
#: Sim time between two time broadcasts to the clients [ns] (the /clock is 100 Hz).
TIME_PERIOD_NS = 20_000_000


def client_sink_id(client) -> int:
    """The sink a connected WebSocket client is to the SDK's channels (what ``Channel.log(sink_id=...)`` targets).

    foxglove-sdk's Python ``Client`` carries only the client's id (0.30.3). Its Rust core makes a
    connected client's ``ClientId`` and its ``SinkId`` side by side, each from a process-wide counter
    that starts at 1 (``rust/foxglove/src/websocket/connected_client.rs``: ``ClientId::next()``,
    ``SinkId::next()``); only an SDK MCAP writer or a remote-access gateway would take a sink id
    without a client id, and this process makes neither. So the two are equal. A change of the SDK
    that broke it would deliver a late client nothing: ``tests/test_viewers.py`` holds two clients
    to exactly one copy each of every latched topic.
    """
    return int(client.id)


class _Replay(foxglove.ServerListener):
    """Logs the latched topics' latest message again to the client that subscribes to their channel."""

    def __init__(self, node: LiveViewNode):
        self.node = node

    def on_subscribe(self, client, channel) -> None:
        self.node.replay(channel.topic, client_sink_id(client))


class LiveViewNode(Node):
    """Serves the stack's topics to Foxglove over WebSocket (foxglove-sdk), raw CDR."""

    def __init__(self, **kwargs):
        super().__init__("infante_live_view", **kwargs)
        self.declare_parameter("port", DEFAULT_PORT, int_range("WebSocket port (0: a free one)", 0, 65535))
        self.declare_parameter("host", "127.0.0.1", text("address to listen on (127.0.0.1: this machine only)"))
        self.declare_parameter("topics", [""], string_list("topics to serve; [''] = every topic of the stack"))
        wanted = [t for t in self.get_parameter("topics").value if t]
        unknown = sorted(set(wanted) - set(stack_topics.BY_NAME))
        if unknown:
            raise InputError(f"parameter 'topics': {unknown} are not stack topics "
                             f"(known: {sorted(stack_topics.BY_NAME)})")
        specs = [stack_topics.BY_NAME[t] for t in wanted] if wanted else list(stack_topics.STACK_TOPICS)
        # in a vehicle's namespace (/infante_1): that vehicle's topics; a fleet's view (parameter vehicles): every one's
        self.declare_parameter("vehicles", [""], string_list(
            "a fleet's vehicles whose topics to serve ([''] = this node's own: its namespace's)"))
        specs = vehicles_specs(specs, list(self.get_parameter("vehicles").value), vehicle_of(self))
        self.context_ = foxglove.Context()
        host = self.get_parameter("host").value
        try:
            self.server = foxglove.start_server(name="infante", host=host, port=self.get_parameter("port").value,
                                                context=self.context_, capabilities=[foxglove.Capability.Time],
                                                server_listener=_Replay(self))
        except Exception as exc:  # the SDK raises its own error type for a taken port or a bad host
            raise InputError(f"live view: cannot listen on {host}:{self.get_parameter('port').value} ({exc})") from None
        self.port = self.server.port
        self.latched: dict[str, tuple[bytes, int]] = {}  # transient-local topic -> (latest message, log time)
        self._latched_topics = {spec.name for spec in specs if spec.latched}
        self._last_time_ns = -TIME_PERIOD_NS
        self.replayed = 0
        definitions = MessageDefinitions()
        self.channels: dict[str, tuple[foxglove.Channel, int | None]] = {}
        for spec in specs:
            schema_text = definitions.schema(spec.msgtype)
            channel = foxglove.Channel(spec.name, schema=foxglove.Schema(
                name=spec.msgtype, encoding="ros2msg", data=schema_text.encode()), message_encoding="cdr",
                context=self.context_)
            self.channels[spec.name] = (channel, stamp_offset(spec.msgtype, schema_text))
            self.create_subscription(message_class(spec.msgtype), spec.name,
                                     lambda data, topic=spec.name: self._forward(topic, data),
                                     qos_from_spec(spec, any_writer=True), raw=True)
        self.forwarded = 0
        self.get_logger().info(f"live view: ws://{host}:{self.port} ({len(self.channels)} topics; in Foxglove: "
                               "Open connection -> Foxglove WebSocket)")
        guard_parameters(self)

    def _forward(self, topic: str, data: bytes) -> None:
        channel, offset = self.channels[topic]
        stamp = stamp_from_cdr(data, offset) if offset is not None else None
        log_time = stamp if stamp is not None else self.get_clock().now().nanoseconds
        if topic in self._latched_topics:
            self.latched[topic] = (bytes(data), log_time)
        channel.log(data, log_time=log_time)
        self.forwarded += 1
        if topic == "/clock" and stamp is not None and stamp >= self._last_time_ns + TIME_PERIOD_NS \
                and self.server is not None:
            self._last_time_ns = stamp
            self.server.broadcast_time(stamp)

    def replay(self, topic: str, sink_id: int | None = None) -> None:
        """Log ``topic``'s latest message again (a latched topic a client has just subscribed to) to ``sink_id``."""
        latest = self.latched.get(topic)
        if latest is not None:
            self.channels[topic][0].log(latest[0], log_time=latest[1], sink_id=sink_id)
            self.replayed += 1

    def close(self) -> None:
        """Stop serving (idempotent)."""
        if self.server is not None:
            self.server.stop()
            self.server = None


def main(args=None) -> int:
    """Serve until Ctrl-C or SIGTERM."""
    return spin_node(LiveViewNode, args, on_exit=lambda node: node.close())


if __name__ == "__main__":
    sys.exit(main())
