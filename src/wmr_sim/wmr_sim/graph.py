"""Start wmr nodes as separate OS processes and stop them cleanly.

The stand-in for `ros2 launch` (not installable here) used by the mission
runner, the benchmarks and the graph tests. It imports no rclpy: executables
are found the way `ros2 run` finds them (``<prefix of pkg>/lib/<pkg>/<exe>``,
the prefix from the ament index) and each runs in its own session, so stopping
a node also stops anything it started.

Stopping follows ROS 2 conventions: SIGINT first (rclpy's orderly shutdown),
then SIGTERM, then SIGKILL. Every child also receives SIGTERM from the kernel
if the process that started it dies (``PR_SET_PDEATHSIG``), so a crashed
runner leaves no orphan nodes behind.

``lease_domain`` hands the tests and benchmarks a ROS_DOMAIN_ID of their own (a flock'ed file
per domain), so graphs started at the same time on one machine never see each other.

A graph can run in a namespace (``NodeGraph(..., namespace='/r1')``): every node it starts gets
``-r __ns:=/r1``, so its relative topics and services (``odom``, ``plan_path``, ...) become
``/r1/odom``, ``/r1/plan_path``. The sim clock is the exception: rclpy's time source reads the
absolute ``/clock``, and two simulators in one domain would both publish it, so a namespaced
graph also remaps ``/clock`` to ``<namespace>/clock`` in every node (``clock_topic``; pass
``'/clock'`` to share the domain's clock instead).
"""

from __future__ import annotations

import ctypes
import fcntl
import os
import re
import signal
import subprocess
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

__all__ = [
    'DOMAIN_LOCK_DIRECTORY',
    'LEASED_DOMAINS',
    'NodeProcess',
    'NodeGraph',
    'executable_path',
    'graph_environment',
    'lease_domain',
    'namespaced',
    'ros_arguments',
    'validate_namespace',
]

_PR_SET_PDEATHSIG = 1

DOMAIN_LOCK_DIRECTORY = Path('/tmp/wmr-ros-domains')  # one flock'ed {domain}.lock per lease
LEASED_DOMAINS = range(1, 231)  # the ROS_DOMAIN_IDs the tests and benchmarks lease


def executable_path(package: str, executable: str) -> Path:
    """Return ``<prefix>/lib/<package>/<executable>``, exactly what ``ros2 run`` runs.

    Raises:
        LookupError: the package is not in the ament index or has no such executable.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError as error:
        raise LookupError(
            f"package '{package}' is not in the ament index "
            f'(AMENT_PREFIX_PATH={os.environ.get("AMENT_PREFIX_PATH", "")!r}); '
            'source install/setup.bash first') from error
    path = Path(prefix) / 'lib' / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise LookupError(f"package '{package}' has no executable '{executable}' ({path})")
    return path


def graph_environment(domain_id: int | None = None,
                      base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for nodes of one isolated graph: its own ROS_DOMAIN_ID, localhost discovery."""
    env = dict(os.environ if base is None else base)
    if domain_id is not None:
        if not 0 <= domain_id <= 232:
            raise ValueError(f'ROS_DOMAIN_ID must be in 0..232, got {domain_id}')
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def lease_domain(order: Iterable[int] = LEASED_DOMAINS) -> tuple[int, IO[str]]:
    """The first domain of ``order`` that no process on this machine holds, and its lock file.

    The lease is an exclusive flock on ``DOMAIN_LOCK_DIRECTORY/{domain}.lock``, held until the
    returned file is closed or the process exits, so concurrent test runs and benchmarks never
    share a ROS_DOMAIN_ID. Raises RuntimeError when every domain of ``order`` is held.
    """
    DOMAIN_LOCK_DIRECTORY.mkdir(parents=True, exist_ok=True)
    for domain in order:
        handle = open(DOMAIN_LOCK_DIRECTORY / f'{domain}.lock', 'w')  # noqa: SIM115 - the lease
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, handle
        except BlockingIOError:
            handle.close()
    raise RuntimeError(f'no free ROS_DOMAIN_ID: every lock in {DOMAIN_LOCK_DIRECTORY} is held')


_NAME_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def validate_namespace(namespace: str) -> str:
    """``namespace`` if it is a ROS namespace (absolute, tokens of letters, digits and _, not
    starting with a digit); ``''`` and ``'/'`` are the root, returned as ``''``.

    Raises:
        ValueError: not a namespace, with the reason.
    """
    if namespace in ('', '/'):
        return ''
    if not namespace.startswith('/'):
        raise ValueError(f'namespace {namespace!r} must start with /')
    tokens = namespace[1:].split('/')
    bad = [token for token in tokens if not _NAME_TOKEN.fullmatch(token)]
    if bad:
        raise ValueError(f'namespace {namespace!r}: {bad[0]!r} is not a name token (letters, '
                         'digits and _, not starting with a digit)')
    return namespace


def namespaced(namespace: str, name: str) -> str:
    """The absolute name of relative ``name`` in ``namespace`` ('' is the root)."""
    return f'{validate_namespace(namespace)}/{name.lstrip("/")}'


def ros_arguments(name: str | None = None,
                  parameters: Mapping[str, Any] | None = None,
                  params_file: str | os.PathLike[str] | None = None,
                  remappings: Mapping[str, str] | None = None,
                  namespace: str | None = None) -> list[str]:
    """Build the ``--ros-args ...`` tail of a node command line.

    Parameter values are written in YAML, as ``ros2 run ... -p name:=value`` expects,
    so lists and booleans keep their types. ``namespace`` becomes ``-r __ns:=<namespace>``.
    """
    args: list[str] = []
    if name:
        args += ['-r', f'__node:={name}']
    if namespace:
        args += ['-r', f'__ns:={validate_namespace(namespace)}']
    for source, target in (remappings or {}).items():
        args += ['-r', f'{source}:={target}']
    if params_file is not None:
        args += ['--params-file', os.fspath(params_file)]
    for key, value in (parameters or {}).items():
        text = yaml.safe_dump(value, default_flow_style=True, width=1 << 30).strip()
        if text.endswith('\n...'):
            text = text[:-4].strip()
        args += ['-p', f'{key}:={text}']
    return ['--ros-args', *args] if args else []


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


@dataclass
class NodeProcess:
    """One running executable; its output goes to ``log_path``."""

    label: str
    command: list[str]
    log_path: Path
    popen: subprocess.Popen[bytes]
    _log: IO[bytes] | None = field(default=None, repr=False)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    def output(self) -> str:
        """Everything the process wrote so far (stdout and stderr interleaved)."""
        try:
            return self.log_path.read_text(errors='replace')
        except FileNotFoundError:
            return ''

    def send_signal(self, sig: int) -> None:
        """Signal the whole session of the node (the node and anything it started)."""
        if self.alive():
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout: float = 5.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL, each given ``timeout`` seconds; the exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not self.alive():
                break
            self.send_signal(sig)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
        code = self.popen.wait()
        if self._log is not None:
            self._log.close()
            self._log = None
        return code

    def kill(self) -> int:
        """SIGKILL at once (crash injection); return the exit code."""
        self.send_signal(signal.SIGKILL)
        code = self.popen.wait()
        if self._log is not None:
            self._log.close()
            self._log = None
        return code


class NodeGraph:
    """A set of node processes sharing one environment, stopped together.

    Use as a context manager::

        with NodeGraph(log_dir, domain_id=42) as graph:
            graph.start('wmr_sim', 'robot', parameters={'real_time_factor': 5.0})
            ...
    """

    def __init__(self, log_dir: str | os.PathLike[str], domain_id: int | None = None,
                 env: Mapping[str, str] | None = None, namespace: str = '',
                 clock_topic: str | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.domain_id = domain_id
        self.env = graph_environment(domain_id, env)
        self.namespace = validate_namespace(namespace)
        self.clock_topic = clock_topic or (namespaced(self.namespace, 'clock')
                                           if self.namespace else '/clock')
        if not self.clock_topic.startswith('/'):
            raise ValueError(f'clock_topic {self.clock_topic!r} must be absolute')
        self.processes: list[NodeProcess] = []

    def topic(self, name: str) -> str:
        """The absolute name of a node's relative topic or service ``name`` in this graph."""
        return namespaced(self.namespace, name)

    def remappings(self) -> dict[str, str]:
        """What every node of this graph is remapped with (the clock, when it has its own)."""
        return {} if self.clock_topic == '/clock' else {'/clock': self.clock_topic}

    def start(self, package: str, executable: str, *,
              name: str | None = None,
              parameters: Mapping[str, Any] | None = None,
              params_file: str | os.PathLike[str] | None = None,
              remappings: Mapping[str, str] | None = None,
              extra_args: Sequence[str] = (),
              label: str | None = None,
              cwd: str | os.PathLike[str] | None = None) -> NodeProcess:
        """Start ``package``/``executable`` with the given ROS arguments, in the graph's
        namespace and with its clock."""
        command = [os.fspath(executable_path(package, executable)), *extra_args,
                   *ros_arguments(name, parameters, params_file,
                                  {**self.remappings(), **(remappings or {})}, self.namespace)]
        return self.start_command(command, label=label or name or executable, cwd=cwd)

    def start_command(self, command: Sequence[str], *, label: str,
                      cwd: str | os.PathLike[str] | None = None) -> NodeProcess:
        """Start an arbitrary command in this graph's environment (e.g. a script)."""
        index = len(self.processes)
        log_path = self.log_dir / f'{index:02d}-{label.replace("/", "_")}.log'
        log = open(log_path, 'wb')  # noqa: SIM115 - closed in NodeProcess.stop
        popen = subprocess.Popen(
            list(command), stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
            env=self.env, cwd=cwd, start_new_session=True, preexec_fn=_die_with_parent)
        process = NodeProcess(label, list(command), log_path, popen, log)
        self.processes.append(process)
        return process

    def dead(self) -> list[NodeProcess]:
        """Processes that have exited."""
        return [p for p in self.processes if not p.alive()]

    def stop_all(self, timeout: float = 5.0) -> dict[str, int]:
        """Stop every process, newest first; return exit codes by label."""
        for process in reversed(self.processes):
            if process.alive():
                process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        while any(p.alive() for p in self.processes) and time.monotonic() < deadline:
            time.sleep(0.02)
        return {p.label: p.stop(timeout) for p in reversed(self.processes)}

    def __enter__(self) -> NodeGraph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()
