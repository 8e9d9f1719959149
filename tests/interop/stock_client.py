"""A stock ROS 2 client: imports rclpy and the standard message packages only, nothing of ours.

Run as ``python stock_client.py NAMESPACE [NAMESPACE ...]``. For each namespace it gets the
latched ``robot_description``, echoes one ``imu/data``, and lists, reads, describes and sets
``imu_fusion`` parameters through the standard parameter services, as ``ros2 param`` would.
It writes one JSON report on stdout.
"""

from __future__ import annotations

from pathlib import Path
import sys
import time
from typing import Any

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import Imu
from std_msgs.msg import String

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from support.stock import run_client  # stock itself (tests/support/stock.py)

TIMEOUT = 30.0


def wait_for(node: Node, predicate: Any, timeout: float = TIMEOUT) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)
    return True


def call(node: Node, srv_type: Any, name: str, request: Any) -> Any:
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=TIMEOUT):
        return None
    future = client.call_async(request)
    wait_for(node, future.done)
    node.destroy_client(client)
    return future.result()


def double(name: str, value: float) -> Parameter:
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))


def probe(node: Node, ns: str) -> dict[str, Any]:
    report: dict[str, Any] = {}
    descriptions: list[str] = []
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, f'{ns}/robot_description',
                             lambda m: descriptions.append(m.data), latched)
    imu: list[Imu] = []
    node.create_subscription(Imu, f'{ns}/imu/data', imu.append, 10)
    wait_for(node, lambda: bool(imu))
    wait_for(node, lambda: bool(descriptions), 5.0)
    if descriptions:
        report['urdf_bytes'] = len(descriptions[0])
        report['urdf_revolute'] = descriptions[0].count('type="revolute"')
        report['urdf_is_robot'] = '<robot' in descriptions[0]
    if imu:
        q = imu[0].orientation
        report['imu'] = {'frame_id': imu[0].header.frame_id, 'w': q.w, 'x': q.x, 'y': q.y,
                         'z': q.z, 'cov0': imu[0].orientation_covariance[0]}
    target = f'{ns}/imu_fusion'
    listed = call(node, ListParameters, f'{target}/list_parameters', ListParameters.Request())
    report['param_names'] = sorted(listed.result.names) if listed else None
    described = call(node, DescribeParameters, f'{target}/describe_parameters',
                     DescribeParameters.Request(names=['kp', 'diagnostics_period']))
    if described:
        kp, period = described.descriptors
        report['kp_description'] = kp.description
        report['kp_range'] = [kp.floating_point_range[0].from_value,
                              kp.floating_point_range[0].to_value]
        report['period_read_only'] = period.read_only
    results = {}
    for label, param in (('valid', double('kp', 2.5)), ('out_of_range', double('kp', -1.0)),
                         ('read_only', double('diagnostics_period', 2.0))):
        reply = call(node, SetParameters, f'{target}/set_parameters',
                     SetParameters.Request(parameters=[param]))
        result = reply.results[0] if reply else None
        results[label] = {'successful': result.successful, 'reason': result.reason} \
            if result else None
    report['set'] = results
    got = call(node, GetParameters, f'{target}/get_parameters',
               GetParameters.Request(names=['kp']))
    report['kp_after'] = got.values[0].double_value if got else None
    return report


def probe_all(node: Node) -> dict[str, Any]:
    report: dict[str, Any] = {}
    for ns in sys.argv[1:]:
        report[ns] = probe(node, ns.rstrip('/'))
    wait_for(node, lambda: False, 0.5)
    report['nodes'] = sorted(
        (namespace.rstrip('/') + '/' + name)
        for name, namespace in node.get_node_names_and_namespaces())
    report['published_topics'] = sorted(
        name for name, _ in node.get_topic_names_and_types()
        if node.get_publishers_info_by_topic(name))
    return report


if __name__ == '__main__':
    sys.exit(run_client('stock_client', probe_all))
