"""``bag_recorder``: record topics as received into a rosbag2-layout MCAP bag.

Subscribes with ``raw=True`` (the serialized bytes are stored unchanged) to every topic, or
to a selection, as publishers appear; each topic's subscription QoS is adapted to its
publishers as rosbag2 does (reliable only if all offer it, transient-local only if all
offer it), and the publishers' offered QoS and type hash go into the bag. The node clock
stamps the receive time (``use_sim_time`` records sim time); the publisher's source
timestamp is the publish time. A steady timer ends the open chunk and rewrites
``metadata.yaml`` every ``flush_period`` s, so a SIGKILL loses at most that period.

With ``snapshot_parameters``, every node that appears in the graph is asked once for all its
parameters through the standard parameter services (ListParameters, GetParameters); the
answer is stored in the bag as an MCAP metadata record (see ``BagWriter.add_parameters``), so
an offline re-run knows the parameters a node started with even if its start-up
``/parameter_events`` were published before the recorder subscribed.
"""

from __future__ import annotations

from collections.abc import Mapping
import re
import sys
import time
from typing import Any

import rclpy
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from myrmex_bag.errors import BagError
from myrmex_bag.qos import QosDict, make_profile
from myrmex_bag.typesupport import message_class, type_hash
from myrmex_bag.writer import BagWriter, StorageOptions
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['PARAMS', 'BagRecorder', 'main', 'qos_to_dict']

PARAMS = ParamTable([
    ParamSpec('output', '', 'bag directory to create; empty: rosbag2_YYYY_MM_DD-HH_MM_SS',
              read_only=True),
    ParamSpec('topics', '', 'topics to record, separated by spaces or commas (relative names '
              'resolve in the node namespace); empty: all topics', read_only=True),
    ParamSpec('exclude', '', 'regular expression of topics not to record', read_only=True),
    ParamSpec('include_hidden', False, 'also record hidden topics (a path part starting with _)',
              read_only=True),
    ParamSpec('max_bagfile_size', 0, 'split to a new .mcap file after this many bytes; 0: never',
              range=(0, 2**62), read_only=True),
    ParamSpec('max_bagfile_duration', 0.0, 'split to a new .mcap file after this many seconds '
              'of message time; 0: never', range=(0.0, 1e9), read_only=True),
    ParamSpec('chunk_size', 256 * 1024, 'bytes of messages per MCAP chunk',
              range=(1024, 2**31), read_only=True),
    ParamSpec('compression', 'zstd', 'chunk compression', choices=('none', 'lz4', 'zstd'),
              read_only=True),
    ParamSpec('flush_period', 1.0, 'seconds (steady clock) between chunk flushes and metadata '
              'rewrites; bounds what a SIGKILL loses', range=(0.05, 3600.0), read_only=True),
    ParamSpec('discovery_period', 0.2, 'seconds (steady clock) between topic discoveries',
              range=(0.01, 60.0), read_only=True),
    ParamSpec('depth', 1000, 'subscription queue depth (a reliable keep-last reader drops the '
              'oldest samples when the recorder falls this far behind)', range=(1, 100000),
              read_only=True),
    ParamSpec('snapshot_parameters', True, "store every node's parameters once, asked through "
              'the standard parameter services', read_only=True),
])

_HIDDEN = re.compile(r'(^|/)_')


def _duration_ns(duration: Any) -> int:
    return int(duration.nanoseconds)


def qos_to_dict(qos: QoSProfile) -> QosDict:
    """A QoS profile reported by the graph as a rosbag2 metadata-v9 dict."""
    return make_profile(
        history=qos.history.name.lower(),
        depth=int(qos.depth),
        reliability=qos.reliability.name.lower(),
        durability=qos.durability.name.lower(),
        deadline_ns=_duration_ns(qos.deadline),
        lifespan_ns=_duration_ns(qos.lifespan),
        liveliness=qos.liveliness.name.lower(),
        lease_ns=_duration_ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def _request_qos(offers: list[QoSProfile], depth: int) -> QoSProfile:
    reliable = bool(offers) and all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(
        o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _default_output() -> str:
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


class BagRecorder(Node):
    """Records topics into a bag; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('bag_recorder', **kwargs)
        self.params = PARAMS.declare(self)
        p = self.params
        try:
            self._exclude = re.compile(p['exclude']) if p['exclude'] else None
        except re.error as exc:
            msg = f'invalid parameters: exclude: {exc}'
            raise ParameterConfigError(msg) from None
        wanted = [t for t in re.split(r'[\s,]+', p['topics']) if t]
        self._wanted = {self.resolve_topic_name(t) for t in wanted} if wanted else None
        options = StorageOptions(
            max_bagfile_size=int(p['max_bagfile_size']),
            max_bagfile_duration_ns=int(round(float(p['max_bagfile_duration']) * 1e9)),
            chunk_size=int(p['chunk_size']), compression=p['compression'])
        self.output = p['output'] or _default_output()
        self.writer = BagWriter(self.output, options,
                                custom_data={'recorded_by': 'myrmex_bag record'})
        self._subs: dict[str, Any] = {}
        self._snapshots: dict[str, _Snapshot] = {}
        self._skipped: set[str] = set()
        self.received = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(p['discovery_period']), self._discover, clock=steady)
        self.create_timer(float(p['flush_period']), self._flush, clock=steady)
        self.get_logger().info(
            f'recording to {self.output} '
            f'({"all topics" if self._wanted is None else ", ".join(sorted(self._wanted))})')
        self._discover()

    def _selected(self, topic: str) -> bool:
        if self._wanted is not None:
            return topic in self._wanted
        if not self.params['include_hidden'] and _HIDDEN.search(topic):
            return False
        return not (self._exclude and self._exclude.search(topic))

    def _discover(self) -> None:
        if self.params['snapshot_parameters']:
            self._discover_nodes()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or not self._selected(topic):
                continue
            if len(types) != 1:
                self._skipped.add(topic)
                self.get_logger().warn(f'{topic}: several types {types}; not recorded')
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # only subscribers so far; the offered QoS is not known yet
            self._subscribe(topic, types[0], infos)

    def _subscribe(self, topic: str, type_name: str, infos: list[Any]) -> None:
        try:
            cls = message_class(type_name)
            hashes = {str(i.topic_type_hash) for i in infos
                      if str(i.topic_type_hash).startswith('RIHS01_')}
            rihs = sorted(hashes)[0] if hashes else type_hash(type_name)
            offers = [i.qos_profile for i in infos]
            self.writer.add_topic(topic, type_name, [qos_to_dict(q) for q in offers], rihs)
        except BagError as exc:
            self._skipped.add(topic)
            self.get_logger().warn(f'{topic}: not recorded: {exc}')
            return

        def callback(data: bytes, info: Mapping[str, Any]) -> None:
            now = self.get_clock().now().nanoseconds
            self.writer.write(topic, data, now, int(info.get('source_timestamp', now)),
                              int(info.get('publication_sequence_number', 0)))
            self.received += 1

        depth = int(self.params['depth'])
        self._subs[topic] = self.create_subscription(
            cls, topic, callback, _request_qos(offers, depth), raw=True)  # type: ignore[arg-type]
        self.get_logger().info(f'subscribed to {topic} [{type_name}]')

    def _discover_nodes(self) -> None:
        own = self.get_fully_qualified_name()
        for name, namespace in self.get_node_names_and_namespaces():
            fqn = (namespace.rstrip('/') + '/' + name) if namespace != '/' else '/' + name
            if fqn != own and fqn not in self._snapshots and not name.startswith('_'):
                self._snapshots[fqn] = _Snapshot(self, fqn)
        for snapshot in self._snapshots.values():
            snapshot.step()

    def _flush(self) -> None:
        self.writer.flush()

    def destroy_node(self) -> None:
        """Close the bag (summary, footer, final ``metadata.yaml``), then the node."""
        writer = getattr(self, 'writer', None)
        if writer is not None:
            meta = writer.close()
            # The context may already be shut down: log under a name no node's /rosout
            # publisher handles.
            rclpy.logging.get_logger('myrmex_bag').info(
                f'closed {self.output}: {meta.message_count} messages on '
                f'{len(meta.topics)} topics')
        super().destroy_node()


class _Snapshot:
    """Asks one node for all its parameters (list, then get) without blocking the executor."""

    def __init__(self, recorder: BagRecorder, node: str) -> None:
        from rcl_interfaces.srv import GetParameters, ListParameters

        self.recorder = recorder
        self.node = node
        self.state = 'waiting'
        self._list = recorder.create_client(ListParameters, f'{node}/list_parameters')
        self._get = recorder.create_client(GetParameters, f'{node}/get_parameters')
        self._names: list[str] = []
        self._asked_ns = 0

    def step(self) -> None:
        if self.state == 'waiting' and self._list.service_is_ready() \
                and self._get.service_is_ready():
            from rcl_interfaces.srv import ListParameters

            self.state = 'listing'
            self._list.call_async(ListParameters.Request()).add_done_callback(self._on_list)

    def _on_list(self, future: Any) -> None:
        from rcl_interfaces.srv import GetParameters

        result = future.result()
        if result is None:
            self._finish()
            return
        self._names = list(result.result.names)
        self.state = 'getting'
        self._asked_ns = time.time_ns()
        self._get.call_async(GetParameters.Request(names=self._names)).add_done_callback(
            self._on_get)

    def _on_get(self, future: Any) -> None:
        from rclpy.parameter import parameter_value_to_python

        result = future.result()
        if result is not None:
            values = {}
            for name, value in zip(self._names, result.values, strict=False):
                py = parameter_value_to_python(value)
                values[name] = list(py) if isinstance(py, list | tuple) or hasattr(
                    py, 'tolist') else py
            # When asked (the values are at least that recent), on the system clock like the
            # publishers' source timestamps they are ordered against.
            self.recorder.writer.add_parameters(self.node, values, self._asked_ns)
        self._finish()

    def _finish(self) -> None:
        self.state = 'done'
        self.recorder.destroy_client(self._list)
        self.recorder.destroy_client(self._get)


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM; returns 1 if it cannot start."""
    return run_node('bag_recorder', BagRecorder, (ParameterConfigError, BagError, OSError), args)


if __name__ == '__main__':
    sys.exit(main())
