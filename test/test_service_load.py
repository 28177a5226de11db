"""No answer lost: many default clients (rclpy's default service QoS, one request each,
no retry) calling the planner and the estimator at the same moment, right after their
wait_for_service, over real DDS (separate processes). Every one is answered.

Without the nodes' response delivery (folding_common.responses) a cached plan lost 2-10 of
50 answers in most runs: the server's response writer sends every answer to every client
reader, and a default reader keeps 10.
"""

import pytest

from folding_cell.client import start_nodes
from folding_cli.service_load import DEFAULT_REQUESTS, run_load

# Alone: a default client's reader keeps 10 responses, and the server's response writer
# sends every response to every client reader, so a process of 50 clients takes 50 x 25
# responses a second at the delivery's pace (5 per 0.2 s), near what rclpy's executor
# takes on a core. Starved by other work, the clients lose their own: with the load
# processes niced beside four busy loops 113-158 of 200 were lost (42-47 at half the
# pace), and once in CI-like runs of the whole suite on four workers, 9 of 200. `make
# test` runs these tests after the others, on their own; the limit is the README's.
pytestmark = [pytest.mark.ros, pytest.mark.alone]

# [s] Generous ceiling of one client's wait for its answer: a cached answer takes
# milliseconds; the pace of 5 answers per 0.2 s sends 200 in 8 s.
CEILING = 60.0


@pytest.fixture(scope='module')
def cell():
    processes = start_nodes('folding_planner', 'material_estimator')
    yield processes
    assert not processes.exited(), f'a node stopped: {processes.exited()}'
    assert all(code == 0 for code in processes.stop().values())


def report(service, results):
    for number, result in enumerate(results, 1):
        latency = result.as_dict()['latency']
        print(f'\n{service} run {number}: {result.answered} of {len(result.latencies)} answered'
              + (f', p95 {latency["p95_s"] * 1e3:.0f} ms, max {latency["max_s"] * 1e3:.0f} ms'
                 if latency else ''))


@pytest.mark.parametrize('service', ['plan', 'estimate'])
def test_fifty_default_clients_at_once_are_all_answered(cell, service):
    results = run_load(service, clients=50, processes=1, runs=2, timeout=CEILING)
    report(service, results)
    assert [r.lost for r in results] == [0, 0], \
        f'answers lost within {CEILING:g} s: {[r.lost for r in results]} of 50'
    if service == 'plan':
        # The warm-up request planned it: the load is answered from the library.
        assert all(r.cached == 50 for r in results)


def test_two_hundred_requests_from_four_processes_are_all_answered(cell):
    (result,) = run_load('plan', clients=50, processes=4, runs=1, timeout=CEILING,
                         fields=DEFAULT_REQUESTS['plan'])
    report('plan', [result])
    assert result.lost == 0, f'{result.lost} of 200 answers lost within {CEILING:g} s'
