"""Every command in README.md is run by a test or by CI, and the mission's options are real.

Most README sections are exercised by the tests of their packages, which read their commands
from the README text; this module keeps the list complete (a new command without a test
fails here) and runs the commands no other test runs.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys

import pytest
from conftest import REPO_ROOT

from support.readme import readme_commands

README = (REPO_ROOT / 'README.md').read_text()

# README command -> the test (file::function) or CI step that runs it
COVERED = {
    'make run': 'test_make_run.py::test_make_run_completes_the_default_mission',
    'make test': 'CI: .ci/run',
    'source install/setup.bash': 'every test: make test runs pytest in that environment',
    'install/wmr_planner/lib/wmr_planner/planner --ros-args -p use_sim_time:=false':
        'test_readme_commands.py::test_planner_by_hand_serves_plan_path',
    # no ros2 CLI here: the layout `ros2 run` resolves is checked instead
    'ros2 run wmr_planner planner': 'test_workspace.py::test_ros2_run_layout',
    'install/wmr_sim/lib/wmr_sim/motor --ros-args --params-file install/wmr_sim/share/wmr_sim/'
    'config/thesis_robot.yaml -r __node:=motor_left -p side:=left -p use_sim_time:=true':
        'test_sim_graph.py::test_readme_commands_start_the_simulated_robot',
    'install/wmr_sim/lib/wmr_sim/motor --ros-args --params-file install/wmr_sim/share/wmr_sim/'
    'config/thesis_robot.yaml -r __node:=motor_right -p side:=right -p use_sim_time:=true':
        'test_sim_graph.py::test_readme_commands_start_the_simulated_robot',
    'install/wmr_sim/lib/wmr_sim/robot --ros-args --params-file install/wmr_sim/share/wmr_sim/'
    'config/thesis_robot.yaml -p real_time_factor:=2.0':
        'test_sim_graph.py::test_readme_commands_start_the_simulated_robot',
    'install/wmr_control/lib/wmr_control/controller --ros-args -p use_sim_time:=true '
    '-p law:=f5mpid':
        'test_readme_control.py::test_controller_command_starts_the_node_with_that_law',
    'python scripts/reproduce_thesis.py controllers --json controller_runs.json '
    '--plots controller_plots':
        'test_readme_control.py::test_reproduction_command_and_table_match_the_code',
    'python scripts/mission.py --map data/maps/warehouse.yaml --start -12 20 --goal 12 -20':
        'test_mission_warehouse.py::test_warehouse_mission_as_written',
    'python scripts/mission.py --dynamic data/scenarios/blocker.yaml':
        'test_dynamic_missions.py::'
        'test_shipped_scenarios_on_the_thesis_map_as_the_readme_runs_them',
    'python scripts/reproduce_thesis.py planner --json planner_runs.json --plots planner_plots':
        'test_readme_commands.py::test_planner_reproduction_command_as_written',
    "install/wmr_sim/lib/wmr_sim/record --ros-args -p output:=runs/demo/bag "
    "-p exclude:='^/(rosout|parameter_events)$'":
        'test_record_readme.py::test_record_replay_and_report_commands_run_as_written',
    'install/wmr_sim/lib/wmr_sim/replay --ros-args -p bag:=runs/demo/bag -p rate:=2.0':
        'test_record_readme.py::test_record_replay_and_report_commands_run_as_written',
    'python scripts/report.py runs/demo/bag --out runs/demo/report':
        'test_record_readme.py::test_record_replay_and_report_commands_run_as_written',
    # no rosdep here: every key it would resolve is checked against ros/rosdistro instead
    'rosdep install --from-paths src --ignore-src -y':
        'test_rosdep_keys.py::test_every_declared_key_is_in_the_verified_record',
    'python scripts/check_rosdep_keys.py rosdistro':
        'test_rosdep_keys.py::test_readme_check_command_as_written',
    # tuning and robustness (README "Tuning and robustness"; test_tune_readme.py,
    # test_dask_cluster.py)
    'python scripts/tune.py --laws f3mpi,pid --trials 10 --population 5 --seed 1 '
    '--json tuned.json': 'test_tune_readme.py::test_small_commands_run_as_written',
    'python scripts/sweep.py --laws f3mpi,pid --samples 3 --seed 1 --tuned tuned.json '
    '--json sweep.json': 'test_tune_readme.py::test_small_commands_run_as_written',
    'dask scheduler --host 127.0.0.1 --port 8786':
        'test_dask_cluster.py::test_sweep_on_the_cluster_is_identical_to_the_local_run',
    'dask worker tcp://127.0.0.1:8786 --nthreads 1':
        'test_dask_cluster.py::test_sweep_on_the_cluster_is_identical_to_the_local_run',
    'python scripts/sweep.py --laws f3mpi,pid --samples 3 --seed 1 '
    '--scheduler tcp://127.0.0.1:8786 --json sweep.json':
        'test_dask_cluster.py::test_sweep_on_the_cluster_is_identical_to_the_local_run',
    # the full budget takes most of an hour: its committed output is checked instead
    'python scripts/tune.py --laws all --trials 300 --population 10 --seed 0 '
    '--json data/tuning/tuned.json':
        'test_tune_readme.py::test_committed_tuning_is_what_the_full_command_asks',
    'python scripts/sweep.py --laws all --samples 50 --seed 0 --tuned data/tuning/tuned.json '
    '--json data/tuning/sweep.json':
        'test_tune_readme.py::test_committed_sweep_is_what_the_full_command_asks',
    'python scripts/plot_tuning.py --tuned data/tuning/tuned.json '
    '--sweep data/tuning/sweep.json --out docs/images':
        'test_tune_readme.py::test_plot_command_writes_both_figures',
    'python scripts/tune.py --fit-thesis --trials 2400 --population 16 --seed 0 '
    '--json data/tuning/thesis_fit.json':
        'test_tune_readme.py::test_thesis_fit_file_is_what_its_command_asks',
    # no ros2 CLI here: the same goal, read from this line, is sent through rclpy
    'ros2 action send_goal --feedback /navigate_to_pose wmr_msgs/action/NavigateToPose '
    '"{pose: {header: {frame_id: map}, pose: {position: {x: 20.0, y: 20.0}, orientation: '
    '{w: 1.0}}}, law: f5mpi, planner_id: aco}"':
        'test_readme_commands.py::test_send_goal_command_as_rclpy_sends_it',
}


@pytest.mark.unit
def test_every_readme_command_is_run_somewhere() -> None:
    commands = readme_commands()
    assert set(commands) == set(COVERED), (
        f'not covered: {sorted(set(commands) - set(COVERED))}; '
        f'no longer in the README: {sorted(set(COVERED) - set(commands))}')
    for where in set(COVERED.values()):
        if '::' not in where:
            continue
        file, function = where.split('::')
        assert re.search(rf'^def {function}\(', (REPO_ROOT / 'test' / file).read_text(),
                         flags=re.MULTILINE), f'{where} does not exist'
    ci = (REPO_ROOT / '.ci' / 'run').read_text()
    assert re.search(r'^make test\b', ci, flags=re.MULTILINE)


@pytest.mark.unit
def test_readme_benchmark_commands_are_what_make_bench_runs() -> None:
    """`python bench/<x>_bench.py` in the README: make bench (run by CI) runs each of them."""
    named = set(re.findall(r'`python (bench/\w+_bench\.py)`', README))
    present = {f'bench/{path.name}' for path in (REPO_ROOT / 'bench').glob('*_bench.py')}
    assert named == present
    makefile = (REPO_ROOT / 'Makefile').read_text()
    assert 'for b in bench/*_bench.py' in makefile
    assert re.search(r'^make bench\b', (REPO_ROOT / '.ci' / 'run').read_text(),
                     flags=re.MULTILINE)


@pytest.mark.graph
def test_planner_by_hand_serves_plan_path(graph, ros_probe) -> None:
    from wmr_msgs.srv import PlanPath

    command = next(c for c in readme_commands() if c.startswith('install/wmr_planner/'))
    graph.start_command(shlex.split(command), label='readme-planner', cwd=REPO_ROOT)
    client = ros_probe.node.create_client(PlanPath, 'plan_path')
    request = PlanPath.Request(use_start=True)
    request.start.pose.position.x = request.start.pose.position.y = 1.0
    request.goal.pose.position.x = request.goal.pose.position.y = 20.0
    response = ros_probe.call(client, request, timeout=120.0)
    assert response.error_code == PlanPath.Response.NONE, response.error_msg
    assert response.raw_length >= response.length >= 19 * 2 ** 0.5


@pytest.mark.slow
def test_planner_reproduction_command_as_written(tmp_path) -> None:
    command = next(c for c in readme_commands() if 'reproduce_thesis.py planner' in c)
    args = shlex.split(command)
    assert args[0] == 'python'
    done = subprocess.run([sys.executable, str(REPO_ROOT / args[1]), *args[2:]], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / 'planner_runs.json').stat().st_size > 1000
    assert len(list((tmp_path / 'planner_plots').glob('*.png'))) >= 10


def _mission_options_table() -> list[str]:
    section = README[README.index('## The mission (`make run`)'):]
    section = section[:section.index('\n## ', 1)]
    return re.findall(r'`(--[a-z-]+)', section)


@pytest.fixture(scope='module')
def mission_help() -> str:
    return subprocess.run([sys.executable, str(REPO_ROOT / 'scripts' / 'mission.py'), '--help'],
                          capture_output=True, text=True, timeout=60, check=True).stdout


@pytest.mark.slow
@pytest.mark.parametrize('option', sorted(set(_mission_options_table())))
def test_mission_options_in_the_readme_exist(option: str, mission_help: str) -> None:
    assert re.search(rf'(^|\s){re.escape(option)}\b', mission_help), option


@pytest.mark.graph
def test_send_goal_command_as_rclpy_sends_it(graph, ros_probe) -> None:
    """`ros2 action send_goal --feedback /navigate_to_pose ... "{...}"` (no ros2 CLI here):
    the same goal, read from the README's YAML as the CLI reads it, sent through rclpy's
    ActionClient to the graph the mission starts. Truth: the robot's own odometry."""
    import math

    import yaml
    from nav_msgs.msg import Odometry
    from rclpy.action import ActionClient

    from wmr_msgs.action import NavigateToPose

    from support.messages import fill_message
    from support.robots import TIMEOUT, SimRobot

    command = next(c for c in readme_commands() if c.startswith('ros2 action send_goal'))
    words = [word for word in shlex.split(command)[3:] if not word.startswith('-')]
    action, kind, text = words
    assert kind == 'wmr_msgs/action/NavigateToPose'
    goal = fill_message(NavigateToPose.Goal(), yaml.safe_load(text))
    target = (goal.pose.pose.position.x, goal.pose.pose.position.y)

    odom: list[Odometry] = []
    ros_probe.node.create_subscription(Odometry, '/odom', odom.append, 100)
    client = ActionClient(ros_probe.node, NavigateToPose, action)
    robot = SimRobot.start(graph, pose=(1.0, 1.0, math.atan2(target[1] - 1.0, target[0] - 1.0)),
                           planner={'obstacles': 5, 'scenario_seed': 1},
                           navigator={'planner_seed': 1})
    robot.wait_until_matched(ros_probe, minimum={'odom': 3, 'controller/state': 1})
    assert client.wait_for_server(timeout_sec=TIMEOUT)
    robot.unpause(ros_probe)
    ros_probe.wait_for(lambda: len(odom) > 5, TIMEOUT, 'odometry')
    feedback = []
    sent = client.send_goal_async(goal, feedback_callback=feedback.append)
    ros_probe.wait_for(sent.done, TIMEOUT, 'the goal answered')
    assert sent.result().accepted
    ended = sent.result().get_result_async()
    ros_probe.wait_for(ended.done, TIMEOUT, 'the goal ending')
    answer = ended.result()
    assert (answer.status, answer.result.error_code) == (4, NavigateToPose.Result.NONE), \
        answer.result.error_msg  # action_msgs/GoalStatus SUCCEEDED
    assert feedback  # what --feedback prints
    position = odom[-1].pose.pose.position
    assert math.dist((position.x, position.y), target) <= 0.15
