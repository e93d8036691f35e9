"""wmr_sim.bag.reader: complete bags, truncated bags (recorder killed) and bad input.

Independent truth for recovery: the chunk index of the complete file, read with the mcap
library: cutting the file anywhere must recover exactly the messages of the chunks that end
before the cut.
"""

from __future__ import annotations

import shutil

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap.writer import Writer
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from wmr_sim.bag import BagError, BagFormatError, BagNotFoundError, BagReader, BagWriter


def odometry(i: int) -> bytes:
    message = Odometry()
    message.header.stamp.sec = i
    message.pose.pose.position.x = 0.1 * i
    return serialize_message(message)


@pytest.fixture
def bag(tmp_path):
    writer = BagWriter(tmp_path / 'bag', chunk_size=2048)
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
    writer.add_topic('/chatter', 'std_msgs/msg/String')
    for i in range(60):
        writer.write('/odom', odometry(i), log_time=10_000 + 100 * i)
        if i % 10 == 5:
            # written late, with an earlier log time: readers must sort by log time
            writer.write('/chatter', serialize_message(String(data=f'm{i}')),
                         log_time=10_000 + 100 * i - 250)
    writer.close()
    return tmp_path / 'bag'


def chunk_layout(path) -> list[tuple[int, int, int]]:
    """(start offset, end offset, messages) of each chunk, from the mcap library's summary."""
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
        result = []
        for index in summary.chunk_indexes:
            stream.seek(index.chunk_start_offset + 1 + 8)
            records = breakup_chunk(Chunk.read(ReadDataStream(stream)))
            count = sum(isinstance(r, Message) for r in records)
            result.append((index.chunk_start_offset,
                           index.chunk_start_offset + index.chunk_length, count))
    return result


@pytest.mark.unit
def test_directory_and_single_file_give_the_same_messages_in_log_time_order(bag):
    from_directory = list(BagReader(bag).messages())
    from_file = list(BagReader(bag / 'bag_0.mcap').messages())
    assert from_directory == from_file
    assert len(from_directory) == 66
    times = [m.log_time for m in from_directory]
    assert times == sorted(times)
    assert [m.data for m in from_directory if m.topic == '/odom'] == \
        [odometry(i) for i in range(60)]


@pytest.mark.unit
def test_topics_counts_and_times(bag):
    reader = BagReader(bag)
    assert {n: t.message_count for n, t in reader.topics.items()} == {'/odom': 60,
                                                                      '/chatter': 6}
    assert reader.topics['/odom'].type == 'nav_msgs/msg/Odometry'
    assert reader.start_time == 10_000 and reader.end_time == 10_000 + 5_900
    assert reader.recovered == [] and reader.profile == 'ros2'
    assert reader.metadata_file.message_count == 66


@pytest.mark.unit
def test_topic_and_start_time_filters(bag):
    reader = BagReader(bag)
    chatter = list(reader.messages(['/chatter']))
    assert [reader.decode(m).data for m in chatter] == [f'm{i}' for i in range(5, 60, 10)]
    late = list(reader.messages(['/odom'], start_time=10_000 + 5_000))
    assert [m.log_time for m in late] == [10_000 + 100 * i for i in range(50, 60)]


@pytest.mark.unit
def test_truncated_file_recovers_exactly_the_complete_chunks(bag, tmp_path):
    original = bag / 'bag_0.mcap'
    chunks = chunk_layout(original)
    assert len(chunks) >= 8
    copy = tmp_path / 'cut' / 'cut_0.mcap'
    copy.parent.mkdir()
    for _start, end, _count in chunks[:-1]:
        for cut in (end - 1, end, end + 1):
            shutil.copy(original, copy)
            with open(copy, 'r+b') as stream:
                stream.truncate(cut)
            expected = sum(count for _s, chunk_end, count in chunks if chunk_end <= cut)
            reader = BagReader(copy.parent)  # a bag directory without metadata.yaml
            (recovery,) = reader.recovered
            assert recovery.messages == expected == reader.message_count
            assert recovery.complete_chunks == sum(1 for _s, e, _c in chunks if e <= cut)
            assert recovery.file_size == cut
            assert len(list(reader.messages())) == expected
            assert 'was not closed cleanly' in recovery.describe()
            assert f'recovered {expected} messages' in recovery.describe()


@pytest.mark.unit
def test_cut_inside_a_chunk_says_where_and_what(bag, tmp_path):
    original = bag / 'bag_0.mcap'
    start, end, _count = chunk_layout(original)[3]
    copy = tmp_path / 'cut.mcap'
    shutil.copy(original, copy)
    with open(copy, 'r+b') as stream:
        stream.truncate(start + 100)
    (recovery,) = BagReader(copy).recovered
    assert recovery.recovered_bytes == start and recovery.lost_bytes == 100
    assert recovery.complete_chunks == 3
    assert f'ends 100 bytes into an incomplete CHUNK record of {end - start} bytes ' \
           f'at byte {start}' in recovery.reason


@pytest.mark.unit
def test_a_corrupt_chunk_stops_recovery_there(bag, tmp_path):
    original = bag / 'bag_0.mcap'
    chunks = chunk_layout(original)
    copy = tmp_path / 'corrupt.mcap'
    data = bytearray(original.read_bytes()[:chunks[6][0]])  # no footer
    data[chunks[4][0] + 80] ^= 0xFF  # inside the compressed data of the fifth chunk
    copy.write_bytes(bytes(data))
    (recovery,) = BagReader(copy).recovered
    assert recovery.messages == sum(count for _s, _e, count in chunks[:4])
    assert recovery.complete_chunks == 4
    assert f'corrupt CHUNK record at byte {chunks[4][0]}' in recovery.reason


@pytest.mark.unit
def test_a_closed_file_is_read_through_its_index_and_a_corrupt_chunk_is_an_error(bag):
    # a closed file is not scanned: opening it reads the summary only, so it opens although a
    # chunk is corrupt; reading that chunk (its CRC is checked) raises, naming the file
    original = bag / 'bag_0.mcap'
    chunks = chunk_layout(original)
    with open(original, 'rb') as stream:
        after = make_reader(stream).get_summary().chunk_indexes[4].message_end_time + 1
    data = bytearray(original.read_bytes())
    data[chunks[4][0] + 80] ^= 0xFF
    original.write_bytes(bytes(data))
    reader = BagReader(bag)
    assert reader.recovered == [] and reader.message_count == 66
    late = list(reader.messages(start_time=after))  # the index skips the corrupt chunk
    assert late and all(m.log_time >= after for m in late)
    with pytest.raises(BagFormatError, match=r'bag_0.mcap: corrupt data while reading messages'):
        list(reader.messages())


@pytest.mark.unit
def test_missing_and_non_bag_inputs_raise_clear_errors(tmp_path):
    with pytest.raises(BagNotFoundError, match='no such bag directory or .mcap file'):
        BagReader(tmp_path / 'nothing')
    (tmp_path / 'empty.mcap').write_bytes(b'')
    with pytest.raises(BagFormatError, match=r'empty.mcap: not an MCAP file .*empty file'):
        BagReader(tmp_path / 'empty.mcap')
    (tmp_path / 'text.mcap').write_text('hello, this is not a bag')
    with pytest.raises(BagFormatError, match='text.mcap: not an MCAP file'):
        BagReader(tmp_path / 'text.mcap')
    (tmp_path / 'dir').mkdir()
    with pytest.raises(BagFormatError, match='not a bag directory'):
        BagReader(tmp_path / 'dir')


@pytest.mark.unit
def test_bad_metadata_yaml_is_named(bag):
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9')
    with pytest.raises(BagFormatError, match='metadata.yaml: not valid YAML'):
        BagReader(bag)


@pytest.mark.unit
def test_metadata_listing_a_missing_file(bag):
    (bag / 'bag_0.mcap').rename(bag / 'elsewhere.mcap')
    with pytest.raises(BagNotFoundError, match='bag_0.mcap: listed in metadata.yaml but missing'):
        BagReader(bag)


@pytest.mark.unit
def test_a_non_ros2_mcap_is_rejected(tmp_path):
    path = tmp_path / 'json.mcap'
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema('thing', 'jsonschema', b'{}')
        channel = writer.register_channel('/thing', 'json', schema)
        writer.add_message(channel, log_time=1, data=b'{}', publish_time=1)
        writer.finish()
    with pytest.raises(BagFormatError, match="message encoding 'json', not cdr"):
        BagReader(path)


@pytest.mark.unit
def test_decoding_a_payload_that_does_not_match_its_schema(tmp_path):
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
    writer.write('/odom', serialize_message(String(data='not odometry')), log_time=5)
    writer.close()
    reader = BagReader(tmp_path / 'bag')
    (message,) = reader.messages()
    with pytest.raises(BagFormatError, match='message on /odom at log time 5 ns'):
        reader.decode(message)
    with pytest.raises(BagError, match="no topic '/nope'"):
        reader.decoder('/nope')


@pytest.mark.slow
def test_module_demo_describes_a_bag_and_rejects_bad_input(bag, tmp_path):
    import subprocess
    import sys

    run = [sys.executable, '-m', 'wmr_sim.bag.reader']
    completed = subprocess.run(run + [str(bag)], capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
    assert '/odom [nav_msgs/msg/Odometry] 60 messages' in completed.stdout
    completed = subprocess.run(run + [str(tmp_path / 'none')], capture_output=True, text=True,
                               timeout=60)
    assert completed.returncode == 1 and 'no such bag directory' in completed.stderr
    assert 'Traceback' not in completed.stderr
