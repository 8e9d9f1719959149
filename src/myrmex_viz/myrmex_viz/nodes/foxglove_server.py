"""``foxglove_server``: the running graph in Foxglove, over the Foxglove WebSocket protocol.

Every ``discovery_period`` the node looks at the graph's topics and serves the ones
:mod:`myrmex_viz.bridge` selects: one Foxglove channel per topic, ``cdr`` messages with the
type's ``ros2msg`` schema (:mod:`myrmex_ros_util.schemas`), fed with the raw bytes of an
rclpy subscription (no decoding, no copy into Python messages), logged at the receive time
on the node clock (sim time under ``use_sim_time``, which the server also broadcasts so the
Foxglove timeline follows it). The last message of a latched topic (``robot_description``,
``tf_static``) is sent again when a client subscribes to it.

The server is a door into the robot. It listens on ``host`` (``127.0.0.1`` by default:
this machine only) and advertises no capability through which a client acts on the graph:
a client's attempt to advertise and publish is refused by the server, and parameters and
services are not offered. ``allow_client_publish: true`` turns client publishing on; each
channel a client advertises then becomes a ROS publisher of its type (``cdr`` only), for
example ``cmd_vel`` from Foxglove's Teleop panel. Read the package README before
listening on another interface.
"""

from __future__ import annotations

import importlib
import sys
import threading
from typing import Any

import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ClientChannel, ServerListener
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.schemas import SchemaNotFoundError, ros2msg_schema
from myrmex_ros_util.spinning import run_node
from myrmex_viz.bridge import TopicPlan, plan_topic, wanted

__all__ = ['PARAMS', 'FoxgloveServer', 'main']

PARAMS = ParamTable([
    ParamSpec('host', '127.0.0.1', 'address the WebSocket server listens on (127.0.0.1: this '
              'machine only; 0.0.0.0: every interface, read the README first)',
              read_only=True),
    ParamSpec('port', 8765, 'TCP port of the WebSocket server (0: any free port, logged)',
              range=(0, 65535), read_only=True),
    ParamSpec('topics', [''], 'topics to serve (relative names in the node namespace); '
              'empty: every topic of the graph', read_only=True),
    ParamSpec('exclude', [''], 'topics never served', read_only=True),
    ParamSpec('allow_client_publish', False, 'let Foxglove clients publish on the graph '
              '(each advertised channel becomes a ROS publisher)', read_only=True),
    ParamSpec('discovery_period', 1.0, 'seconds between looks at the graph for new topics',
              range=(0.05, 60.0), read_only=True),
    ParamSpec('time_period', 0.1, 'seconds between broadcasts of the node clock to clients',
              range=(0.01, 10.0), read_only=True),
])

DEPTH = 10


def message_class(type_name: str) -> Any:
    """The Python class of ``pkg/msg/Type``.

    Raises:
        SchemaNotFoundError: the message package is not importable.
    """
    package, _, name = type_name.split('/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        msg = f'message type {type_name} has no Python module here'
        raise SchemaNotFoundError(msg) from None


class _Listener(ServerListener):
    """Server callbacks (they run on the server's threads): hand work to the node."""

    def __init__(self, node: FoxgloveServer) -> None:
        self.node = node

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self.node.lock:
            self.node.resend.add(channel.topic)

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        self.node.client_advertised(client.id, channel)

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        with self.node.lock:
            self.node.client_publishers.pop((client.id, client_channel_id), None)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        with self.node.lock:
            publisher = self.node.client_publishers.get((client.id, client_channel_id))
        if publisher is not None:
            publisher.publish(data)


class FoxgloveServer(Node):
    """Serves the graph's topics to Foxglove clients."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('foxglove_server', **kwargs)
        self.params = PARAMS.declare(self)
        self.topics = [t for t in self.params['topics'] if t]
        self.exclude = [t for t in self.params['exclude'] if t]
        self.lock = threading.Lock()
        self.channels: dict[str, Any] = {}
        self.latched: dict[str, bytes] = {}
        self.resend: set[str] = set()
        self.refused: set[str] = set()
        self.client_publishers: dict[tuple[int, int], Any] = {}
        capabilities = [Capability.Time]
        if self.params['allow_client_publish']:
            capabilities.append(Capability.ClientPublish)
        try:
            self.server = foxglove.start_server(
                name='myrmex', host=str(self.params['host']), port=int(self.params['port']),
                capabilities=capabilities, server_listener=_Listener(self),
                supported_encodings=['cdr'])
        except RuntimeError as exc:
            msg = f'cannot listen on {self.params["host"]}:{self.params["port"]}: {exc}'
            raise ParameterConfigError(msg) from None
        self.get_logger().info(
            f'Foxglove WebSocket server on ws://{self.params["host"]}:{self.server.port}'
            f' (client publish {"on" if self.params["allow_client_publish"] else "off"})')
        self.create_timer(float(self.params['discovery_period']), self.discover)
        self.create_timer(float(self.params['time_period']), self.tick)
        self.discover()

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or topic in self.refused:
                continue
            if not wanted(topic, self.topics, self.exclude, self.get_namespace()):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            plan = plan_topic(
                topic, types,
                [i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos],
                [i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos])
            if plan is not None:
                self.serve(plan)

    def serve(self, plan: TopicPlan) -> None:
        try:
            schema = ros2msg_schema(plan.type_name)
            cls = message_class(plan.type_name)
        except SchemaNotFoundError as exc:
            self.refused.add(plan.topic)
            self.get_logger().warning(f'{plan.topic} not served: {exc}')
            return
        channel = foxglove.Channel(plan.topic, message_encoding='cdr', schema=foxglove.Schema(
            name=plan.type_name, encoding='ros2msg', data=schema.encode()))
        qos = QoSProfile(
            depth=DEPTH,
            reliability=(ReliabilityPolicy.RELIABLE if plan.reliable
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if plan.latched
                        else DurabilityPolicy.VOLATILE))

        def forward(data: bytes, topic: str = plan.topic) -> None:
            if topic in self.latched:
                self.latched[topic] = data
            channel.log(data, log_time=self.get_clock().now().nanoseconds)

        if plan.latched:
            self.latched[plan.topic] = b''
        self.channels[plan.topic] = channel
        self.create_subscription(cls, plan.topic, forward, qos, raw=True)
        self.get_logger().info(f'serving {plan.topic} ({plan.type_name}'
                               f'{", latched" if plan.latched else ""})')

    def tick(self) -> None:
        now = self.get_clock().now().nanoseconds
        self.server.broadcast_time(now)
        with self.lock:
            topics, self.resend = self.resend, set()
        for topic in topics:
            data = self.latched.get(topic)
            if data:
                self.channels[topic].log(data, log_time=now)

    def client_advertised(self, client_id: int, channel: ClientChannel) -> None:
        if channel.encoding != 'cdr':
            self.get_logger().warning(
                f'client channel {channel.topic} refused: encoding {channel.encoding}, not cdr')
            return
        try:
            cls = message_class(channel.schema_name)
        except (SchemaNotFoundError, ValueError) as exc:
            self.get_logger().warning(f'client channel {channel.topic} refused: {exc}')
            return
        publisher = self.create_publisher(cls, channel.topic, DEPTH)
        with self.lock:
            self.client_publishers[(client_id, channel.id)] = publisher
        self.get_logger().info(f'client {client_id} publishes {channel.topic}')

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the server until SIGINT/SIGTERM; returns 1 if it cannot listen or a parameter is bad."""
    return run_node('foxglove_server', FoxgloveServer, (ParameterConfigError,), args)


if __name__ == '__main__':
    sys.exit(main())
