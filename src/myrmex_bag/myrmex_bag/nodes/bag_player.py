"""``bag_player``: republish a bag with its original timing.

Publishes every selected topic of the bag (serialized bytes as recorded) with the QoS its
publishers offered, at the recorded inter-message intervals divided by ``rate``, from
``start_offset`` seconds into the bag, optionally looping, with remapping, and with
``/clock`` at ``clock_frequency`` Hz carrying the bag time. Messages go out from a
playback thread that sleeps on the monotonic clock until each is due; the executor thread
serves the node's services. The node exits when the bag ends (unless ``loop``).
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from myrmex_bag.errors import BagError
from myrmex_bag.metadata import TopicInfo
from myrmex_bag.playback import PlaybackClock, parse_remaps, parse_topics, remap
from myrmex_bag.reader import BagReader
from myrmex_bag.typesupport import message_class
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['PARAMS', 'BagPlayer', 'main']

PARAMS = ParamTable([
    ParamSpec('bag', '', 'bag directory to play (required)', read_only=True),
    ParamSpec('rate', 1.0, 'playback speed factor', range=(0.01, 100.0), read_only=True),
    ParamSpec('start_offset', 0.0, 'seconds into the bag to start from', range=(0.0, 1e9),
              read_only=True),
    ParamSpec('loop', False, 'play the bag again when it ends', read_only=True),
    ParamSpec('topics', '', 'topics to play, separated by spaces or commas; empty: all',
              read_only=True),
    ParamSpec('remap', '', 'from:=to pairs, separated by spaces or commas; a relative target '
              'resolves in the node namespace', read_only=True),
    ParamSpec('clock_frequency', 0.0, 'publish /clock with the bag time at this rate (Hz); '
              '0: off', range=(0.0, 10000.0), read_only=True),
    ParamSpec('delay', 0.0, 'seconds to wait after creating publishers before playing',
              range=(0.0, 3600.0), read_only=True),
    ParamSpec('wait_for_subscribers', 0.0, 'wait up to this many seconds until every '
              'publisher has a subscriber', range=(0.0, 3600.0), read_only=True),
])

_SPIN_NS = 400_000  # sleep until this close to a message, then yield-wait


def _offer_qos(info: TopicInfo) -> QoSProfile:
    offers = info.offered_qos_profiles
    reliable = all(o.get('reliability') != 'best_effort' for o in offers)
    latched = bool(offers) and all(o.get('durability') == 'transient_local' for o in offers)
    depth = max([int(o.get('depth') or 0) for o in offers] + [10 if not latched else 1])
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _sleep_until(due_ns: int, stop: threading.Event) -> bool:
    while True:
        left = due_ns - time.monotonic_ns()
        if left <= 0:
            return not stop.is_set()
        if stop.is_set():
            return False
        if left > _SPIN_NS:
            stop.wait((left - _SPIN_NS) / 1e9)
        else:
            time.sleep(0)


class BagPlayer(Node):
    """Plays a bag; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('bag_player', **kwargs)
        self.params = PARAMS.declare(self)
        p = self.params
        if not p['bag']:
            msg = 'invalid parameters: bag: a bag directory is required'
            raise ParameterConfigError(msg)
        self.reader = BagReader(p['bag'])
        topics = self.reader.topics
        wanted = parse_topics(p['topics'])
        unknown = sorted(set(wanted) - set(topics))
        if unknown:
            msg = f'{p["bag"]}: no topic {", ".join(unknown)} (has {", ".join(sorted(topics))})'
            raise BagError(msg)
        remaps = parse_remaps(p['remap'])
        self.selected = [t for t in topics if not wanted or t in wanted]
        self._pubs: dict[str, Any] = {}
        for name in self.selected:
            info = topics[name]
            target = self.resolve_topic_name(remap(name, remaps))
            self._pubs[name] = self.create_publisher(
                message_class(info.type), target, _offer_qos(info))
        self._clock_pub = None
        if float(p['clock_frequency']) > 0.0:
            from rosgraph_msgs.msg import Clock as ClockMsg

            self._clock_type = ClockMsg
            self._clock_pub = self.create_publisher(ClockMsg, '/clock', 10)
        first = next(self.reader.messages(self.selected), None)
        if first is None:
            msg = f'{p["bag"]}: no messages on {", ".join(self.selected) or "any topic"}'
            raise BagError(msg)
        self.first_ns = first.log_time_ns
        self.published = 0
        self.done = threading.Event()
        self._stop = threading.Event()
        self._playback = threading.Thread(target=self._play, name='bag_playback', daemon=True)
        self._playback.start()

    def _wait_subscribers(self) -> None:
        deadline = time.monotonic() + float(self.params['wait_for_subscribers'])
        while time.monotonic() < deadline and not self._stop.is_set():
            if all(pub.get_subscription_count() > 0 for pub in self._pubs.values()):
                return
            self._stop.wait(0.01)

    def _play(self) -> None:
        p = self.params
        self._wait_subscribers()
        if self._stop.wait(float(p['delay'])):
            return
        start_ns = self.first_ns + int(round(float(p['start_offset']) * 1e9))
        self.get_logger().info(
            f'playing {len(self.selected)} topics of {p["bag"]} at rate {p["rate"]} from '
            f'{p["start_offset"]} s{" in a loop" if p["loop"] else ""}'
            f'{", /clock at " + str(p["clock_frequency"]) + " Hz" if self._clock_pub else ""}')
        while not self._stop.is_set():
            clock = PlaybackClock(start_ns, time.monotonic_ns(), float(p['rate']))
            next_tick = clock.wall_start_ns
            period = (int(1e9 / float(p['clock_frequency']))
                      if self._clock_pub is not None else 0)
            for message in self.reader.messages(self.selected, start_ns=start_ns):
                due = clock.due(message.log_time_ns)
                while period and next_tick <= due:
                    if not _sleep_until(next_tick, self._stop):
                        return
                    self._publish_clock(clock.bag_time(next_tick))
                    next_tick += period
                if not _sleep_until(due, self._stop):
                    return
                self._pubs[message.topic].publish(message.data)
                self.published += 1
            if not p['loop']:
                break
        self.done.set()
        self.get_logger().info(f'played {self.published} messages')
        if self.context.ok():
            self.context.try_shutdown()

    def _publish_clock(self, bag_ns: int) -> None:
        msg = self._clock_type()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        assert self._clock_pub is not None
        self._clock_pub.publish(msg)

    def destroy_node(self) -> None:
        """Stop the playback thread, then destroy the node."""
        stop = getattr(self, '_stop', None)
        if stop is not None:
            stop.set()
            self._playback.join(timeout=2.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Play a bag to its end (or until SIGINT/SIGTERM); returns 1 if it cannot start."""
    return run_node('bag_player', BagPlayer, (ParameterConfigError, BagError, OSError), args)


if __name__ == '__main__':
    sys.exit(main())
