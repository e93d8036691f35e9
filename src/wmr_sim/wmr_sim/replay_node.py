"""Replay node: plays a recorded bag back onto the graph, standing in for the simulator.

The stand-in for ``ros2 bag play``. It reads a bag directory or a single ``.mcap`` (complete, or
truncated by a killed recorder: then the complete chunks, and it says how much) with
:class:`wmr_sim.bag.BagReader` and publishes every selected message on its original topic, with
the QoS its publishers offered when it was recorded (rosbag2's rule: the recorded profile when
they agree, else the default), at the recorded log-time spacing divided by ``rate``. Payloads go
out byte for byte as recorded.

With ``start_offset``, the last message before the offset of each transient local (latched)
topic is published first, so a replay started mid-run still provides ``/map`` and ``/plan``.

Clock: sim-time nodes need ``/clock``. If the bag recorded ``/clock`` (the simulator's) and it is
played, that is the clock. Otherwise, with ``publish_clock``, the node publishes ``/clock`` from
the log: before each message, the message's log time (like ``ros2 bag play --clock`` driven by
the playback time).
"""

from __future__ import annotations

import gc
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from wmr_common.errors import StartupError
from wmr_common.ros_node import EXIT_FAILURE, Stopping, run_node
from wmr_common.ros_parameters import ParameterBinder
from wmr_common.stamps import to_time

from .bag import BagError, BagMessage, BagReader, adapt_offer_to_recorded_offers
from .bag_ros import import_message_type, qos_to_rclpy
from .parameters import REPLAY_PARAMETERS

CLOCK_TOPIC = '/clock'
VOLATILE_DEPTH = 1000  # history of volatile publishers: slow subscribers must not drop messages
LATCHED_DEPTH = 10  # rosbag2's playback history, also what late joiners of latched topics get
_BUSY_WAIT = 0.0005  # [s] the last part of each wait is spent polling, for timing precision


@dataclass(frozen=True)
class PlaybackSettings:
    """What to play and how (all validated)."""

    bag: str
    rate: float = 1.0
    loop: bool = False
    topics: tuple[str, ...] = ()
    start_offset: float = 0.0  # [s] from the bag's first message
    publish_clock: bool = True
    wait_for_subscribers: bool = False
    wait_timeout: float = 10.0  # [s]
    delay: float = 0.0  # [s] before playing (after the wait for subscribers)


def _check_start_offset(reader: BagReader, start_offset: float) -> None:
    """BagError unless ``start_offset`` [s] leaves something of the bag to play."""
    if reader.start_time is None or start_offset == 0.0:
        return
    duration = (reader.end_time - reader.start_time) / 1e9  # [s]
    if start_offset > duration:
        raise BagError(f'start_offset {start_offset:g} s is beyond the end of {reader.path} '
                       f'(its messages span {duration:.3f} s)')


def schedule(messages: Iterator[BagMessage], first_log_time: int, rate: float,
             clock: Callable[[], float] = time.monotonic) -> Iterator[tuple[float, BagMessage]]:
    """``(wall time [s] to publish at, message)``: recorded log-time spacing divided by rate.

    The wall clock is read once the first message is in hand: reading and decompressing the
    first chunk takes milliseconds, which would otherwise make the first message late against
    all the others.
    """
    wall_start = None
    for message in messages:
        if wall_start is None:
            wall_start = clock()
        yield wall_start + (message.log_time - first_log_time) / 1e9 / rate, message


def _sleep_until(deadline: float, stop: threading.Event) -> bool:
    """Wait for the monotonic ``deadline``; False if asked to stop meanwhile."""
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return not stop.is_set()
        if remaining > _BUSY_WAIT:
            if stop.wait(remaining - _BUSY_WAIT):
                return False
        elif stop.is_set():
            return False


class ReplayNode(Node):
    """Publishes a bag's messages at their recorded timing."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('replay', **kwargs)
        self.parameters = ParameterBinder(self, REPLAY_PARAMETERS)
        self.settings = self._settings()
        self.reader = BagReader(self.settings.bag)
        for recovery in self.reader.recovered:
            self.get_logger().warning(recovery.describe())
        _check_start_offset(self.reader, self.settings.start_offset)
        self.publishers_by_topic = self._create_publishers()
        self.clock_publisher = None
        if self.settings.publish_clock and CLOCK_TOPIC not in self.publishers_by_topic:
            self.clock_publisher = self.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=VOLATILE_DEPTH,
                                               reliability=ReliabilityPolicy.RELIABLE))
        self.published = 0
        self.failure: str | None = None  # why playback stopped early (exit code 1)
        self.finished = threading.Event()
        self.stop_requested = threading.Event()
        self.player = threading.Thread(target=self.play, name='player', daemon=True)
        self.player.start()

    # --- parameters -----------------------------------------------------------------------------

    def _settings(self) -> PlaybackSettings:
        # every playback parameter is read-only: rclpy refuses changes during playback itself
        values = self.parameters.values
        return PlaybackSettings(
            bag=values['bag'], rate=values['rate'], loop=values['loop'],
            topics=tuple(t if t.startswith('/') else '/' + t for t in values['topics']),
            start_offset=values['start_offset'], publish_clock=values['publish_clock'],
            wait_for_subscribers=values['wait_for_subscribers'],
            wait_timeout=values['wait_timeout'], delay=values['delay'])

    # --- publishers -----------------------------------------------------------------------------

    def _create_publishers(self) -> dict[str, Any]:
        wanted = self.settings.topics or tuple(self.reader.topics)
        missing = [t for t in wanted if t not in self.reader.topics]
        for topic in missing:
            self.get_logger().warning(f"topic '{topic}' is not in {self.reader.path}; ignored")
        publishers: dict[str, Any] = {}
        self.latched_topics: list[str] = []
        for topic in wanted:
            summary = self.reader.topics.get(topic)
            if summary is None:
                continue
            try:
                message_type = import_message_type(summary.type)
            except BagError as error:
                self.get_logger().warning(f"topic '{topic}' cannot be played: {error}")
                continue
            recorded = list(summary.offered_qos_profiles)
            latched = bool(recorded) and recorded[0].durability == 'transient_local'
            profile, agreed = adapt_offer_to_recorded_offers(
                recorded, depth=LATCHED_DEPTH if latched else VOLATILE_DEPTH)
            if not agreed:
                self.get_logger().warning(
                    f"the recorded publishers of '{topic}' offered different QoS; "
                    'playing it with the default profile')
            publishers[topic] = self.create_publisher(message_type, topic, qos_to_rclpy(profile))
            if profile.durability == 'transient_local':
                self.latched_topics.append(topic)
        if not publishers:
            raise StartupError(f'{self.reader.path}: nothing to play (selected topics: '
                           f'{list(wanted) or "none"}, in the bag: {sorted(self.reader.topics)})')
        return publishers

    def _wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.settings.wait_timeout
        while True:
            lonely = [t for t, p in self.publishers_by_topic.items()
                      if p.get_subscription_count() == 0]
            if not lonely:
                return
            if time.monotonic() >= deadline or self.stop_requested.wait(0.05):
                break
        self.get_logger().warning(f'playing although these topics have no subscriber: {lonely}')

    # --- playback -------------------------------------------------------------------------------

    def play(self) -> None:
        """Thread body: publish the bag (again and again with loop), then wait for acks.

        A bag that turns out corrupt part-way (a chunk whose CRC fails) is played up to the
        bad chunk; the loss is logged and the exit code is 1.
        """
        try:
            if self.settings.wait_for_subscribers:
                self._wait_for_subscribers()
            if self.settings.delay > 0.0 and self.stop_requested.wait(self.settings.delay):
                return
            start = self.reader.start_time
            if start is None:
                self.get_logger().warning(f'{self.reader.path} holds no messages')
                return
            first = start + int(self.settings.start_offset * 1e9)
            latched = self._latched_state(first)  # the same for every pass of a loop
            while not self.stop_requested.is_set():
                count = self._play_once(first, latched)
                if self.failure is not None:
                    break
                self.get_logger().info(f'played {count} messages from {self.reader.path}')
                if not self.settings.loop or count == 0:
                    break
            self._wait_for_acknowledgements()
        except BagError as error:
            self.failure = str(error)
            self.get_logger().error(f'playback stopped: {error}')
        finally:
            self.finished.set()

    def _latched_state(self, first_log_time: int) -> list[BagMessage]:
        """The last message before ``first_log_time`` of each transient local topic."""
        if first_log_time <= (self.reader.start_time or 0) or not self.latched_topics:
            return []
        last: dict[str, BagMessage] = {}
        for message in self.reader.messages(self.latched_topics):
            if message.log_time >= first_log_time:
                break
            last[message.topic] = message
        return sorted(last.values(), key=lambda m: m.log_time)

    def _play_once(self, first_log_time: int, latched: list[BagMessage]) -> int:
        selected = list(self.publishers_by_topic)
        count = 0
        # a latched topic's state at the start offset (e.g. /map) is published first
        for message in latched:
            self.publishers_by_topic[message.topic].publish(message.data)
            count += 1
        messages = self.reader.messages(selected, start_time=first_log_time)
        last_clock = last_played = None
        # A garbage collection of this process's objects stalls for tens of ms; messages hold no
        # reference cycles, so collection can wait until the end of the pass.
        gc.freeze()
        gc.disable()
        try:
            for wall_time, message in schedule(messages, first_log_time, self.settings.rate):
                if not _sleep_until(wall_time, self.stop_requested):
                    break
                if self.clock_publisher is not None and message.log_time != last_clock:
                    self.clock_publisher.publish(Clock(clock=to_time(message.log_time)))
                    last_clock = message.log_time
                self.publishers_by_topic[message.topic].publish(message.data)
                count += 1
                last_played = message.log_time
        except BagError as error:
            self.failure = str(error)
            self.get_logger().error(self._loss(error, count - len(latched), first_log_time,
                                               last_played))
        finally:
            gc.enable()
            gc.unfreeze()
        self.published += count
        return count

    def _loss(self, error: BagError, played: int, first_log_time: int,
              last_played: int | None) -> str:
        """What a failure mid-bag cost: the messages played, and those of the bag not played."""
        where = ('before the first message' if last_played is None else
                 f'after {(last_played - first_log_time) / 1e9:.3f} s of the bag')
        text = f'playback stopped {where}: {error}; played {played} messages'
        if first_log_time == self.reader.start_time:
            total = sum(self.reader.topics[topic].message_count
                        for topic in self.publishers_by_topic)
            text += f' of {total}, {total - played} not played'
        return text

    def run(self, executor: Executor, stopping: Stopping) -> int | None:
        """Serve the node until playback is done or SIGINT/SIGTERM; 1 if playback failed."""
        while not stopping() and not self.finished.is_set():
            executor.spin_once(timeout_sec=0.1)
        self.stop()
        return None if self.failure is None else EXIT_FAILURE

    def stop(self) -> None:
        """Ask the player to stop and wait for it (up to 10 s)."""
        self.stop_requested.set()
        self.player.join(timeout=10.0)

    def destroy_node(self) -> None:
        self.stop()
        super().destroy_node()

    def _wait_for_acknowledgements(self) -> None:
        for publisher in self.publishers_by_topic.values():
            publisher.wait_for_all_acked(Duration(seconds=5))


def main(args: list[str] | None = None) -> int:
    return run_node(ReplayNode, name='replay', args=args, spin=ReplayNode.run,
                    startup_errors=(BagError,))


if __name__ == '__main__':
    sys.exit(main())
