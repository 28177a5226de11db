"""Every command that starts nodes stops them when it is stopped itself (issue 24,
``folding_cli.stopping``): the command started as an operator's shell starts it (a
session of its own), its nodes up over DDS, then SIGINT, SIGTERM or SIGHUP to the
command alone; no process it started, however deep (nodes, their workers, the load's
client processes), may be left. They are found by a marker in their environment,
which every process the command starts inherits: one re-parented to init has no
parent to be found by."""

import os
import signal
import subprocess
import sys
import time
import uuid

import pytest

from folding_cli.bringup import STOP_GRACE, CellProcesses

pytestmark = pytest.mark.ros

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MARKER = 'FOLDING_CELL_STOP_TEST'
# [s] Ceiling of the nodes' start and discovery (a loaded 2-core machine: the demo's
# four nodes and the estimator's curve start together).
UP_CEILING = 180.0
# [s] Ceiling of the command's end and of its processes': the bring-up's stop takes at
# most STOP_GRACE after SIGINT, then 3 s after SIGTERM and 3 s after SIGKILL
# (CellProcesses.stop); the rest is a loaded machine's margin.
GONE_CEILING = STOP_GRACE + 6.0 + 30.0

# (command line, the nodes that are up when the signal is sent, the signal); every
# signal for the bring-up, each command with one of them besides. The bench's rows of
# the estimator service under SIGTERM: what left the estimator running before.
CASES = {
    'bringup SIGINT': (['bringup', '--nodes', 'folding_planner'], ['folding_planner'],
                       signal.SIGINT),
    'bringup SIGTERM': (['bringup', '--nodes', 'folding_planner'], ['folding_planner'],
                        signal.SIGTERM),
    'bringup SIGHUP': (['bringup', '--nodes', 'folding_planner'], ['folding_planner'],
                       signal.SIGHUP),
    # No handler runs: the node ends by its lifeline (folding_common.lifeline).
    'bringup SIGKILL': (['bringup', '--nodes', 'folding_planner'], ['folding_planner'],
                        signal.SIGKILL),
    'bench SIGTERM': (['bench', '--repeats', '1', '--filter', 'estimator service: 50*'],
                      ['material_estimator'], signal.SIGTERM),
    'demo SIGINT': (['demo', '--no-bag'],
                    ['folding_planner', 'material_estimator', 'folding_executor', 'fake_hardware'],
                    signal.SIGINT),
    'soak SIGHUP': (['soak', '--folds', '6'],
                    ['folding_planner', 'folding_executor', 'fake_hardware'], signal.SIGHUP),
    # The load's client processes are its nodes; the planner it loads is this test's.
    'load SIGTERM': (['load', '--runs', '1000'], ['load_planfold_client'], signal.SIGTERM),
}


def marked_processes(marker):
    """Pids of the running processes (not zombies) whose environment holds ``marker``."""
    found = []
    needle = f'{MARKER}={marker}'.encode()
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/environ', 'rb') as environ:
                if needle not in environ.read().split(b'\0'):
                    continue
            with open(f'/proc/{entry}/stat', encoding='ascii') as stat:
                if stat.read().rsplit(')', 1)[1].split()[0] == 'Z':
                    continue
        except OSError:
            continue  # it has just ended, or is not ours
        found.append(int(entry))
    return found


@pytest.fixture
def probe():
    """A node of the test's own, reading the ROS graph."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('command_stop_probe', context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.mark.parametrize('case', sorted(CASES))
def test_a_command_stopped_by_a_signal_leaves_no_process_behind(case, probe, tmp_path):
    arguments, nodes, signum = CASES[case]
    # The load's planner runs for the whole test, outside the command.
    target = (CellProcesses(nodes=('folding_planner',)).start() if arguments[0] == 'load'
              else None)
    marker = uuid.uuid4().hex
    environment = dict(os.environ, **{MARKER: marker})
    with open(tmp_path / 'command.log', 'wb') as log:
        command = subprocess.Popen([sys.executable, '-m', 'folding_cli', *arguments],
                                   cwd=tmp_path, env=environment, stdout=log,
                                   stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + UP_CEILING
        while not set(nodes) <= set(probe.get_node_names()):
            assert command.poll() is None, (
                f'{case}: the command ended with {command.returncode} before its nodes were up:\n'
                + (tmp_path / 'command.log').read_text(errors='replace')[-3000:])
            assert time.monotonic() < deadline, f'{case}: {nodes} not up within {UP_CEILING} s'
            time.sleep(0.2)
        started = marked_processes(marker)
        assert len(started) > len(nodes), started  # the command, its nodes, their workers
        os.kill(command.pid, signum)
        try:
            code = command.wait(GONE_CEILING)
        except subprocess.TimeoutExpired:
            code = None
        deadline = time.monotonic() + GONE_CEILING
        while marked_processes(marker) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = marked_processes(marker)
        output = (tmp_path / 'command.log').read_text(errors='replace')[-3000:]
        assert not left, (f'{case}: {len(left)} of the {len(started)} processes the command '
                          f'had started still ran {GONE_CEILING} s after its signal:\n{output}')
        # The bring-up's stop is its ordinary end; any other command was stopped; a
        # SIGKILL ends a process without its say.
        expected = -signum if signum == signal.SIGKILL else 0 if arguments[0] == 'bringup' else 128 + signum
        assert code == expected, f'{case}: exit code {code}, expected {expected}:\n{output}'
    finally:
        if command.poll() is None:
            command.kill()
            command.wait()
        for pid in marked_processes(marker):
            os.kill(pid, signal.SIGKILL)
        if target is not None:
            target.stop()
