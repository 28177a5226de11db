"""The closed loop over real DDS, every node a process: the executor's re-plan on
the in-fold estimate (closed_loop_cell.py's cell).

- a closed-loop fold whose initial category is wrong (the firm trajectory,
  eta_t = 1e5, for a strip of 3e5) lands closer than the open-loop fold of
  the same strip, after one re-plan to the pliable category;
- a re-plan that reaches the controller after its splice is planned again
  with a longer lead, and the fold still switches;
- a camera that stops publishing leaves a closed-loop fold open loop with a
  warning, not aborted.
"""

import math

import pytest

from closed_loop_cell import FIRM, PLIABLE, fold_goal, cell  # noqa: F401 (the module's cell fixture)
from folding_cell.client import set_node_parameter

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_a_closed_loop_fold_of_the_wrong_category_lands_closer_than_the_open_loop_one(cell):  # noqa: F811
    from action_msgs.msg import GoalStatus

    probe = cell.get(3.0e5)
    status, open_result, _ = probe.fold_with_feedback(fold_goal(closed_loop=False))
    assert status == GoalStatus.STATUS_SUCCEEDED, open_result.message
    clouds, estimates = len(probe.cloud_stamps), len(probe.estimates)
    status, closed_result, feedbacks = probe.fold_with_feedback(fold_goal(closed_loop=True))
    assert status == GoalStatus.STATUS_SUCCEEDED, closed_result.message
    print(f'\neta_m 3e5 on the firm trajectory: d open loop {1e3 * open_result.displacement:+.2f} mm, '
          f'closed loop {1e3 * closed_result.displacement:+.2f} mm; {closed_result.message}; '
          f'{probe.camera_record(clouds, estimates)}')
    assert math.isfinite(open_result.displacement) and math.isfinite(closed_result.displacement)
    assert abs(closed_result.displacement) < abs(open_result.displacement)
    assert not open_result.switches
    [switch] = closed_result.switches
    assert (switch.old_eta_t, switch.new_eta_t) == (FIRM, PLIABLE)
    assert switch.eta_min > 1.0e5 and closed_result.final_eta_t == PLIABLE
    assert any(f.event.startswith('re-planned') for f in feedbacks)
    # The switch happened in the forward phase, and the rest of the fold was the new one's.
    phases = [f.phase for f in feedbacks if f.eta_t == PLIABLE]
    assert phases[0] == 'forward' and phases[-1] == 'backward_b'
    assert closed_result.in_fold_eta_min <= 3.0e5 <= closed_result.in_fold_eta_max


def test_a_re_plan_that_misses_its_splice_is_planned_again_with_a_longer_lead(cell):  # noqa: F811
    import yaml
    from action_msgs.msg import GoalStatus

    from folding_common.paths import config_path

    probe = cell.get(3.0e5)
    with open(config_path('executor.yaml')) as f:
        lead = yaml.safe_load(f)['folding_executor']['ros__parameters']['splice_lead']
    refused = set_node_parameter(probe.node, 'folding_executor', 'splice_duration', 1.0)
    assert not refused.successful and 'read at start only' in refused.reason
    # Shorter than the 40 ms a re-planned trajectory is given to reach the controller
    # (folding_executor.node.REPLAN_GAP): every first attempt misses its splice, as one
    # did under CI's load with the 150 ms default.
    assert set_node_parameter(probe.node, 'folding_executor', 'splice_lead', 0.02).successful
    try:
        status, result, feedbacks = probe.fold_with_feedback(fold_goal(closed_loop=True))
    finally:
        assert set_node_parameter(probe.node, 'folding_executor', 'splice_lead', lead).successful
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert 'past its splice' in result.message and 'planning it again' in result.message
    assert 'folded on open loop' not in result.message
    [switch] = result.switches
    assert (switch.old_eta_t, switch.new_eta_t) == (FIRM, PLIABLE)
    phases = [f.phase for f in feedbacks if f.eta_t == PLIABLE]
    assert phases[0] == 'forward' and phases[-1] == 'backward_b'


def test_a_camera_that_stops_leaves_the_fold_open_loop_with_a_warning(cell):  # noqa: F811
    from action_msgs.msg import GoalStatus

    probe = cell.get(3.0e5)
    assert set_node_parameter(probe.node, 'fake_hardware', 'camera_enabled', False).successful
    try:
        status, result, feedbacks = probe.fold_with_feedback(fold_goal(closed_loop=True))
    finally:
        assert set_node_parameter(probe.node, 'fake_hardware', 'camera_enabled', True).successful
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert 'no in-fold estimate for 2 s' in result.message and not result.switches
    assert any('no in-fold estimate' in f.event for f in feedbacks)
    assert result.final_eta_t == FIRM and math.isnan(result.in_fold_eta)
