"""Bring-up of the cell: every node a separate process with its YAML parameters.

This is what a launch file does on a full ROS install (``launch`` is not on
PyPI). Each node runs in its own session, so a terminal's Ctrl-C reaches only
the bring-up, which then stops the nodes in order: SIGINT (rclpy shuts down
cleanly), SIGTERM after a grace period, SIGKILL as the last resort. Nothing is
left running: a command stopped by a signal stops the nodes it started
(``folding_cli.stopping``).
"""

import collections
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

from folding_cli import stopping
from folding_common.lifeline import child_environment, lifeline
from folding_common.paths import config_dir

# [s] How long the stop waits for the nodes to end after SIGINT before it sends SIGTERM.
STOP_GRACE = 10.0

NODE_CONFIG = {
    'folding_planner': 'planner.yaml',
    'material_estimator': 'estimator.yaml',
    'folding_executor': 'executor.yaml',
    'fake_hardware': 'fake_hardware.yaml',
}


def node_executable(name):
    from ament_index_python.packages import get_package_prefix

    return os.path.join(get_package_prefix('folding_cell'), 'lib', 'folding_cell', name)


def node_command(name, config=None, overrides=()):
    """The command line that starts node ``name`` with its parameter file."""
    path = os.path.join(config or config_dir(), NODE_CONFIG[name])
    command = [node_executable(name), '--ros-args', '--params-file', path]
    for key, value in overrides:
        command += ['-p', f'{key}:={value}']
    return command


@dataclass
class CellProcesses:
    """The processes of a running cell.

    The nodes' output (stdout and stderr) goes to ``stdout`` (None: this process's
    own), or, with ``log_dir``, each node's to ``<log_dir>/<node>.log``, kept after
    the stop (:meth:`log_tail`).
    """

    nodes: tuple = tuple(NODE_CONFIG)
    config: str = None
    overrides: dict = field(default_factory=dict)
    processes: dict = field(default_factory=dict)
    stdout: object = None
    log_dir: str = None
    stop_lock: object = field(default_factory=threading.Lock, repr=False, compare=False)
    lifeline_fd: int = field(default=None, repr=False, compare=False)

    def start(self):
        """Start the nodes; a signal that stops the command stops them
        (``folding_cli.stopping``), whatever the command does then, and a command
        that ends without one (SIGKILL) ends them by their lifeline
        (``folding_common.lifeline``: this object holds its write end until ``stop``)."""
        read_end, self.lifeline_fd = lifeline()
        spawn = dict(start_new_session=True, pass_fds=(read_end,), env=child_environment(read_end))
        try:
            for name in self.nodes:
                command = node_command(name, self.config, self.overrides.get(name, ()))
                with stopping.starting():
                    stopping.register(self.stop)
                    if self.log_dir is None:
                        self.processes[name] = subprocess.Popen(
                            command, stdout=self.stdout,
                            stderr=subprocess.STDOUT if self.stdout is not None else None, **spawn)
                        continue
                    with open(self.log_path(name), 'wb') as log:
                        self.processes[name] = subprocess.Popen(
                            command, stdout=log, stderr=subprocess.STDOUT, **spawn)
        finally:
            os.close(read_end)
        return self

    def log_path(self, name):
        """Where node ``name`` writes its output (``log_dir`` given)."""
        return os.path.join(self.log_dir, f'{name}.log')

    def log_tail(self, name, lines=40):
        """The last ``lines`` lines node ``name`` wrote (``log_dir`` given)."""
        with open(self.log_path(name), encoding='utf-8', errors='replace') as log:
            return ''.join(collections.deque(log, maxlen=lines))

    def exited(self):
        """Nodes that have stopped, with their exit codes."""
        return {name: p.returncode for name, p in self.processes.items() if p.poll() is not None}

    def stop(self, grace=STOP_GRACE):
        """Stop every node; return their exit codes. One stop at a time: the stop's
        thread (``folding_cli.stopping``) and the command's ``finally`` may both stop
        the cell, and a node that a second SIGINT reached while its stop began could
        end with a traceback."""
        with self.stop_lock:
            codes = self._stop(grace)
            if self.lifeline_fd is not None:
                os.close(self.lifeline_fd)
                self.lifeline_fd = None
        stopping.unregister(self.stop)
        return codes

    def _stop(self, grace):
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            running = [p for p in self.processes.values() if p.poll() is None]
            if not running:
                break
            for process in running:
                try:
                    os.killpg(process.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            for process in running:
                try:
                    process.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        return {name: p.returncode for name, p in self.processes.items()}

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def parse_overrides(items):
    """``NODE.PARAM=VALUE`` strings -> {node: [(param, value)]}."""
    overrides = {}
    for item in items:
        key, sep, value = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or node not in NODE_CONFIG or not param:
            raise ValueError(f'--set expects NODE.PARAM=VALUE with NODE one of '
                             f'{", ".join(NODE_CONFIG)} (got {item!r})')
        overrides.setdefault(node, []).append((param, value))
    return overrides


def run_bringup(nodes, config=None, overrides=None, ready_timeout=30.0):
    """Run the cell until a signal stops it (``folding_cli.stopping``: SIGINT, SIGTERM,
    SIGHUP); return the exit code."""
    cell = CellProcesses(nodes=tuple(nodes), config=config, overrides=overrides or {})
    announced = set()
    ready = _ReadyProbe(nodes, ready_timeout)
    try:
        cell.start()
        print(f'bringup: started {", ".join(f"{n} (pid {p.pid})" for n, p in cell.processes.items())}',
              file=sys.stderr, flush=True)
        while True:
            for name, code in cell.exited().items():
                if name not in announced:
                    announced.add(name)
                    print(f'bringup: {name} exited with code {code}', file=sys.stderr, flush=True)
            if len(announced) == len(cell.processes):
                break
            ready.step()
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass  # the stop: the nodes are stopped below
    finally:
        ready.close()
        codes = cell.stop()
    print('bringup: stopped ' + ', '.join(f'{n} ({c})' for n, c in codes.items()),
          file=sys.stderr, flush=True)
    failed = [n for n, c in codes.items() if n in announced and c not in (0, None)]
    return 1 if failed else 0


class _ReadyProbe:
    """Announces once the cell's whole public interface is visible over DDS."""

    def __init__(self, nodes, timeout):
        self.nodes = nodes
        self.deadline = time.monotonic() + timeout
        self.done = False
        self.node = None
        self.next_check = 0.0

    def step(self):
        if self.done or time.monotonic() < self.next_check:
            return
        self.next_check = time.monotonic() + 0.5
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from folding_cli.cell_graph import missing_interfaces

        if self.node is None:
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            self.node = rclpy.create_node('bringup_probe')
        missing = missing_interfaces(self.node, self.nodes)
        if not missing:
            print('bringup: cell ready', file=sys.stderr, flush=True)
            self.done = True
            self.close()
        elif time.monotonic() > self.deadline:
            print('bringup: not ready after timeout, missing: ' + '; '.join(missing),
                  file=sys.stderr, flush=True)
            self.done = True
            self.close()

    def close(self):
        if self.node is not None:
            import rclpy

            self.node.destroy_node()
            rclpy.try_shutdown()
            self.node = None
