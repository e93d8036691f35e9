"""wmr_sim.report and scripts/report.py: summary.json of a mission, checked by hand.

The synthetic mission is built so every number has a closed form: the robot drives
(1, 1.1) -> (7.9, 1.1) -> (7.9, 8) while the plan is (1, 1) -> (8, 1) -> (8, 8), beside a
2 m x 2 m obstacle at x, y in [4, 6].
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO_ROOT
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from wmr_common.geometry import yaw_from_quaternion
from wmr_msgs.msg import ControllerState
from wmr_sim.bag import BagError, BagWriter
from wmr_sim.mission_data import OccupancyMap
from wmr_sim.report import (
    clearances,
    error_statistics,
    point_polyline_distances,
    polyline_length,
    read_mission,
    summarize,
    write_report,
)

from support.bags import (
    ARRIVE,
    DEPART,
    EPOCH,
    LATCHED,
    grid,
    write_synthetic_mission,
)


@pytest.fixture(scope='module')
def mission(tmp_path_factory):
    return write_synthetic_mission(tmp_path_factory.mktemp('mission') / 'bag')


# --- geometry, against closed forms -------------------------------------------------------------

@pytest.mark.unit
def test_polyline_length():
    assert polyline_length(np.array([[0, 0], [3, 4], [3, 10]])) == pytest.approx(11.0)
    assert polyline_length(np.array([[1, 1]])) == 0.0


@pytest.mark.unit
def test_point_polyline_distances():
    polyline = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]])
    points = np.array([[2.0, 1.0], [-3.0, -4.0], [5.0, 2.0], [4.0, 0.0], [3.0, 3.0]])
    assert point_polyline_distances(points, polyline) == pytest.approx([1, 5, 1, 0, 1])
    assert point_polyline_distances(points[:1], polyline[:1]) == pytest.approx([math.sqrt(5)])


@pytest.mark.unit
def test_clearance_to_square_cells():
    data = np.zeros((4, 4), dtype=int)
    data[1, 2] = 100  # row 1, column 2: x in [0, 0.5], y in [2.5, 3] with origin (-1, 2)
    occupancy = OccupancyMap(data, 0.5, -1.0, 2.0)
    points = np.array([[1.0, 2.75], [0.25, 2.75], [1.0, 3.5], [0.25, 2.0]])
    assert clearances(points, occupancy) == pytest.approx([0.5, 0.0, math.hypot(0.5, 0.5),
                                                           0.5])
    assert clearances(points, OccupancyMap(np.zeros((2, 2)), 0.5, 0, 0)) is None


@pytest.mark.unit
def test_clearance_with_a_rotated_map_origin():
    data = np.zeros((2, 2), dtype=int)
    data[0, 1] = 100  # grid x in [1, 2], y in [0, 1]; the grid is turned +90 degrees at (0, 0)
    occupancy = OccupancyMap(data, 1.0, 0.0, 0.0, math.pi / 2)
    # map point (-0.5, 1.5) is grid point (1.5, 0.5): inside; map (0, 4) is grid (4, 0): 2 m
    assert clearances(np.array([[-0.5, 1.5], [0.0, 4.0]]), occupancy) == pytest.approx([0, 2])


@pytest.mark.unit
def test_yaw_and_statistics():
    for yaw in (-3.0, -1.0, 0.0, 0.5, 3.1):
        assert yaw_from_quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == \
            pytest.approx(yaw)
    assert error_statistics(np.array([3.0, -4.0])) == pytest.approx(
        {'mean': 3.5, 'max': 4.0, 'rms': math.sqrt(12.5), 'final': 4.0})
    assert error_statistics(np.array([])) is None


# --- the summary of the synthetic mission -------------------------------------------------------

def check_mission_summary(summary: dict) -> None:
    assert summary['reach_time'] == pytest.approx(ARRIVE - DEPART, abs=1e-9)
    assert summary['goal_reached'] is True
    assert summary['distance_travelled'] == pytest.approx(13.8, abs=1e-9)
    assert summary['plan_length'] == pytest.approx(14.0)
    assert summary['min_clearance'] == pytest.approx(7.9 - 6.0)
    assert summary['tracking_error'] == pytest.approx({'mean': 0.1, 'max': 0.1, 'rms': 0.1})
    assert summary['goal'] == {'x': 8.0, 'y': 8.0}
    assert summary['final_pose']['x'] == pytest.approx(7.9)
    assert summary['final_pose']['yaw'] == pytest.approx(math.pi / 2)
    assert summary['final_distance_to_goal'] == pytest.approx(0.1)
    assert summary['law'] == 'f3mpi'
    assert summary['duration'] == pytest.approx(16.0)
    assert summary['heading_error']['max'] == pytest.approx(0.2, abs=1e-3)
    assert summary['recovered'] is None


@pytest.mark.unit
def test_summary_of_a_mission_matches_the_closed_forms(mission):
    summary = summarize(read_mission(mission))
    check_mission_summary(summary)
    assert summary['message_counts']['/odom'] == 1601


@pytest.mark.unit
def test_a_namespaced_robot_is_read_from_its_namespace(tmp_path):
    bag = write_synthetic_mission(tmp_path / 'bag', namespace='/r2')
    summary = summarize(read_mission(bag, namespace='/r2'))
    check_mission_summary(summary)
    assert summary['message_counts']['/r2/odom'] == 1601
    assert summarize(read_mission(bag))['distance_travelled'] in (None, 0.0)  # not the root's


@pytest.mark.unit
def test_unstamped_messages_use_the_recorded_clock(tmp_path):
    # stamps 0 and a log clock running at half the sim rate: times come from /clock
    bag = write_synthetic_mission(tmp_path / 'bag', stamped=False, time_scale=2.0)
    check_mission_summary(summarize(read_mission(bag)))


@pytest.mark.unit
def test_tracking_error_is_measured_against_the_driven_waypoints(mission):
    data = read_mission(mission)
    data.plan = np.array([[1.0, 0.0], [9.0, 0.0]])  # e.g. a reference plan published later
    summary = summarize(data)
    assert summary['tracking_error']['max'] == pytest.approx(0.1)  # still the /waypoints
    assert summary['plan_length'] == pytest.approx(8.0)
    assert summary['waypoints_length'] == pytest.approx(14.0)
    data.waypoints = None
    assert summarize(data)['tracking_error']['mean'] > 1.0  # now against the plan


@pytest.mark.unit
def test_write_report_writes_summary_json_and_five_plots(mission, tmp_path):
    summary = write_report(mission, tmp_path / 'report')
    written = json.loads((tmp_path / 'report' / 'summary.json').read_text())
    assert written == json.loads(json.dumps(summary))
    check_mission_summary(written)
    assert written['plots'] == ['trajectory.png', 'heading.png', 'wheel_speeds.png',
                                'errors.png', 'pheromone.png']
    for name in written['plots']:
        data = (tmp_path / 'report' / name).read_bytes()
        assert data.startswith(b'\x89PNG\r\n\x1a\n') and len(data) > 10_000


@pytest.mark.unit
def test_a_bag_without_pheromone_gives_four_plots(tmp_path):
    bag = write_synthetic_mission(tmp_path / 'bag', pheromone=False)
    assert write_report(bag, tmp_path / 'report')['plots'] == [
        'trajectory.png', 'heading.png', 'wheel_speeds.png', 'errors.png']


@pytest.mark.unit
def test_report_of_a_truncated_bag_says_what_was_recovered(mission, tmp_path):
    (source,) = mission.glob('*.mcap')
    truncated = tmp_path / 'killed' / 'killed_0.mcap'
    truncated.parent.mkdir()
    shutil.copy(source, truncated)
    with open(truncated, 'r+b') as stream:
        stream.truncate(source.stat().st_size // 2)
    summary = write_report(truncated.parent, tmp_path / 'report')
    (recovery,) = summary['recovered']
    assert 0 < recovery['messages'] == sum(summary['message_counts'].values())
    assert 'was not closed cleanly' in recovery['description']


@pytest.mark.unit
def test_wrong_types_on_mission_topics_are_reported_not_fatal(tmp_path):
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/odom', 'std_msgs/msg/String')
    writer.close()
    summary = write_report(tmp_path / 'bag', tmp_path / 'report')
    assert summary['warnings'] == ['/odom has type std_msgs/msg/String, expected '
                                   'nav_msgs/msg/Odometry; ignored']
    assert summary['distance_travelled'] is None and len(summary['plots']) == 4


@pytest.mark.unit
def test_bad_input_raises_bag_errors(tmp_path):
    with pytest.raises(BagError, match='no such bag directory'):
        write_report(tmp_path / 'missing', tmp_path / 'report')


# --- the command line ---------------------------------------------------------------------------

def run_script(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO_ROOT / 'scripts' / 'report.py'), *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_script_writes_the_report(mission, tmp_path):
    completed = run_script(str(mission), '--out', str(tmp_path / 'out'))
    assert completed.returncode == 0, completed.stderr
    assert 'wrote summary.json and 5 plots' in completed.stdout
    check_mission_summary(json.loads((tmp_path / 'out' / 'summary.json').read_text()))


@pytest.mark.slow
def test_script_default_output_is_next_to_the_bag(tmp_path):
    bag = write_synthetic_mission(tmp_path / 'run' / 'bag', pheromone=False)
    completed = run_script(str(bag))
    assert completed.returncode == 0, completed.stderr
    assert (tmp_path / 'run' / 'report' / 'summary.json').exists()


def corrupt_closed_bag(directory):
    """A closed mission bag with a flipped byte in the middle of its middle chunk.

    The byte is found through the summary's chunk index, not at a fixed fraction of the file:
    the file's layout shifts with the metadata (e.g. ``ros_distro``), and a byte in a message
    index (which the reader does not need) is harmless, not corruption.
    """
    bag = write_synthetic_mission(directory / 'bag', pheromone=False)
    (storage,) = bag.glob('*.mcap')
    with open(storage, 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    middle = chunks[len(chunks) // 2]
    data = bytearray(storage.read_bytes())
    data[middle.chunk_start_offset + middle.chunk_length // 2] ^= 0xFF
    storage.write_bytes(bytes(data))
    return bag


@pytest.mark.slow
@pytest.mark.parametrize('make_input, message', [
    (lambda d: d / 'missing', 'no such bag directory or .mcap file'),
    (lambda d: (d / 'x.mcap').write_bytes(b'\x89MCAP0\r\nbroken') and d / 'x.mcap',
     'was not closed cleanly'),
    (corrupt_closed_bag, 'bag_0.mcap: corrupt data while reading messages'),
    (lambda d: (d / 'y.mcap').write_text('text') and d / 'y.mcap', 'not an MCAP file'),
])
def test_script_bad_input_is_one_clear_line(tmp_path, make_input, message):
    completed = run_script(str(make_input(tmp_path)), '--out', str(tmp_path / 'out'))
    assert message in completed.stderr
    assert 'Traceback' not in completed.stderr
    if 'closed cleanly' not in message:
        assert completed.returncode == 2


@pytest.mark.unit
def test_malformed_messages_are_skipped_with_a_warning(tmp_path):
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
    writer.add_topic('/map', 'nav_msgs/msg/OccupancyGrid', offered_qos_profiles=LATCHED)
    writer.add_topic('/controller/state', 'wmr_msgs/msg/ControllerState')
    flat = grid(np.full((4, 4), 100))
    flat.info.resolution = 0.0  # no cell size: no clearance can be computed
    writer.write('/map', serialize_message(flat), EPOCH)
    for k, x in enumerate([0.0, 1.0, float('nan'), 3.0]):
        odometry = Odometry()
        odometry.header.stamp.sec = k + 1
        odometry.pose.pose.position.x = x
        odometry.pose.pose.orientation.w = 1.0
        writer.write('/odom', serialize_message(odometry), EPOCH + k)
        state = ControllerState(distance_error=float('nan') if k == 1 else 0.5)
        state.header.stamp.sec = k + 1
        writer.write('/controller/state', serialize_message(state), EPOCH + k)
    writer.close()
    summary = write_report(tmp_path / 'bag', tmp_path / 'report')
    assert summary['distance_travelled'] == pytest.approx(3.0)  # 0 -> 1 -> 3 m
    assert summary['min_clearance'] is None
    assert summary['warnings'] == [
        '/odom: 1 messages with a non-finite pose ignored',
        '/map: resolution 0.0 is not a positive cell size [m]; ignored']
    written = json.loads((tmp_path / 'report' / 'summary.json').read_text())
    assert written['distance_error']['mean'] is None  # NaN in, null out: valid JSON
    assert written['distance_error']['final'] == 0.5
