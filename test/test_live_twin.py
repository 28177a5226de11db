"""The fake hardware's live twin (folding_executor.live_twin), without ROS: when the strip
it shows is held."""

import math
import threading

import numpy as np
import pytest

from folding_common.errors import SolverError
from folding_executor.live_twin import LiveTwin, path_steps
from folding_planner.clamped_strip import ClampedStrip
from folding_workcell.placement import StripPlacement
from folding_workcell.strip_camera import CameraModel
from folding_planner.strip.model import Y_REST
from folding_planner.trajectories import plan_trajectory

# The grasp tolerances of config/fake_hardware.yaml (grasp_tolerance 2 mm; over the cell's
# rotation_length 0.1 m for the angle).
GRASP_TOLERANCE, ANGLE_TOLERANCE = 0.002, 0.02
EDGE = np.array([0.0, Y_REST, math.pi])


@pytest.fixture(scope='module')
def firm():
    """The firm category's bvp fold (eta_t = 1e5, l = 1 m)."""
    return plan_trajectory(1.0e5, 1.0, 'bvp')


@pytest.fixture(scope='module')
def lifted(firm):
    """A pose 40 samples into the firm category's bvp fold: the strip is lifted (y > 5 cm)."""
    pose = np.array([firm.x[40], firm.y[40], firm.theta[40]])
    assert pose[1] > 0.05
    return pose


def twin_frame(twin):
    """Start ``twin``'s thread and return the strip's state at its first frame."""
    from folding_workcell.cell import load_checked_cell

    shown = threading.Event()
    twin.publish = lambda points, stamp: shown.set()
    twin.world_from_table = load_checked_cell(None)[1].world_from_table
    twin.start()
    try:
        assert shown.wait(60.0), 'the live twin published no frame within 60 s'
        return twin.strip.state
    finally:
        twin.stop()


def new_twin():
    camera = CameraModel(point_spacing=0.005, occlusion_radius=0.05, dropout=0.0, noise=0.0)
    return LiveTwin(3e5, 1.0, camera, 20.0, None, None, warn=pytest.fail,
                    grasp_tolerance=GRASP_TOLERANCE, angle_tolerance=ANGLE_TOLERANCE, seed=1)


def placement():
    return StripPlacement(x=0.3, y=-0.45, yaw=math.pi / 2, length=1.0, width=0.05)


def test_a_grasp_offered_between_two_of_the_twins_steps_holds_the_strip(lifted):
    # The thread takes only the newest pose: both are offered before it runs, as when it
    # is held up for longer than the gripper stays at the edge (0.3 s of a bvp fold).
    twin = new_twin()
    twin.place(placement())
    twin.offer('at the edge', EDGE)
    twin.offer('lifted', lifted)
    state = twin_frame(twin)
    assert twin.strip.clamped and state.y[-1] == pytest.approx(lifted[1], abs=1e-6)


def test_a_placement_that_comes_after_the_grasp_brings_the_path_that_reached_the_edge(lifted):
    twin = new_twin()
    twin.place(placement(), path=[EDGE + [0.05, 0.0, 0.0], EDGE, lifted])
    twin.offer('lifted', lifted)
    assert twin_frame(twin).y[-1] == pytest.approx(lifted[1], abs=1e-6)


def test_a_gripper_that_never_reached_the_edge_leaves_the_strip_flat(lifted):
    twin = new_twin()
    twin.place(placement(), path=[EDGE + [0.05, 0.0, 0.0]])
    twin.offer('lifted', lifted)
    state = twin_frame(twin)
    assert not twin.strip.clamped and np.max(state.y) <= Y_REST + 1e-9


def test_a_twin_held_up_follows_the_gripper_path_not_the_chord_to_its_newest_pose(firm):
    # The strip's equilibrium depends on the path (live_twin's docstring): a 3e5 strip
    # stepped straight from pose to pose 32 samples apart (about 3 s of the firm fold,
    # a loaded machine's hold-up) snaps at x = 0.11 m and no state past the snap is
    # found; stepped sample by sample, as simulate_fold does, it holds to sample 160.
    poses = np.column_stack((firm.x, firm.y, firm.theta))[:161]
    chord = ClampedStrip(3e5, 1.0)
    with pytest.raises(SolverError, match='past the snap'):
        for pose in poses[::32]:
            chord.step_to(pose)
    sample_by_sample = ClampedStrip(3e5, 1.0)
    for pose in poses:
        sample_by_sample.step_to(pose)
    assert sample_by_sample.snaps == 0
    twin = new_twin()
    for batch in range(0, len(poses), 32):
        assert twin.follow(list(poses[batch:batch + 32]))
    assert twin.strip.snaps == 0
    np.testing.assert_allclose(twin.strip.state.Y[:3], sample_by_sample.state.Y[:3], atol=1e-6)


def test_the_twin_steps_no_further_than_its_step_along_the_path():
    distance = ClampedStrip(3e5, 1.0).distance
    path = [np.array([0.001 * k, 0.1, 1.0]) for k in range(1, 21)]
    steps = path_steps(np.array([0.0, 0.1, 1.0]), path, 0.0035, distance)
    # 1 mm apart, no step over 3.5 mm: every third pose, and the newest.
    assert [round(1e3 * path[k][0]) for k in steps] == [3, 6, 9, 12, 15, 18, 20]
    # Poses further apart than the step are each stepped to.
    wide = [np.array([0.01 * k, 0.1, 1.0]) for k in range(1, 5)]
    assert len(path_steps(None, wide, 0.0035, distance)) == 4


def test_a_twin_catching_up_shows_the_strip_at_the_poses_it_has_reached(firm):
    # A camera period of 1 ms: every step of a long path ends one.
    poses = list(np.column_stack((firm.x, firm.y, firm.theta))[:60])
    twin = new_twin()
    twin.period = 1e-3
    shown = []
    assert twin.follow(poses, show=lambda k: shown.append((k, twin.strip.state.y[-1])))
    assert len(shown) > 10 and all(a[0] < b[0] for a, b in zip(shown, shown[1:]))
    assert shown[-1][0] < len(poses) - 1, 'the newest pose is shown by the thread, not by follow'
    for k, height in shown:
        assert height == pytest.approx(poses[k][1], abs=1e-6)
