"""The fake hardware's strip twin (folding_workcell.strip_twin), without ROS."""

import math

import numpy as np
import pytest

from folding_common.errors import InvalidInputError
from folding_workcell.placement import StripPlacement, assign_grasps, grasp_poses
from folding_workcell.strip_twin import (
    executed_fold_path, fold_plane_pose, resample_fold_path, simulate_executed_fold,
    strip_points_in_world, twin_fold_path)
from folding_executor.offline_twin import mock_executed_path
from folding_workcell.twin_agreement import twin_agreement, twin_displacement
from folding_planner.strip.model import Y_REST
from test_ik import circular_fold_path


@pytest.mark.parametrize('yaw', [0.0, math.pi / 2, -2.5])
def test_fold_plane_pose_inverts_the_grasp_pose_mapping(cell, yaw):
    placement = StripPlacement(0.2, -0.1, yaw, 1.0, 0.6)
    x, y, theta = circular_fold_path(1.0, 25)
    for grasp in assign_grasps(placement, cell, 0.3, 'r1'):
        poses = grasp_poses(placement, (grasp,), cell.world_from_table, x, y, theta)[grasp.arm]
        back = np.array([fold_plane_pose(cell.world_from_table, placement, pose) for pose in poses])
        np.testing.assert_allclose(back[:, :2], np.column_stack((x, y)), atol=1e-12)
        # atan2 answers in (-pi, pi]: pi and -pi are the same flat strip.
        np.testing.assert_allclose(np.cos(back[:, 2] - theta), 1.0, atol=1e-12)


def test_approach_is_cut_off_where_the_gripper_holds_the_edge():
    x, y, theta = circular_fold_path(1.0, 50)
    y = y + Y_REST
    # The approach comes down from above onto the edge, turning on the way.
    approach_y = np.linspace(0.3, Y_REST, 20)
    approach = (np.zeros(20), approach_y, np.linspace(-2.0, -math.pi, 20))
    fold = executed_fold_path(*(np.concatenate((a, b)) for a, b in zip(approach, (x, y, theta))),
                              Y_REST, 2e-3, 0.02)
    np.testing.assert_allclose(fold[0], x)
    np.testing.assert_allclose(fold[1], y)
    np.testing.assert_allclose(fold[2], theta)


def test_path_that_never_holds_the_edge_is_refused():
    with pytest.raises(InvalidInputError, match='never held the flat strip'):
        executed_fold_path([0.3, 0.4], [0.2, 0.2], [math.pi, math.pi], Y_REST, 2e-3, 0.02)


def test_resampling_is_even_along_the_path_and_keeps_the_ends():
    x, y, theta = circular_fold_path(1.0, 30)
    # Rest at the start (repeated poses) must not distort the spacing.
    x, y, theta = (np.concatenate(([a[0]] * 5, a)) for a in (x, y, theta))
    # No tolerance: the even samples alone (the corners they cut: the next test).
    rx, ry, rt = resample_fold_path(x, y, theta, 101, 0.1, tolerance=math.inf)
    steps = np.sqrt(np.diff(rx) ** 2 + np.diff(ry) ** 2 + (0.1 * np.diff(rt)) ** 2)
    np.testing.assert_allclose(steps, steps[0], rtol=0.05)
    np.testing.assert_allclose([rx[0], rx[-1], rt[0], rt[-1]], [x[0], x[-1], theta[0], theta[-1]], atol=1e-12)


def test_resampling_keeps_the_recorded_path_within_its_tolerance():
    from folding_executor.execution import distance_to_polyline
    from folding_workcell.strip_twin import PATH_TOLERANCE

    # A 30-pose polyline of the circular fold: 101 even samples cut each of its
    # corners; the recorded poses that keep the result within PATH_TOLERANCE
    # of it (in the path parameter's metric, at each recorded pose) are added.
    x, y, theta = circular_fold_path(1.0, 30)
    even = resample_fold_path(x, y, theta, 101, 0.1, tolerance=math.inf)
    kept = resample_fold_path(x, y, theta, 101, 0.1)

    def error(poses):
        # Distance of each recorded pose from the polyline, in (x, y, 0.1 theta).
        vertices = np.column_stack((poses[0], poses[1], 0.1 * poses[2]))
        return np.array([distance_to_polyline(point, vertices)
                         for point in np.column_stack((x, y, 0.1 * theta))])

    assert error(even).max() > 10 * PATH_TOLERANCE
    assert error(kept).max() <= PATH_TOLERANCE
    assert 101 < len(kept[0]) <= 101 + 30


@pytest.mark.slow
def test_twin_folded_along_the_executed_path_matches_the_offline_simulation(cell, config):
    # The acceptance figure: the displacement the fake hardware reports
    # equals the offline simulation of the same trajectory and material within
    # 1 mm. Executed path = forward kinematics of the mock controller's joints
    # at its publish rate (100 Hz) along the executor's timed trajectory.
    from folding_planner.simulation import simulate_fold
    from folding_planner.trajectories import plan_trajectory

    # A material the circular baseline folds without a snap-through: the
    # simulation's jump past a snap depends on the path's fine detail.
    eta_m = 1e3
    planned = plan_trajectory(1e5, 1.0, 'circular')
    executed = twin_fold_path(*mock_executed_path(cell, config, planned), 1.0, 400, 0.1, 2e-3)
    twin = simulate_executed_fold(executed, eta_m)
    offline = simulate_fold(planned, eta_m)
    assert twin.touched and offline.touched
    assert abs(twin.displacement - offline.displacement) <= 1e-3


@pytest.mark.slow
def test_a_twin_with_internal_friction_folds_as_the_frictional_simulation_and_reports_the_elastic_one(
        cell, config):
    # Table 1's denim (eta_m 7.7e4) with its kind's published friction curvature, 40.4 per m
    # (folding_planner/fabrics_kes.yaml, Kumari & Khurana 2016), on the paper's 1e5 trajectory:
    # friction moves its d by about 4 mm (planner README, d against the friction).
    from folding_executor.fake_hardware_node import outcome_message
    from folding_planner.trajectories import plan_trajectory
    from folding_workcell.strip_twin import fold_twin

    eta_m, kappa_f = 7.7e4, 40.4
    poses = np.column_stack(mock_executed_path(cell, config, plan_trajectory(1e5, 1.0, 'bvp-paper')))
    twin = fold_twin(poses, 1.0, eta_m, 400, 0.1, 2e-3, friction=kappa_f)
    path = twin_fold_path(*poses.T, 1.0, 400, 0.1, 2e-3)
    frictional, elastic = simulate_executed_fold(path, eta_m, kappa_f), simulate_executed_fold(path, eta_m)
    assert twin.touched and frictional.touched and elastic.touched
    assert twin.displacement == pytest.approx(frictional.displacement, abs=1e-9)
    assert twin.elastic == pytest.approx(elastic.displacement, abs=1e-9)
    assert abs(twin.displacement - twin.elastic) > 1e-3
    message = outcome_message(twin, kappa_f)
    assert f'{1e3 * twin.displacement:.2f} mm' in message and f'elastic strip: {1e3 * twin.elastic:.2f} mm' in message
    assert fold_twin(poses, 1.0, eta_m, 400, 0.1, 2e-3).elastic is None


def test_twin_path_is_sampled_as_the_planner_samples_a_trajectory():
    from folding_planner.trajectories import ANGLE_WEIGHT

    # The simulation counts its steps in samples, so the twin spaces its poses
    # as the planner does (angle weighted by ANGLE_WEIGHT * length), not by the
    # timing's rotation_length (0.1 m); they differ for a 0.25 m strip. The path
    # lifts the edge 0.1 m, then turns it in place by pi.
    length = 0.25
    lift, turn = np.linspace(Y_REST, 0.1, 50), np.linspace(math.pi, 0.0, 50)
    x = np.zeros(100)
    y = np.concatenate((lift, np.full(50, 0.1)))
    theta = np.concatenate((np.full(50, math.pi), turn))
    path = twin_fold_path(x, y, theta, length, 300, 0.1, 2e-3)
    # The corner between lift and turn is kept (resample_fold_path's tolerance).
    assert path.length == length and len(path.x) == 301
    corner = int(np.argmin(np.hypot(path.y - 0.1, path.theta - math.pi)))
    np.testing.assert_allclose([path.y[corner], path.theta[corner]], [0.1, math.pi], atol=1e-12)

    def steps(weight):
        return np.sqrt(np.diff(path.x) ** 2 + np.diff(path.y) ** 2 + (weight * np.diff(path.theta)) ** 2)

    # Every step but the two on either side of the corner.
    planner_steps, timing_steps = steps(ANGLE_WEIGHT * length), steps(0.1)
    off = np.abs(planner_steps / np.median(planner_steps) - 1.0)
    assert np.count_nonzero(off > 1e-6) <= 2
    assert np.ptp(timing_steps) > 0.5 * np.median(timing_steps)
    np.testing.assert_allclose([path.y[-1], path.theta[-1]], [0.1, 0.0], atol=1e-12)


def test_twin_agreement_of_a_path_with_itself_differs_by_nothing():
    from folding_planner.trajectories import plan_trajectory

    # The circular baseline folds eta_m = 1e3 without a snap (the slow test below).
    planned = plan_trajectory(1e5, 1.0, 'circular')
    poses = (planned.x, planned.y, planned.theta)
    result = twin_agreement(poses, poses, 1e3, 1.0, 400, 0.1, 2e-3, twin_d=0.0, sensitivity=False)
    assert result['planned']['snaps'] == 0 and math.isfinite(result['planned']['d_m'])
    assert result['difference_m'] == 0.0
    assert result['twin_minus_executed_m'] == -result['executed']['d_m']
    assert 'sensitivity' not in result and 'simulate' not in result


# Paper Table 1: (material, eta_m, eta_t of its category) [1/m^3]; strips of 1 m.
# Plain weave is denim's pair (22 mm, 7.7e4) and left out.
TABLE_1 = [
    ('Georgette', 4.7e5, 5.2e5), ('Chiffon', 3.2e5, 5.2e5), ('Acetate lining', 2.1e5, 5.2e5),
    ('Twill', 1.7e5, 1.9e5), ('Wool suiting', 1.6e5, 1.9e5), ('Herringbone pattern', 1.3e5, 1.9e5),
    ('Coating', 1.0e5, 1.9e5), ('Terry cloth', 9.0e4, 1.0e5), ('Denim', 7.7e4, 1.0e5),
    ('Chanel', 5.2e4, 7.2e4),
]


@pytest.fixture(scope='module')
def category_folds(cell, config):
    """``{eta_t: (trajectory, executed poses)}`` of the four categories' bvp trajectories."""
    from folding_planner.trajectories import plan_trajectory

    folds = {}
    for eta_t in sorted({row[2] for row in TABLE_1}):
        planned = plan_trajectory(eta_t, 1.0, 'bvp')
        folds[eta_t] = (planned, mock_executed_path(cell, config, planned))
    return folds


@pytest.mark.slow
@pytest.mark.parametrize('name, eta_m, eta_t', TABLE_1)
def test_twin_on_the_executed_path_agrees_with_the_offline_simulation_of_the_plan(
        category_folds, name, eta_m, eta_t):
    # Issue 16: the twin's d along the executed path (0.24-0.43 mm from the plan)
    # equals, within 0.3 mm, the offline simulation of the plan, for each Table 1
    # fabric folded with its category's trajectory: the twin's processing of the
    # planned poses, and ./folding-cell simulate of the plan (its states at hand).
    # Each passes a snap, the strip's drop onto the table (issue 13: the fall lands
    # where the strip does on both paths, where the jump heuristic it replaced did not).
    from folding_planner.simulation import simulate_fold

    planned, executed = category_folds[eta_t]
    twin = dict(eta_m=eta_m, length=1.0, samples=400, rotation_length=0.1, grasp_tolerance=2e-3)
    on_plan = twin_displacement((planned.x, planned.y, planned.theta), **twin)
    on_execution = twin_displacement(executed, **twin)
    offline = simulate_fold(planned, eta_m)
    assert offline.touched
    assert abs(on_execution['d_m'] - on_plan['d_m']) <= 0.3e-3, (on_plan, on_execution)
    assert abs(on_execution['d_m'] - offline.displacement) <= 0.3e-3, (on_execution, offline.displacement)


def test_strip_shape_maps_back_onto_the_fold_plane(cell):
    # strip_points_in_world is the placement mapping with theta dropped: its
    # points, seen from the strip frame, have the fold-plane coordinates.
    placement = StripPlacement(0.1, 0.2, 0.4, 1.0, 0.05)
    x, y, _ = circular_fold_path(1.0, 7)
    points = strip_points_in_world(cell.world_from_table, placement, x, y)
    local = (points - cell.world_from_table.translation) @ cell.world_from_table.rotation
    offset = local - [0.1, 0.2, 0.0]
    np.testing.assert_allclose(offset @ [math.cos(0.4), math.sin(0.4), 0.0], x, atol=1e-12)
    np.testing.assert_allclose(offset[:, 2], y, atol=1e-12)
