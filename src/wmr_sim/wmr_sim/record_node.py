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
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.type_support import check_is_valid_msg_type

from wmr_common.ros_node import EXIT_FAILURE, Stopping, run_node, spin_until_stopped
from wmr_common.ros_parameters import ParameterBinder

from .bag import BagError, BagWriter, adapt_request_to_offers
from .bag_ros import import_message_type, qos_from_endpoint, qos_to_rclpy
from .parameters import RECORD_PARAMETERS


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

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('record', **kwargs)
        self._selection_changed = False
        self.parameters = ParameterBinder(self, RECORD_PARAMETERS, self.parameters_changed)
        values = self.parameters.values
        output = values['output'] or default_output()
        self.selection = self._selection()
        self.queue_depth = values['queue_depth']
        writer = BagWriter(output, compression=values['compression'],
                           chunk_size=values['chunk_size'])
        self.bag_directory = writer.directory
        self.recording = _RecordingThread(self, writer)
        self.recording.start()
        self._skipped: set[str] = set()
        self._closed = False
        self._use_sim_time = bool(self.get_parameter('use_sim_time').value)
        # Discovery runs on the steady clock and starts at once, also with use_sim_time: rosbag2
        # waits for /clock first, but the simulator holds sim time until every subscription of
        # the graph is matched, the recorder's included.
        self.discovery_timer = self.create_timer(
            values['discovery_period'], self.discovery_callback,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording to {writer.path}')
        self.discovery_callback()

    # --- parameters -----------------------------------------------------------------------------

    def parameters_changed(self, changes: dict[str, Any]) -> None:
        # the selection applies from the next discovery (the rest is read-only)
        if changes.keys() & {'topics', 'exclude', 'include_hidden'}:
            self._skipped.clear()
            self._selection_changed = True

    def _selection(self) -> TopicSelection:
        values = self.parameters.values
        names = tuple(t if t.startswith('/') else '/' + t for t in values['topics'])
        return TopicSelection(names, values['exclude'], values['include_hidden'])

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

    def close_bag(self) -> bool:
        """Stop subscribing and close the bag (summary, indexes, metadata.yaml).

        Returns False when the bag is incomplete (writing or closing it failed).
        """
        if self._closed:
            return self.recording.failed is None
        self._closed = True
        metadata = self.recording.finish()
        if self.recording.failed:
            self.get_logger().error(f'bag {self.bag_directory} is incomplete: '
                                    f'{self.recording.failed}')
        if metadata is not None:
            self.get_logger().info(
                f'bag closed: {metadata.message_count} messages on '
                f'{len(metadata.topics_with_message_count)} topics in {self.bag_directory}')
        return self.recording.failed is None

    def run(self, executor: Executor, stopping: Stopping) -> int | None:
        """Record until SIGINT/SIGTERM, then take what was delivered and close the bag.

        rclpy's own signal handlers would shut the context down at once, before the recorder
        could take what the middleware has delivered; run_node's only make ``stopping()``
        true, and the context is still up here. Exit code 1 when the bag is incomplete.
        """
        spin_until_stopped(self, executor, stopping)
        return None if self.close_bag() else EXIT_FAILURE

    def destroy_node(self) -> None:
        self.close_bag()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(RecordNode, name='record', args=args, spin=RecordNode.run,
                    startup_errors=(BagError,))


if __name__ == '__main__':
    sys.exit(main())
