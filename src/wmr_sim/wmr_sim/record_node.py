"""Record node: records topics of the graph to a rosbag2-compatible MCAP bag.

The stand-in for ``ros2 bag record -s mcap`` (rosbag2 is not installable here). Every
``discovery_period`` it lists the graph's topics and subscribes to each new one that is selected
(all, the ``topics`` list, minus the ``exclude`` regex; hidden topics only when asked), as raw
CDR, with the QoS rosbag2 would request: reliable and transient local only when every publisher
offers them, so latched topics (``/map``, ``/plan``) published before the recorder started are
received. The publishers' QoS profiles and type hash go into the bag.

The subscriptions are served by a recording thread of their own that takes every waiting
message at once and writes it with :class:`wmr_sim.bag.BagWriter` (log time: the middleware's
receive timestamp; publish time: the source timestamp; sequence: the publisher's), so the
executor only handles parameters and discovery and compression never holds it up. SIGINT or
SIGTERM takes what was delivered, then closes the bag cleanly (summary, indexes,
metadata.yaml).
"""

from __future__ import annotations

import re
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.type_support import check_is_valid_msg_type

from .bag import BagError, BagWriter, adapt_request_to_offers
from .bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE
from .bag_ros import (
    describe,
    float_range,
    import_message_type,
    integer_range,
    qos_from_endpoint,
    qos_to_rclpy,
    result,
)

# Parameters that shape the bag file: fixed once recording started.
_FIXED_PARAMETERS = ('output', 'compression', 'chunk_size', 'queue_depth', 'discovery_period')


def default_output(now: float | None = None) -> str:
    """``runs/<timestamp>/bag`` relative to the working directory."""
    stamp = time.strftime('%Y-%m-%d_%H-%M-%S', time.localtime(now))
    return str(Path('runs') / stamp / 'bag')


def is_hidden_topic(name: str) -> bool:
    """A topic with a name token starting with ``_`` (ROS 2's hidden topics)."""
    return any(token.startswith('_') for token in name.split('/') if token)


@dataclass(frozen=True)
class TopicSelection:
    """Which topics to record: ``topics`` (empty: all), minus ``exclude``; hidden if asked."""

    topics: tuple[str, ...] = ()
    exclude: str = ''
    include_hidden: bool = False

    def selects(self, name: str) -> bool:
        if self.exclude and re.search(self.exclude, name):
            return False
        if self.topics:
            return name in self.topics
        return self.include_hidden or not is_hidden_topic(name)


def _validate(name: str, value: Any) -> str | None:
    """Why ``value`` is not acceptable for parameter ``name`` (None when it is)."""
    if name == 'exclude':
        try:
            re.compile(value)
        except re.error as error:
            return f"exclude '{value}' is not a valid regular expression: {error}"
    elif name == 'topics':
        for topic in value or ():
            if not topic or not topic.startswith('/') and not re.match(r'^[A-Za-z_~]', topic):
                return f"topics entry '{topic}' is not a topic name"
    elif name == 'compression':
        if value not in COMPRESSIONS:
            return f"compression '{value}' is not one of {sorted(COMPRESSIONS)}"
    elif name == 'discovery_period':
        # rclpy enforces the integer ranges exactly, but lets floats within a relative 1e-6 of
        # a bound pass its descriptor check
        if not 0.01 <= value <= 10.0:
            return f'discovery_period {value} s is outside [0.01, 10] s'
    return None


class _RecordingThread(threading.Thread):
    """Takes every message of the recorder's subscriptions and writes it to the bag.

    The subscriptions are rcl subscriptions of the record node that rclpy's executor does not
    see: this thread waits on them with its own wait set and, when one is ready, takes every
    message it holds (rclpy's executor takes one message per wait, several times slower). So
    the executor only serves parameters and discovery, and never waits for the disk or zstd;
    log times are the middleware's receive timestamps, so taking later changes nothing.
    """

    def __init__(self, node: RecordNode, writer: BagWriter) -> None:
        super().__init__(name='recording', daemon=True)
        self.node = node
        self.writer = writer
        self.lock = threading.Lock()  # guards the writer and the subscription list
        self.subscriptions: list[tuple[str, type, Any]] = []  # (topic, type, rcl handle)
        self.failed: str | None = None
        self._stop_requested = threading.Event()

    def add_topic(self, name: str, type_name: str, message_type: type, profiles: list,
                  type_hash: str | None, qos: Any) -> None:
        """Register the topic in the bag, then subscribe (so no message precedes its channel)."""
        with self.lock:
            self.writer.add_topic(name, type_name, offered_qos_profiles=profiles,
                                  type_description_hash=type_hash)
            check_is_valid_msg_type(message_type)  # also loads the type support
            with self.node.handle:
                handle = _rclpy.Subscription(self.node.handle, message_type, name,
                                             qos.get_c_qos_profile())
            self.subscriptions = self.subscriptions + [(name, message_type, handle)]

    def run(self) -> None:
        wait_set, waited_on = None, None
        while not self._stop_requested.is_set():
            subscriptions = self.subscriptions
            if not subscriptions:
                self._stop_requested.wait(0.05)
                continue
            if subscriptions is not waited_on:
                wait_set = _rclpy.WaitSet(len(subscriptions), 0, 0, 0, 0, 0,
                                          self.node.context.handle)
                waited_on = subscriptions
            wait_set.clear_entities()
            for _name, _type, handle in subscriptions:
                wait_set.add_subscription(handle)
            wait_set.wait(50_000_000)  # [ns] also the longest wait for a new topic or a stop
            ready = set(wait_set.get_ready_entities('subscription'))
            for name, message_type, handle in subscriptions:
                if handle.pointer in ready:
                    self._take_all(name, message_type, handle)

    def _take_all(self, name: str, message_type: type, handle: Any) -> None:
        while True:
            with handle:
                taken = handle.take_message(message_type, True)
            if taken is None:
                return
            data, info = taken
            if self.failed is not None:
                continue
            try:
                with self.lock:
                    self.writer.write(name, data, *self.node.times(info))
            except (BagError, OSError) as error:
                self.failed = str(error)
                self.node.get_logger().error(f'writing the bag failed, recording stopped: '
                                             f'{error}')

    def finish(self) -> Any:
        """Stop, take what the middleware has already delivered, close the bag."""
        self._stop_requested.set()
        self.join()
        for name, message_type, handle in self.subscriptions:
            self._take_all(name, message_type, handle)
            handle.destroy_when_not_in_use()
        with self.lock:
            try:
                return self.writer.close()
            except (BagError, OSError) as error:
                self.failed = self.failed or f'closing the bag failed: {error}'
                return None


class RecordNode(Node):
    """Records the selected topics into ``output`` until shut down."""

    def __init__(self) -> None:
        super().__init__('record')
        self._started = False
        self._selection_changed = False
        self.add_on_set_parameters_callback(self.parameters_callback)
        self._declare_parameters()
        output = self.get_parameter('output').value or default_output()
        self.selection = self._selection()
        self.queue_depth = int(self.get_parameter('queue_depth').value)
        writer = BagWriter(output,
                           compression=self.get_parameter('compression').value,
                           chunk_size=int(self.get_parameter('chunk_size').value))
        self.bag_directory = writer.directory
        self.recording = _RecordingThread(self, writer)
        self.recording.start()
        self._skipped: set[str] = set()
        self._closed = False
        self._use_sim_time = bool(self.get_parameter('use_sim_time').value)
        self._started = True
        period = float(self.get_parameter('discovery_period').value)
        # Discovery runs on the steady clock and starts at once, also with use_sim_time: rosbag2
        # waits for /clock first, but the simulator holds sim time until every subscription of
        # the graph is matched, the recorder's included.
        self.discovery_timer = self.create_timer(
            period, self.discovery_callback, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording to {writer.path}')
        self.discovery_callback()

    # --- parameters -----------------------------------------------------------------------------

    def _declare_parameters(self) -> None:
        self.declare_parameter('output', '', describe(
            'bag directory to create (must not exist); empty: runs/<timestamp>/bag'))
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, describe(
            'topics to record; empty or unset: every topic of the graph'))
        self.declare_parameter('exclude', '', describe(
            'regular expression (re.search); matching topics are not recorded'))
        self.declare_parameter('include_hidden', False, describe(
            'also record hidden topics (a name token starting with _) when topics is empty'))
        self.declare_parameter('compression', 'zstd', describe(
            'chunk compression', additional_constraints='zstd or none'))
        self.declare_parameter('chunk_size', DEFAULT_CHUNK_SIZE, describe(
            '[bytes] uncompressed size at which a chunk is written; a SIGKILL loses at most '
            'the last chunk', integer_range=integer_range(1024, 64 * 1024 * 1024)))
        self.declare_parameter('queue_depth', 10000, describe(
            'history depth of each subscription (keep_last); large so bursts are not dropped',
            integer_range=integer_range(1, 100000)))
        self.declare_parameter('discovery_period', 0.1, describe(
            '[s] how often the graph is searched for new topics',
            floating_point_range=float_range(0.01, 10.0)))

    def parameters_callback(self, parameters: list[Parameter]) -> Any:
        for parameter in parameters:
            if self._started and parameter.name in _FIXED_PARAMETERS:
                return result(f'{parameter.name} cannot change while recording; '
                              'restart the recorder')
            reason = _validate(parameter.name, parameter.value)
            if reason is not None:
                return result(reason)
        if self._started:
            names = {p.name for p in parameters}
            if names & {'topics', 'exclude', 'include_hidden'}:
                self._skipped.clear()
                self._selection_changed = True
        return result(None)

    def _selection(self) -> TopicSelection:
        topics = self.get_parameter_or('topics', Parameter('topics', value=[])).value or ()
        names = tuple(t if t.startswith('/') else '/' + t for t in topics)
        return TopicSelection(names, self.get_parameter('exclude').value,
                              bool(self.get_parameter('include_hidden').value))

    # --- discovery and subscriptions ------------------------------------------------------------

    def discovery_callback(self) -> None:
        if self._closed:
            return
        if self._selection_changed:
            self._selection_changed = False
            self.selection = self._selection()
        for name, types in self.get_topic_names_and_types():
            # the writer is only changed from this (the executor's) thread, in add_topic
            if self.recording.writer.has_topic(name) or name in self._skipped:
                continue
            if not self.selection.selects(name):
                continue
            self._subscribe(name, types)

    def _subscribe(self, name: str, types: list[str]) -> None:
        if len(types) != 1:
            self.get_logger().warning(f"topic '{name}' has several types {types}; not recorded")
            self._skipped.add(name)
            return
        type_name = types[0]
        publishers = self.get_publishers_info_by_topic(name)
        if not publishers:
            return  # no publisher yet: its QoS is unknown; try again at the next discovery
        try:
            message_type = import_message_type(type_name)
        except BagError as error:
            self.get_logger().warning(f"topic '{name}' not recorded: {error}")
            self._skipped.add(name)
            return
        offers = [qos_from_endpoint(info) for info in publishers]
        hashes = {str(info.topic_type_hash) for info in publishers}
        type_hash = hashes.pop() if len(hashes) == 1 else ''
        if type_hash.startswith('RIHS00') or not type_hash.startswith('RIHS'):
            type_hash = None  # let the writer read it from the installed type description
        request = adapt_request_to_offers(offers, depth=self.queue_depth)
        try:
            self.recording.add_topic(name, type_name, message_type, offers, type_hash,
                                     qos_to_rclpy(request))
        except BagError as error:
            self.get_logger().warning(f"topic '{name}' not recorded: {error}")
            self._skipped.add(name)
            return
        self.get_logger().info(
            f"subscribed to '{name}' [{type_name}] ({request.reliability}, {request.durability})")

    def times(self, info: dict[str, Any]) -> tuple[int, int, int | None]:
        """(log time, publish time [ns], sequence) of a message from its rmw message info.

        Log time is the receive time, or the node's sim time with use_sim_time (as rosbag2);
        publish time the publisher's source timestamp; sequence the publisher's number.
        """
        if self._use_sim_time:
            log_time = self.get_clock().now().nanoseconds
        else:
            log_time = info.get('received_timestamp') or time.time_ns()
        return (log_time, info.get('source_timestamp') or log_time,
                info.get('publication_sequence_number'))

    # --- closing --------------------------------------------------------------------------------

    def close_bag(self) -> None:
        """Stop subscribing and close the bag (summary, indexes, metadata.yaml)."""
        if self._closed:
            return
        self._closed = True
        metadata = self.recording.finish()
        if self.recording.failed:
            self.get_logger().error(f'bag {self.bag_directory} is incomplete: '
                                    f'{self.recording.failed}')
        if metadata is None:
            return
        self.get_logger().info(
            f'bag closed: {metadata.message_count} messages on '
            f'{len(metadata.topics_with_message_count)} topics in {self.bag_directory}')


def main(args: list[str] | None = None) -> None:
    # rclpy's own SIGINT/SIGTERM handlers shut the context down at once, before the recorder can
    # take what the middleware has delivered; ours only ask the loop to stop, then close_bag
    # takes the rest and closes the bag.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signal_number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signal_number, lambda *_: stop.set())
    try:
        node = RecordNode()
    except (BagError, InvalidParameterValueException, InvalidParameterTypeException) as error:
        rclpy.logging.get_logger('record').error(f'cannot start recording: {error}')
        rclpy.try_shutdown()
        sys.exit(1)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close_bag()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
