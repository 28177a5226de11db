"""Stopping the planner whatever it is doing (real processes over DDS): SIGINT to its
process group, as the bring-up (``CellProcesses.stop``) and a terminal's Ctrl-C send
it, ends it with code 0 within the bring-up's grace, also when it started with SIGINT
ignored (a CI run's nodes), answers the requests it leaves unfinished with success =
false and the reason, and leaves no process behind; killed alone, it takes its workers
with it."""

import os
import signal
import subprocess
import time

import pytest

from folding_cell.client import start_nodes
from folding_cli.bringup import STOP_GRACE, node_command
from folding_cli.soak import children

pytestmark = pytest.mark.ros

# [s] Generous ceilings of the waits for events (a loaded 2-core machine).
SERVICE_CEILING = 60.0
COMPUTING_CEILING = 120.0
ANSWER_CEILING = 30.0
GONE_CEILING = 30.0
# [s of CPU] A worker that has run this long is past its start-up (measured: 0.2 s of
# CPU to its initializer, folding_planner.library.init_worker, from where it ignores
# SIGINT) and far from its answer (importing the rest of the planner 0.4 s, a bvp plan
# of these 1 m strips 2.1-2.6 s).
BUSY_CPU = 0.5


def cpu_seconds(pid):
    """User + system CPU time of process ``pid`` (/proc/PID/stat, fields 14 and 15)."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as stat:
        fields = stat.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def busy_workers(pid):
    """The planner's pool workers that have computed for BUSY_CPU s each (the pool's
    workers are the spawned children that run multiprocessing's spawn_main)."""
    busy = []
    for child in children(pid):
        try:
            with open(f'/proc/{child}/cmdline', 'rb') as cmdline:
                if b'multiprocessing.spawn' not in cmdline.read():
                    continue
            if cpu_seconds(child) >= BUSY_CPU:
                busy.append(child)
        except (OSError, IndexError):
            pass  # it has just ended
    return busy


def running(pid):
    """Whether process ``pid`` still runs (a zombie has ended)."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as stat:
            return stat.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def stop_with_sigint(planner, what):
    """SIGINT to the planner's process group, as the bring-up's stop sends it; it must end
    with code 0 within the stop's grace (after which the stop sends SIGTERM)."""
    os.killpg(planner.pid, signal.SIGINT)
    try:
        code = planner.wait(STOP_GRACE)
    except subprocess.TimeoutExpired:
        code = None
    assert code == 0, (f"{what} had not ended {STOP_GRACE} s after SIGINT (the bring-up's grace)"
                       if code is None else f'{what} ended with code {code}')


def wait_until(condition, ceiling, what):
    deadline = time.monotonic() + ceiling
    while not condition():
        assert time.monotonic() < deadline, f'{what}: not within {ceiling} s'
        time.sleep(0.05)


@pytest.fixture
def computing_planner(tmp_path):
    """A planner whose two workers are computing a plan each: (planner process, the
    probe's node, the two requests' futures, the planner's child processes)."""
    import rclpy

    from folding_common.qos import service_qos
    from folding_interfaces.srv import PlanFold

    # Its own library: the requested trajectories are computed, never found.
    cell = start_nodes('folding_planner', overrides={'folding_planner': [
        ('library_dir', str(tmp_path)), ('planning_processes', '2')]})
    planner = cell.processes['folding_planner']
    rclpy.init()
    node = rclpy.create_node('planner_stop_probe')
    try:
        client = node.create_client(PlanFold, '/folding_planner/plan', qos_profile=service_qos(256))
        assert client.wait_for_service(timeout_sec=SERVICE_CEILING), 'the planner did not come up'
        # Two new materials, one per worker (each submit starts a worker of its own);
        # not a category's eta_t nor one another test plans.
        futures = [client.call_async(PlanFold.Request(eta_t=eta_t, length=1.0, method='bvp'))
                   for eta_t in (4.7e5, 6.1e5)]
        wait_until(lambda: len(busy_workers(planner.pid)) == 2, COMPUTING_CEILING,
                   f'two planning workers that have computed for {BUSY_CPU} s')
        assert not any(future.done() for future in futures), 'a plan was answered before the stop'
        # The workers and multiprocessing's resource tracker.
        yield planner, node, futures, children(planner.pid)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        cell.stop()


def test_a_sigint_while_the_planner_computes_ends_it_at_once_and_answers_the_waiting_requests(
        computing_planner):
    import rclpy

    planner, node, futures, started = computing_planner
    stop_with_sigint(planner, 'the planner, SIGINTed while computing two plans')

    deadline = time.monotonic() + ANSWER_CEILING
    while not all(future.done() for future in futures) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    answered = [future.result() for future in futures if future.done()]
    assert len(answered) == len(futures), (
        f'{len(futures) - len(answered)} of {len(futures)} requests that waited for a plan got '
        f'no answer within {ANSWER_CEILING} s of the stop')
    for response in answered:
        assert not response.success and 'planner stopped' in response.message, response.message
    wait_until(lambda: not any(running(pid) for pid in started), GONE_CEILING,
               f"the planner's processes {started} ended")


def test_a_planner_killed_alone_while_it_computes_takes_its_workers_with_it(computing_planner):
    planner, _node, _futures, started = computing_planner
    # The process alone, not its group: as `kill -9 PID` or the OOM killer end it.
    planner.kill()
    planner.wait()
    wait_until(lambda: not any(running(pid) for pid in started), GONE_CEILING,
               f"the planner's processes {started} ended after its SIGKILL")


def test_a_planner_started_with_sigint_ignored_stops_on_sigint(tmp_path):
    """A non-interactive shell starts its background jobs with SIGINT ignored (POSIX), and
    so everything they start: then only rclpy's wake-up of the executor, which can come
    before the context's shutdown, stopped the idle planner (6 of 60 stops missed it
    before folding_common.node_runner.StopSignals and its wake after the stop; the module
    docstring there)."""
    import rclpy

    from folding_common.qos import service_qos
    from folding_interfaces.srv import PlanFold

    planner = subprocess.Popen(
        node_command('folding_planner', overrides=[('library_dir', str(tmp_path))]),
        start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    rclpy.init()
    node = rclpy.create_node('planner_sigint_probe')
    try:
        client = node.create_client(PlanFold, '/folding_planner/plan', qos_profile=service_qos(256))
        assert client.wait_for_service(timeout_sec=SERVICE_CEILING), 'the planner did not come up'
        # A plan by the pool, as in a soak: its worker is up when the stop comes.
        future = client.call_async(PlanFold.Request(eta_t=2.2e4, length=0.25, method='circular'))
        rclpy.spin_until_future_complete(node, future, timeout_sec=ANSWER_CEILING)
        assert future.done() and future.result().success, 'no circular plan'
        stop_with_sigint(planner, 'the planner started with SIGINT ignored')
    finally:
        node.destroy_node()
        rclpy.shutdown()
        if planner.poll() is None:
            os.killpg(planner.pid, signal.SIGKILL)
            planner.wait()
