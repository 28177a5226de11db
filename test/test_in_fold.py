"""The in-fold estimator's table and fit (material_estimator.in_fold_table,
in_fold_fit), without ROS: profiles of the fake hardware's camera model of a
strip stepped along the firm category's trajectory."""

import math

import numpy as np
import pytest

from folding_workcell.strip_camera import CameraModel, observe_profile
from folding_planner.clamped_strip import ClampedStrip
from folding_planner.simulation import pose_at
from folding_planner.library import TrajectoryLibrary
from material_estimator.in_fold_fit import FrameRejected, InFoldFit
from material_estimator.in_fold_table import load_table, store_table, trajectory_table

# The camera of config/fake_hardware.yaml: 5 mm between points, 1 mm noise.
CAMERA = CameraModel(point_spacing=0.005, occlusion_radius=0.05, dropout=0.05, noise=1e-3)


def library_trajectory(eta_t):
    """The 1 m strip's bvp trajectory of ``eta_t``, from the session's library."""
    return TrajectoryLibrary.default().plan(eta_t, 1.0, 'bvp')[0]


@pytest.fixture(scope='module')
def firm():
    return library_trajectory(1.0e5)


@pytest.fixture(scope='module')
def table():
    """The estimator's own table of the firm trajectory: 15 materials over 1e4 to 1e6,
    neighbours a ratio of 1.39 apart (in_fold_table's grid), from the session's cache,
    where the DDS modules' estimators find it too (built once for the session, not
    again here: 33 s of a worker under the suite's load)."""
    return trajectory_table(1.0e5, 1.0)


def frames(trajectory, eta_m, camera, seed, step=0.7, end=None):
    """(points, pose) of a strip of eta_m folded along the trajectory, one frame every
    ``step`` samples (off the samples, as an executed path is)."""
    rng = np.random.default_rng(seed)
    strip = ClampedStrip(eta_m, trajectory.length)
    poses = (trajectory.x, trajectory.y, trajectory.theta)
    end = end if end is not None else len(trajectory.x) - 1
    for t in np.arange(0.0, end, step):
        pose = np.array(pose_at(*poses, t))
        state = strip.step_to(pose)
        yield observe_profile(state.s, state.x, state.y, pose[:2], camera, rng), pose


def fit_all(fit, trajectory, eta_m, camera, seed, end=None):
    estimate = None
    for points, pose in frames(trajectory, eta_m, camera, seed, end=end):
        try:
            estimate = fit.update(points, pose)
        except FrameRejected:
            continue
    return estimate


def test_profiles_between_grid_materials_are_interpolated_within_a_tenth_of_the_noise(firm, table):
    # The table's claim (in_fold_table): linear in log eta between neighbours.
    eta = math.sqrt(table.eta[3] * table.eta[4])
    strip = ClampedStrip(eta, 1.0)
    for i in range(table.first_sample + table.rows - 1):
        state = strip.step_to((firm.x[i], firm.y[i], firm.theta[i]))
    row = table.rows - 2
    direct = state(table.s)[:2].T
    interpolated = 0.5 * (table.profiles[3, row] + table.profiles[4, row])
    assert np.max(np.linalg.norm(direct - interpolated, axis=1)) < 0.1 * CAMERA.noise


@pytest.mark.parametrize('eta_m', [6.5e4, 1.3e5, 3e5])
def test_noise_free_profiles_give_the_material_back(firm, table, eta_m):
    fit = InFoldFit([table], noise=1e-3, systematic=0.0, pose_tolerance=1e-3, outlier_distance=0.02)
    camera = CameraModel(point_spacing=0.005, occlusion_radius=0.05, dropout=0.0, noise=0.0)
    estimate = fit_all(fit, firm, eta_m, camera, seed=0, end=180)
    # The table's own accuracy (interpolation in pose and eta): 1 % in eta.
    assert abs(math.log(estimate.eta / eta_m)) < 0.01
    assert estimate.trajectory_eta_t == 1.0e5 and estimate.residual < 0.1 * CAMERA.noise


@pytest.mark.parametrize('eta_m, seed', [(7e4, 1), (1.5e5, 2), (3e5, 3)])
def test_the_estimate_with_camera_noise_holds_the_truth_in_its_range(firm, table, eta_m, seed):
    fit = InFoldFit([table], noise=CAMERA.noise, systematic=0.01, pose_tolerance=1e-3, outlier_distance=0.02)
    first = fit_all(fit, firm, eta_m, CAMERA, seed, end=60)
    last = fit_all(fit, firm, eta_m, CAMERA, seed + 10, end=180)
    assert first.eta_min <= eta_m <= first.eta_max
    assert last.eta_min <= eta_m <= last.eta_max
    # The lift goes on, the range narrows.
    assert last.eta_max / last.eta_min < first.eta_max / first.eta_min
    assert last.frames > first.frames
    # The residual of a frame is the camera's noise.
    assert 0.7 * CAMERA.noise < last.residual < 1.5 * CAMERA.noise


def test_a_camera_noisier_than_stated_widens_the_range_instead_of_missing(firm, table):
    # The fit is told 1 mm, the camera scatters 3 mm: the Birge ratio widens the range.
    noisy = CameraModel(point_spacing=0.005, occlusion_radius=0.05, dropout=0.05, noise=3e-3)
    fit = InFoldFit([table], noise=1e-3, systematic=0.0, pose_tolerance=1e-3, outlier_distance=0.03)
    estimate = fit_all(fit, firm, 2e5, noisy, seed=5, end=150)
    assert estimate.eta_min <= 2e5 <= estimate.eta_max


def test_frames_the_fit_cannot_use_are_rejected_with_the_reason(firm, table):
    fit = InFoldFit([table], noise=1e-3, systematic=0.0, pose_tolerance=1e-3, outlier_distance=0.02)
    points, pose = list(frames(firm, 1e5, CAMERA, 0, step=10.0, end=100))[-1]
    with pytest.raises(FrameRejected, match='from the nearest table trajectory'):
        fit.update(points, pose + np.array([0.01, 0.0, 0.0]))
    with pytest.raises(FrameRejected, match='0 usable points'):
        fit.update(np.full((20, 2), np.nan), pose)
    with pytest.raises(FrameRejected, match='no points within 20 mm'):
        fit.update(points + np.array([0.0, 0.5]), pose)
    end = table.poses[-1]
    with pytest.raises(FrameRejected, match='past the forward phase'):
        fit.update(points, end)
    assert fit.state.frames == 0
    # NaN points among good ones are dropped, the frame is used.
    with_nan = np.vstack((points, [[np.nan, 0.1]]))
    assert fit.update(with_nan, pose).points_in_frame == len(points)


def test_tables_are_stored_and_loaded_unchanged(table, tmp_path):
    path = str(tmp_path / 'table.npz')
    store_table(table, path)
    loaded = load_table(path)
    assert loaded.eta_t == table.eta_t and loaded.first_sample == table.first_sample
    np.testing.assert_array_equal(loaded.profiles, table.profiles)
    assert load_table(str(tmp_path / 'missing.npz')) is None


def test_after_a_splice_the_frames_are_fitted_on_the_trajectory_the_gripper_follows(firm, table):
    """A re-plan splices the fold onto another category's trajectory: the frames after it
    are located on that one, though the poses before it all lay on the first."""
    pliable = library_trajectory(5.2e5)
    fit = InFoldFit([table, trajectory_table(pliable.eta_t, 1.0)], noise=1e-3,
                    systematic=0.0, pose_tolerance=1e-3, outlier_distance=0.02)
    forward_end = table.first_sample + table.rows - 1
    splice = forward_end // 3
    rng = np.random.default_rng(0)
    strip = ClampedStrip(3e5, 1.0)
    located, rejected = [], 0
    for trajectory, start, end in ((firm, 0.0, splice), (pliable, splice, forward_end - 2)):
        poses = (trajectory.x, trajectory.y, trajectory.theta)
        for t in np.arange(start, end, 0.7):
            pose = np.array(pose_at(*poses, t))
            state = strip.step_to(pose)
            points = observe_profile(state.s, state.x, state.y, pose[:2], CAMERA, rng)
            try:
                located.append((trajectory.eta_t, fit.update(points, pose).trajectory_eta_t))
            except FrameRejected:
                rejected += 1
    after = [on for followed, on in located if followed == pliable.eta_t]
    # Measured on the estimator's tables: all 175 frames after the splice are used, 32 of
    # the whole fold's rejected (119 on tables of 8 materials, while the sums over every pose
    # so far still chose the firm table: the rejections of a wrong choice).
    assert len(after) > 0.9 * len(np.arange(splice, forward_end - 2, 0.7))
    assert set(after) == {pliable.eta_t}
    assert {on for followed, on in located if followed == firm.eta_t} == {firm.eta_t}
    # Past the firm forward phase the medium one's runs on beside it: no switch there.
    medium = trajectory_table(1.9e5, 1.0)
    fit = InFoldFit([table, medium], noise=1e-3, systematic=0.0, pose_tolerance=1e-3,
                    outlier_distance=0.02)
    on = set()
    for points, pose in frames(firm, 1e5, CAMERA, 0, end=forward_end + 30):
        try:
            on.add(fit.update(points, pose).trajectory_eta_t)
        except FrameRejected:
            continue
    assert on == {firm.eta_t}


def test_a_frame_between_joint_states_further_apart_than_the_gap_is_not_used():
    """in_fold_session: a frame's pose is interpolated between the two joint states
    around its stamp, but not across lost ones (its docstring: the fit needs the pose to
    hundredths of a millimetre)."""
    from folding_workcell.cell import load_checked_cell
    from folding_workcell.categories import load_default_categories
    from material_estimator.in_fold_session import InFoldSession

    config, cell = load_checked_cell(None)
    session = InFoldSession(cell, config, load_default_categories(), {}, plane_tolerance=0.3,
                            joint_state_gap=0.025)
    q = np.ones(len(cell.joint_names))
    # 100 Hz (the fake hardware's publish_rate), then 480 ms lost.
    for stamp in (0.0, 0.01, 0.02, 0.5, 0.51):
        session.joint_state(stamp, stamp * q)
    np.testing.assert_allclose(session.joints_at(0.015), 0.015 * q)
    np.testing.assert_allclose(session.joints_at(0.5), 0.5 * q)
    with pytest.raises(FrameRejected, match='480 ms apart'):
        session.joints_at(0.3)


def test_a_frame_stamped_before_the_strips_placement_is_not_of_its_fold(table):
    """in_fold_session.place: a lagging twin's last frames of the fold before, arriving after
    the next placement, took a fold's estimate to +27 % and +73 % over DDS under load."""
    from folding_cli.fold_client import default_placement
    from folding_workcell.cell import load_checked_cell
    from folding_workcell.categories import load_default_categories
    from folding_workcell.placement import StripPlacement
    from material_estimator.in_fold_session import InFoldSession

    config, cell = load_checked_cell(None)
    session = InFoldSession(cell, config, load_default_categories(), dict(
        noise=0.001, systematic=0.01, pose_tolerance=0.001, outlier_distance=0.02), plane_tolerance=0.3,
        joint_state_gap=0.025)
    session.add_tables(table.length, [table])
    session.place(StripPlacement(**{**default_placement(), 'length': table.length}), stamp=100.0)
    session.joint_state(99.0, cell.home)
    with pytest.raises(FrameRejected, match='before the strip was placed'):
        session.frame(99.0, np.zeros((3, 3)))
    assert session.frames_rejected == 1


def test_a_frame_before_the_gripper_holds_the_strips_edge_is_not_of_its_fold(table):
    """in_fold_session.holds_edge: until the camera's source has the new strip it shows the
    last one where the gripper left it, with current stamps; over DDS beside a busy core
    such a frame (the last fold's forward end) was the next fold's first and the estimate
    ended +19.6 % with the truth outside its range. Frames count from the first joint
    state after the placement with the gripper at the strip's edge."""
    from types import SimpleNamespace

    from folding_cli.fold_client import default_placement
    from folding_executor.execution import solve_fold_joints
    from folding_planner.strip.model import Y_REST
    from folding_workcell.cell import load_checked_cell
    from folding_workcell.categories import load_default_categories
    from folding_workcell.placement import StripPlacement
    from material_estimator.in_fold_session import EDGE_TOLERANCE, InFoldSession

    config, cell = load_checked_cell(None)
    session = InFoldSession(cell, config, load_default_categories(), dict(
        noise=0.001, systematic=0.01, pose_tolerance=0.001, outlier_distance=0.02), plane_tolerance=0.3,
        joint_state_gap=0.025)
    session.add_tables(table.length, [table])
    placement = StripPlacement(**{**default_placement(), 'length': table.length})
    # the fold path's first sample (the edge), and one 3 EDGE_TOLERANCE up
    path = SimpleNamespace(x=np.zeros(2), y=np.array([Y_REST, Y_REST + 3 * EDGE_TOLERANCE]),
                           theta=np.full(2, math.pi))
    at_edge, above = solve_fold_joints(cell, config, placement, path, cell.home).joint_path.q
    session.place(placement, stamp=100.0)
    session.joint_state(100.5, above)
    with pytest.raises(FrameRejected, match="before the gripper took the strip's edge"):
        session.frame(100.5, np.zeros((3, 3)))
    assert session.holds_edge(at_edge) and not session.holds_edge(above)
    session.joint_state(101.0, at_edge)
    session.joint_state(101.01, above)
    with pytest.raises(FrameRejected, match="before the gripper took the strip's edge"):
        session.frame(100.5, np.zeros((3, 3)))
    # from the hold on the frame is the fit's to judge (here: three points at the origin)
    with pytest.raises(FrameRejected) as later:
        session.frame(101.005, np.zeros((3, 3)))
    assert "strip's edge" not in str(later.value)
    assert session.frames_rejected == 3
