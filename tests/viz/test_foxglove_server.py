"""The Foxglove server as a process, a WebSocket client in this test speaking the Foxglove
protocol (foxglove.sdk.v1): it gets the robot's channels, the URDF and transforms,
the server listens on loopback only, and a client's publish is refused unless allowed."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
import socket
import struct
import time
from typing import Any

import pytest

from myrmex_bringup.graph import NodeLaunch
from myrmex_description.nodes.description_publisher import load_urdf
import myrmex_kinematics as mk

pytestmark = pytest.mark.integration
SUBPROTOCOL = 'foxglove.sdk.v1'  # the only one foxglove-sdk 0.30 accepts
MESSAGE_DATA = 0x01  # server binary opcode; also the client's message-data opcode


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def listening_addresses(port: int) -> set[str]:
    """Local addresses of the TCP sockets listening on ``port`` (from /proc/net/tcp*)."""
    found = set()
    for table, width in (('/proc/net/tcp', 8), ('/proc/net/tcp6', 32)):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, hex_port = local.split(':')
            if state == '0A' and int(hex_port, 16) == port:
                raw = bytes.fromhex(addr)
                if width == 8:
                    found.add(socket.inet_ntop(socket.AF_INET, raw[::-1]))
                else:
                    words = b''.join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                    found.add(socket.inet_ntop(socket.AF_INET6, words))
    return found


def graph(port: int, allow_publish: bool) -> list[NodeLaunch]:
    return [
        NodeLaunch('myrmex_description', 'description_publisher', 'description_publisher'),
        NodeLaunch('myrmex_description', 'state_publisher', 'state_publisher',
                   ('state_publisher.yaml',)),
        NodeLaunch('myrmex_viz', 'foxglove_server', 'foxglove_server',
                   ('foxglove_server.yaml',),
                   {'port': port, 'allow_client_publish': allow_publish,
                    'discovery_period': 0.2}),
    ]


async def session(port: int, topics: list[str], publish: bytes | None,
                  timeout: float = 20.0) -> dict[str, Any]:
    """Connect, subscribe to ``topics`` once advertised, collect the first message of each;
    optionally advertise /cmd_vel and send ``publish`` on it."""
    import websockets

    out: dict[str, Any] = {'first': {}, 'status': [], 'channels': {}}
    async with websockets.connect(f'ws://127.0.0.1:{port}',
                                  subprotocols=[SUBPROTOCOL]) as ws:  # type: ignore[list-item]
        connected = time.monotonic()
        subscribed: dict[int, str] = {}
        if publish is not None:
            await ws.send(json.dumps({'op': 'advertise', 'channels': [{
                'id': 7, 'topic': '/cmd_vel', 'encoding': 'cdr',
                'schemaName': 'geometry_msgs/msg/Twist'}]}))
            await ws.send(bytes([MESSAGE_DATA]) + struct.pack('<I', 7) + publish)
        deadline = connected + timeout
        while len(out['first']) < len(topics) and time.monotonic() < deadline:
            try:
                raw = await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
            except TimeoutError:
                break
            if isinstance(raw, bytes):
                if raw[0] == MESSAGE_DATA:
                    sub_id, = struct.unpack_from('<I', raw, 1)
                    topic = subscribed[sub_id]
                    out['first'].setdefault(topic, (time.monotonic() - connected, raw[13:]))
                continue
            msg = json.loads(raw)
            if msg['op'] == 'serverInfo':
                out['server_info'] = msg
            elif msg['op'] == 'status':
                out['status'].append(msg)
            elif msg['op'] == 'advertise':
                subs = []
                for ch in msg['channels']:
                    out['channels'][ch['topic']] = ch
                    if ch['topic'] in topics and ch['topic'] not in subscribed.values():
                        sub_id = len(subscribed) + 1
                        subscribed[sub_id] = ch['topic']
                        subs.append({'id': sub_id, 'channelId': ch['id']})
                if subs:
                    await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
            if publish is not None and msg['op'] != 'advertise':
                await ws.send(bytes([MESSAGE_DATA]) + struct.pack('<I', 7) + publish)
    return out


def publish_joint_states(rclpy_context: Any, seconds: float) -> None:
    from sensor_msgs.msg import JointState

    node = rclpy_context.node('joint_source')
    pub = node.create_publisher(JointState, 'joint_states', 10)

    def tick() -> None:
        msg = JointState(name=list(mk.JOINT_NAMES),
                         position=[float(v) for v in mk.load_model().q_stand.ravel()])
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)

    node.create_timer(0.05, tick)
    rclpy_context.spin_for(seconds)


def run_client(rclpy_context: Any, coroutine: Any) -> dict[str, Any]:
    """Run the client in a thread while this thread spins rclpy (the joint_states source)."""
    import concurrent.futures

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        future = pool.submit(asyncio.run, coroutine)
        while not future.done():
            rclpy_context.spin_for(0.05)
        return future.result()  # type: ignore[no-any-return]


def test_client_gets_urdf_and_transforms_and_cannot_publish(
        launch_nodes: Any, rclpy_context: Any, record_property: Any) -> None:
    from geometry_msgs.msg import Twist
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    port = free_port()
    launch_nodes(graph(port, allow_publish=False), wait_topics=['tf_static'])
    publish_joint_states(rclpy_context, 1.0)  # the server discovers /tf
    assert listening_addresses(port) == {'127.0.0.1'}

    twist = serialize_message(Twist())
    topics = ['/robot_description', '/tf_static', '/tf']
    heard: list[Any] = []
    probe = rclpy_context.node('cmd_probe')
    probe.create_subscription(Twist, 'cmd_vel', heard.append, 10)
    result = run_client(rclpy_context, session(port, topics, twist))

    info = result['server_info']
    assert 'clientPublish' not in info['capabilities']
    assert 'parameters' not in info['capabilities']
    assert set(topics) <= set(result['first']), f'got {sorted(result["first"])}'
    for topic in topics:
        assert result['channels'][topic]['encoding'] == 'cdr'
        assert result['channels'][topic]['schemaEncoding'] == 'ros2msg'
    assert result['channels']['/tf']['schemaName'] == 'tf2_msgs/msg/TFMessage'

    cdr = result['first']['/robot_description'][1]
    assert deserialize_message(cdr, String).data == load_urdf('')
    static = deserialize_message(result['first']['/tf_static'][1], TFMessage)
    assert sorted(t.child_frame_id for t in static.transforms) == [
        f'leg{i}_foot' for i in range(1, 7)]
    moving = deserialize_message(result['first']['/tf'][1], TFMessage)
    assert len(moving.transforms) == 18

    rclpy_context.spin_for(0.5)
    assert not heard, 'a client message reached the graph'
    assert not probe.get_publishers_info_by_topic('/cmd_vel')
    assert result['status'], 'the refused advertise was not reported to the client'
    record_property('first_message_s', {t: round(result['first'][t][0], 3) for t in topics})


def test_client_publish_when_allowed(launch_nodes: Any, rclpy_context: Any) -> None:
    from geometry_msgs.msg import Twist
    from rclpy.serialization import serialize_message

    port = free_port()
    launch_nodes(graph(port, allow_publish=True), wait_topics=['tf_static'])
    heard: list[Any] = []
    probe = rclpy_context.node('cmd_probe')
    probe.create_subscription(Twist, 'cmd_vel', heard.append, 10)
    cmd = Twist()
    cmd.linear.x = 0.06
    result = run_client(rclpy_context, session(port, ['/robot_description'],
                                               serialize_message(cmd)))
    assert 'clientPublish' in result['server_info']['capabilities']
    rclpy_context.spin_until(lambda: heard, timeout=10.0)
    assert heard and heard[0].linear.x == pytest.approx(0.06)
