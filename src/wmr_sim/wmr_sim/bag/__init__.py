"""rosbag2 (Jazzy) compatible MCAP bags: writing, reading, recovery, decoding. No rclpy.

The recorder and replay nodes, the report and the tests all use this package:

* :class:`BagWriter` creates ``<bag>/<bag>_0.mcap`` and ``<bag>/metadata.yaml`` exactly as
  ``ros2 bag record -s mcap`` lays them out;
* :class:`BagReader` reads a bag directory or a single ``.mcap``, complete or truncated (after a
  SIGKILL it recovers every complete chunk and says how much in :attr:`BagReader.recovered`);
* :mod:`~wmr_sim.bag.schemas` builds ``ros2msg`` schemas and type hashes from the installed
  interface files; :mod:`~wmr_sim.bag.qos` the ``offered_qos_profiles`` and rosbag2's QoS
  adaptation rules;
* :meth:`BagReader.decode` decodes payloads from the schema stored in the bag with
  mcap-ros2-support's decoder factory (no installed types, no rclpy needed).
"""

from .errors import BagError, BagFormatError, BagNotFoundError, UnknownTypeError
from .metadata import BagMetadata, FileInformation, TopicInformation, TopicMetadata
from .qos import (
    QosProfile,
    adapt_offer_to_recorded_offers,
    adapt_request_to_offers,
    parse_qos_profiles,
    serialize_qos_profiles,
)
from .reader import BagMessage, BagReader, Recovery, TopicSummary, open_bag
from .schemas import message_definition, message_definition_text, normalize_type_name, type_hash
from .writer import DEFAULT_CHUNK_SIZE, BagWriter

__all__ = [
    'BagError',
    'BagFormatError',
    'BagMessage',
    'BagMetadata',
    'BagNotFoundError',
    'BagReader',
    'BagWriter',
    'DEFAULT_CHUNK_SIZE',
    'FileInformation',
    'QosProfile',
    'Recovery',
    'TopicInformation',
    'TopicMetadata',
    'TopicSummary',
    'UnknownTypeError',
    'adapt_offer_to_recorded_offers',
    'adapt_request_to_offers',
    'message_definition',
    'message_definition_text',
    'normalize_type_name',
    'open_bag',
    'parse_qos_profiles',
    'serialize_qos_profiles',
    'type_hash',
]
