"""Soak: 20 folds in a row on the fake cell (real DDS, separate processes), random
valid materials and placements, all succeeding, and every node's memory flat."""

import math
import random

import pytest

from fold_helpers import SHORT_PLACEMENTS, TWIN, FoldProbe, rss_kib, short_goal
from ros_helpers import start_nodes

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NODES = ('fake_hardware', 'folding_planner', 'folding_executor')
FOLDS = 20
# Growth allowed from the first fold to the last, per node. After the first fold
# the caches are warm (DDS histories, the planner's library, Pinocchio data,
# Python's and glibc's arenas, one per executor thread); measured growth over
# the 19 folds after it: fake_hardware 1.5, planner 0.2, executor 3.9-4.6 MiB.
# What one fold handles (its timed trajectory, ~330 samples x 12 joints x 3
# fields, the IK path, the JointTrajectory message, FK and twin samples) is
# about 0.5 MiB: keeping it for every fold would add about 9.5 MiB, above this
# bound. A leak of a few hundred KiB per fold is not ruled out by this test.
RSS_GROWTH_KIB = 8 * 1024


def random_goal(rng):
    """A material anywhere in the planner's eta range (log-uniform) and a placement
    from the reachable box of the short strip."""
    placement = {name: rng.uniform(*bounds) for name, bounds in SHORT_PLACEMENTS.items()}
    return short_goal(eta_t=10 ** rng.uniform(3.0, 6.0), **placement)


def test_twenty_folds_in_a_row_succeed_with_flat_memory():
    import rclpy
    from action_msgs.msg import GoalStatus

    # A fold outcome that never comes fails the fold's displacement check after
    # 15 s instead of holding the soak for the default 120 s.
    cell = start_nodes(*NODES, overrides={**TWIN, 'folding_executor': [('outcome_timeout', '15.0')]})
    rclpy.init()
    probe = FoldProbe('reliability_soak_probe')
    rng = random.Random(8)
    durations, first_rss = [], None
    try:
        for fold in range(FOLDS):
            goal = random_goal(rng)
            status, result = probe.fold(goal)
            assert status == GoalStatus.STATUS_SUCCEEDED, f'fold {fold + 1}: {result.message}'
            assert math.isfinite(result.displacement), f'fold {fold + 1}: {result.message}'
            durations.append(result.duration)
            if first_rss is None:
                first_rss = {name: rss_kib(p.pid) for name, p in cell.processes.items()}
        last_rss = {name: rss_kib(p.pid) for name, p in cell.processes.items()}
    finally:
        probe.destroy()
        rclpy.shutdown()
        codes = cell.stop()
    print(f'\nsoak: {len(durations)} folds succeeded; motion {min(durations):.1f}-{max(durations):.1f} s '
          f'(mean {sum(durations) / len(durations):.1f} s)')
    for name in NODES:
        print(f'  {name:18s} VmRSS after fold 1 {first_rss[name] / 1024:7.1f} MiB, after fold {FOLDS} '
              f'{last_rss[name] / 1024:7.1f} MiB ({(last_rss[name] - first_rss[name]) / 1024:+.1f} MiB)')
    assert len(durations) == FOLDS
    assert all(code == 0 for code in codes.values()), codes
    grown = {name: last_rss[name] - first_rss[name] for name in NODES
             if last_rss[name] - first_rss[name] > RSS_GROWTH_KIB}
    assert not grown, f'memory grew by more than {RSS_GROWTH_KIB} KiB: {grown}'
