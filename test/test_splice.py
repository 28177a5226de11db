"""Re-planning a running fold without ROS: the splice (folding_executor.splice),
the controller taking the spliced trajectory over (fake_hardware), and when the
closed loop re-plans (closed_loop)."""

import numpy as np
import pytest

from folding_workcell.cell import grasp_poses_of
from folding_executor.closed_loop import ClosedLoop, Reading, replan_target
from folding_executor.execution import distance_to_polyline, plan_fold_motion, validate_fold_trajectory
from folding_executor.fake_hardware import (
    FakeController, JointTrajectoryCommand, limits_from_cell, validate_trajectory)
from folding_workcell.placement import StripPlacement
from folding_executor.splice import (
    SpliceError, prepare_candidate, remaining_trajectory, splice_motion, splice_settings)
from folding_workcell.cell import JointLimits
from folding_planner.trajectories import plan_trajectory
from folding_workcell.categories import load_default_categories


def fold_path(eta_t):
    planned = plan_trajectory(eta_t, 1.0, 'bvp')
    return validate_fold_trajectory(planned.x, planned.y, planned.theta, planned.phase)


@pytest.fixture(scope='module')
def fold(cell, config):
    """The firm category's fold (eta_t = 1e5) and the pliable one's candidate (5.2e5)."""
    placement = StripPlacement(**config['default_placement'])
    motion = plan_fold_motion(cell, config, placement, fold_path(1.0e5), cell.home)
    candidate = prepare_candidate(cell, config, placement, fold_path(5.2e5), cell.home, 5.2e5, 'pliable')
    return placement, motion, candidate


@pytest.fixture(scope='module')
def spliced(cell, config, fold):
    placement, motion, candidate = fold
    # Decided 6 s into the fold: the forward phase, the strip lifted about 10 cm.
    return splice_motion(cell, placement, motion, candidate, motion.approach_duration + 6.0,
                         splice_settings(cell, config, 0.5, 0.15))


def test_the_splice_keeps_everything_before_it_and_starts_in_the_forward_phase(fold, spliced):
    _, motion, _ = fold
    old, new = motion.trajectory, spliced.motion.trajectory
    index = int(np.searchsorted(new.time, spliced.splice_time))
    np.testing.assert_array_equal(new.q[:index + 1], old.q[:index + 1])
    assert motion.sample_phase[index] == 'forward'
    assert spliced.splice_time >= motion.approach_duration + 6.0 + 0.15 - 1e-9
    assert spliced.join_time - spliced.splice_time >= 0.5 - 1e-9


def test_position_velocity_and_acceleration_are_continuous_within_the_joint_limits(cell, config, spliced):
    trajectory = spliced.motion.trajectory
    limits = JointLimits.from_config(config['joint_limits'], cell.joint_names)
    dt = np.diff(trajectory.time)[:, None]
    # Each sample's velocity and acceleration are the derivatives of the
    # positions and velocities around it: the trapezoidal rule over one sample
    # period is exact to the jerk limit times dt^2.
    np.testing.assert_array_less(np.abs(np.diff(trajectory.q, axis=0) - 0.5 * dt * (trajectory.qd[1:] + trajectory.qd[:-1])),
                                 limits.jerk * dt ** 3)
    np.testing.assert_array_less(np.abs(np.diff(trajectory.qd, axis=0) - 0.5 * dt * (trajectory.qdd[1:] + trajectory.qdd[:-1])),
                                 limits.jerk * dt ** 2)
    # The acceleration changes no faster than the jerk limit (Ruckig's bound).
    np.testing.assert_array_less(np.abs(np.diff(trajectory.qdd, axis=0)), limits.jerk * dt * (1 + 1e-6))
    controller = limits_from_cell(cell, limits, 1e-6, 1e-6)
    validate_trajectory(JointTrajectoryCommand(cell.joint_names, trajectory.time[1:], trajectory.q[1:],
                                               trajectory.qd[1:], trajectory.qdd[1:]),
                        list(cell.joint_names), controller, trajectory.q[0])


def test_after_the_join_the_grasped_edge_is_on_the_new_trajectory(cell, fold, spliced):
    _, _, candidate = fold
    trajectory = spliced.motion.trajectory
    planned = np.array([pose.translation for pose in candidate.joints.poses['r1']])
    data = cell.model.createData()
    after = trajectory.q[trajectory.time >= spliced.join_time][::10]
    deviation = [distance_to_polyline(grasp_poses_of(cell, q, data)['r1'].translation, planned) for q in after]
    # The executor's acceptance figure for a fold path: within 1 mm of the plan.
    assert max(deviation) < 1e-3
    assert spliced.motion.sample_phase[-1] == 'backward_b'
    assert spliced.to_sample > spliced.from_sample - 20


def test_the_grasped_edge_stays_below_its_speed_cap_through_the_transition(cell, config, spliced):
    trajectory = spliced.motion.trajectory
    window = (trajectory.time >= spliced.splice_time - 0.1) & (trajectory.time <= spliced.join_time + 0.1)
    data = cell.model.createData()
    points = np.array([grasp_poses_of(cell, q, data)['r1'].translation for q in trajectory.q[window]])
    speed = np.linalg.norm(np.diff(points, axis=0), axis=1) / np.diff(trajectory.time[window])
    assert speed.max() <= config['timing']['grasp_speed_max'] * 1.05


def controller_on(cell, config, motion):
    """``(controller, joint names)``: the fake controller running ``motion`` from 0 s."""
    limits = limits_from_cell(cell, JointLimits.from_config(config['joint_limits'], cell.joint_names), 1e-3, 1e-3)
    controller = FakeController(cell.joint_names, limits, cell.home)
    names = tuple(cell.joint_names)
    old = motion.trajectory
    controller.command(JointTrajectoryCommand(names, old.time[1:], old.q[1:], old.qd[1:], old.qdd[1:]), 0.0)
    return controller, names


def follow(controller, trajectory, start, end):
    """The largest joint distance [rad] between the controller's samples from ``start``
    to ``end`` [s] and ``trajectory``'s positions at the same times."""
    worst = 0.0
    for t in np.arange(start, end, 0.01):
        (q, _, _), _ = controller.sample(t)
        worst = max(worst, np.max(np.abs(q - [np.interp(t, trajectory.time, column) for column in trajectory.q.T])))
    return worst


def test_the_controller_takes_the_spliced_trajectory_over_from_its_current_state(cell, config, fold, spliced):
    controller, names = controller_on(cell, config, fold[1])
    published = spliced.splice_time - 0.1
    for t in np.arange(0.0, published, 0.01):
        controller.sample(t)
    before, _ = controller.sample(published)
    rest = remaining_trajectory(spliced.motion.trajectory, published, 0.04)
    status = controller.command(JointTrajectoryCommand(names, rest.time[1:], rest.q[1:], rest.qd[1:], rest.qdd[1:]),
                                published)
    assert status.state == 'executing'
    after, _ = controller.sample(published)
    for was, now in zip(before, after):
        np.testing.assert_allclose(now, was, atol=1e-12)
    new = spliced.motion.trajectory
    # The executor's path tolerance is 0.05 rad; the controller's quintic
    # interpolation between 20 ms samples stays far inside it.
    assert follow(controller, new, published, new.duration) < 1e-3


@pytest.mark.parametrize('stamped', [True, False])
def test_a_stamped_splice_that_reaches_the_controller_late_keeps_the_plans_timeline(cell, config, fold, spliced,
                                                                                    stamped):
    # CI (6899a46): the spliced rest reached a starved fake hardware about 0.3 s after
    # it was published; started on arrival, the controller had its first point 0.04 s
    # ahead while the arms had passed it, and rejected it (average velocity 1.03 over a
    # limit of 1). Stamped with its place on the timeline, the controller runs it from
    # the first point still ahead, on the plan's time.
    controller, names = controller_on(cell, config, fold[1])
    # Published 0.35 s before its splice, it arrives before it: the arms are still on
    # the part both motions share.
    published = spliced.splice_time - 0.35
    arrived = published + 0.3
    for t in np.arange(0.0, arrived, 0.01):
        controller.sample(t)
    rest = remaining_trajectory(spliced.motion.trajectory, published, 0.04)
    status = controller.command(JointTrajectoryCommand(names, rest.time[1:], rest.q[1:], rest.qd[1:], rest.qdd[1:]),
                                arrived, published if stamped else None)
    new = spliced.motion.trajectory
    if stamped:
        assert status.state == 'executing', status.message
        # As test_the_controller_takes_the_spliced_trajectory_over_from_its_current_state.
        assert follow(controller, new, arrived, new.duration) < 1e-3
    else:
        # On arrival's time the rest runs 0.3 s behind the plan: further from it than the
        # executor's path tolerance (0.05 rad) allows, or refused.
        assert status.state == 'rejected' or follow(controller, new, arrived, new.duration) > 0.05


def test_a_trajectory_whose_points_are_all_past_on_arrival_is_rejected(cell, config):
    limits = limits_from_cell(cell, JointLimits.from_config(config['joint_limits'], cell.joint_names), 1e-3, 1e-3)
    controller = FakeController(cell.joint_names, limits, cell.home)
    names = tuple(cell.joint_names)
    home = np.tile(cell.home, (2, 1))
    status = controller.command(JointTrajectoryCommand(names, np.array([0.1, 0.2]), home), 10.0, 9.0)
    assert status.state == 'rejected' and 'every point is past' in status.message
    assert controller.status.state == 'idle'


def test_no_splice_outside_the_fold(cell, config, fold):
    placement, motion, candidate = fold
    with pytest.raises(SpliceError, match='outside the fold'):
        splice_motion(cell, placement, motion, candidate, 0.0, splice_settings(cell, config, 0.5, 0.15))


CATEGORIES = load_default_categories()
FIRM = next(c for c in CATEGORIES.categories if c.name == 'firm')


def reading(eta, low, high, frames=50):
    return Reading(eta, low, high, frames, 0.0)


@pytest.mark.parametrize('estimate, target, words', [
    ((9e4, 7.5e4, 1.2e5), None, ''),
    ((3e5, 2.5e5, 3.6e5), 'pliable', 'its pliable end is pliable'),
    # A range across medium and pliable goes to the pliable end (paper Sect. 4.1).
    ((1.8e5, 1.2e5, 2.6e5), 'pliable', 'pliable end'),
    ((6e4, 5.5e4, 6.6e4), 'stiff', 'stiff'),
    # Overlapping pliable, its pliable end past it: the nearest category (issue 25 keeps it).
    ((5e5, 4.5e5, 6e5), 'pliable', 'outside every category; the nearest is pliable'),
    # Overlapping none: the strip's own trajectory at the range's pliable end (issue 25),
    ((8e5, 7.7e5, 8.3e5), 'own', 'overlaps no category'),
    # ... once it is narrow (OWN_RANGE_RATIO): not yet at [7e5, 1e6]
    ((8e5, 7e5, 1e6), None, ''),
])
def test_the_fold_is_replanned_only_when_the_range_leaves_its_category(estimate, target, words):
    category, reason = replan_target(CATEGORIES, FIRM, reading(*estimate))
    assert (category.name if category else None) == target
    assert words in reason


def loop(**changes):
    values = dict(categories=CATEGORIES, current=FIRM, candidates={'pliable': object()}, min_frames=10,
                  max_replans=1, timeout=2.0, lead=0.15, active=True)
    values.update(changes)
    return ClosedLoop(**values)


def test_a_decision_needs_frames_the_forward_phase_and_replans_left(fold):
    _, motion, _ = fold
    forward = motion.sample_phase.index('forward') + 300
    later = motion.sample_phase.index('backward_a')
    closed = loop()
    closed.observe(reading(3e5, 2.5e5, 3.6e5, frames=5), 'forward')
    assert closed.decide(motion, forward) is None
    closed.observe(reading(3e5, 2.5e5, 3.6e5, frames=50), 'forward')
    assert closed.decide(motion, forward)[0].name == 'pliable'
    assert closed.decide(motion, later) is None
    closed.switches.append('one')
    assert closed.decide(motion, forward) is None
    assert loop(active=False).decide(motion, forward) is None


def test_a_re_plan_that_missed_its_splice_is_planned_again_with_a_longer_lead(fold):
    _, motion, _ = fold
    forward = motion.sample_phase.index('forward') + 300
    closed = loop()
    closed.observe(reading(3e5, 2.5e5, 3.6e5), 'forward')
    # 300 ms of re-plan and the 40 ms the executor gives a re-planned trajectory to reach
    # the controller (folding_executor.node.REPLAN_GAP) against splice_lead's 150 ms
    # (executor.yaml): the next lead is LATE_LEAD_FACTOR (2) times what it needed.
    note = closed.late('pliable', 0.30, 0.04, 5.0)
    assert closed.lead == pytest.approx(0.68)
    assert '300 ms, past its splice at 5.00 s (150 ms lead)' in note and '680 ms lead' in note
    # A late one that needed less than its lead still doubles it: the attempts end.
    closed.late('pliable', 0.01, 0.04, 6.0)
    assert closed.lead == pytest.approx(1.36)
    # The decision stands: nothing was switched, the loop is still closed.
    assert closed.active and not closed.switches
    assert closed.decide(motion, forward)[0].name == 'pliable'


def test_estimates_that_stop_coming_leave_the_fold_open_loop_with_one_warning():
    closed = loop()
    assert closed.stale('approach', True, now=0.0) is None
    # Not before the strip is lifted enough to be estimated.
    assert closed.stale('forward', False, now=5.0) is None
    assert closed.stale('forward', True, now=10.0) is None
    closed.observe(Reading(1e5, 9e4, 1.1e5, 20, 11.0), 'forward')
    assert closed.stale('forward', True, now=12.5) is None
    warning = closed.stale('forward', True, now=13.5)
    assert 'no in-fold estimate for 2 s' in warning and 'open loop' in warning
    assert closed.stale('forward', True, now=20.0) is None
    assert loop(active=False).stale('forward', True, now=100.0) is None


def test_estimates_are_expected_once_the_fold_lifts_the_strip_two_centimetres(cell, fold):
    from folding_executor.closed_loop import estimates_expected_from

    _, motion, _ = fold
    start = estimates_expected_from(motion, 1.0)
    data = cell.model.createData()
    q = [np.interp(start, motion.trajectory.time, column) for column in motion.trajectory.q.T]
    height = cell.world_from_table.actInv(grasp_poses_of(cell, np.array(q), data)['r1']).translation[2]
    # clamped_strip.START_LIFT of the 1 m strip above its float height (model.Y_REST).
    assert height == pytest.approx(0.02 + 1e-3, abs=1e-3)
    assert motion.approach_duration < start < motion.trajectory.duration


def test_a_splice_is_found_at_every_moment_of_the_forward_phase(cell, config, fold):
    # Decisions every 0.1 s of the forward phase, as the executor's monitor
    # may take them; Ruckig's transition there is continuous and in limits.
    placement, motion, candidate = fold
    settings = splice_settings(cell, config, 0.5, 0.15)
    limits = limits_from_cell(cell, JointLimits.from_config(config['joint_limits'], cell.joint_names), 1e-6, 1e-6)
    forward = [t for t, phase in zip(motion.trajectory.time, motion.sample_phase) if phase == 'forward']
    for now in np.arange(forward[0], forward[-1] - 1.0, 0.1):
        spliced = splice_motion(cell, placement, motion, candidate, now, settings)
        trajectory = spliced.motion.trajectory
        window = slice(int(np.searchsorted(trajectory.time, spliced.splice_time)),
                       int(np.searchsorted(trajectory.time, spliced.join_time)) + 2)
        validate_trajectory(JointTrajectoryCommand(cell.joint_names, trajectory.time[window][1:] - trajectory.time[window][0],
                                                   trajectory.q[window][1:], trajectory.qd[window][1:],
                                                   trajectory.qdd[window][1:]),
                            list(cell.joint_names), limits, trajectory.q[window][0])
