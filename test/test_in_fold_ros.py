"""The in-fold estimate over real DDS, every node a process: the fake hardware's
strip camera and the estimator (closed_loop_cell.py's cell).

- the in-fold estimate holds the twin's eta_m in its range at the end of the
  forward phase, for eta_m = 5e4, 1e5, 3e5 (camera noise on, 1 mm), from every
  frame the camera sent meanwhile;
- bad clouds (NaN points, empty, another frame, too short) are ignored and
  counted, the estimate goes on;
- an estimator stalled during the lift does not fit the frames whose joint
  states were lost, and still holds the truth.
"""

import numpy as np
import pytest

from closed_loop_cell import FIRM, fold_goal, past_forward, cell  # noqa: F401 (the module's cell fixture)
from folding_cell.client import spin_until
from folding_executor.cell_io import stamp_seconds

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def bad_clouds():
    """Clouds the estimator must ignore, each with the word of its warning."""
    from builtin_interfaces.msg import Time

    from folding_common.point_cloud import xyz_cloud

    nan = xyz_cloud(np.full((50, 3), np.nan), 'world', Time())
    empty = xyz_cloud(np.zeros((0, 3)), 'world', Time())
    wrong_frame = xyz_cloud(np.ones((50, 3)), 'camera_link', Time())
    short = xyz_cloud(np.ones((50, 3)), 'world', Time())
    short.data = short.data[:100]
    return [nan, empty, wrong_frame, short]


@pytest.mark.parametrize('eta_m', [5.0e4, 1.0e5, 3.0e5])
def test_the_in_fold_estimate_holds_the_twins_material_at_the_end_of_the_forward_phase(cell, eta_m):  # noqa: F811
    probe = cell.get(eta_m)
    sent = 0
    injecting = eta_m == FIRM
    before = len(probe.estimates)
    if injecting:
        # A cloud published before the estimator's reader is matched is lost (discovery
        # takes seconds on a loaded machine).
        spin_until(probe.node, lambda: probe.clouds.get_subscription_count() > 0, 60,
                   "the estimator's subscription to the probe's clouds")

    def counted():
        return probe.estimates[-1].clouds_rejected if len(probe.estimates) > before else 0

    def until(feedbacks):
        nonlocal sent
        # Bad clouds among the camera's good ones while the strip is lifted, each once the
        # estimator has counted the one before: twelve at the feedback's 100 Hz came in a
        # burst that overflowed its queue on a loaded machine.
        if injecting and sent < 12 and counted() == sent and feedbacks \
                and feedbacks[-1].phase == 'forward':
            probe.clouds.publish(bad_clouds()[sent % 4])
            sent += 1
        return past_forward(feedbacks)

    handle, _ = probe.fold_with_feedback(fold_goal(), until=until)
    handle.cancel_goal_async()
    probe.result(handle)
    estimates = probe.estimates[before:]
    assert estimates, 'no in-fold estimate during the fold'
    last = estimates[-1]
    print(f'\neta_m {eta_m:.3g}: in-fold {last.eta:.4g} [{last.eta_min:.4g}, {last.eta_max:.4g}] '
          f'({100 * (last.eta / eta_m - 1):+.1f} %, range {100 * (last.eta_max / last.eta_min - 1):.1f} %), '
          f'{last.frames} frames, residual {1e3 * last.residual:.2f} mm')
    assert last.eta_min <= eta_m <= last.eta_max and last.trajectory_eta_t == FIRM
    # Every camera frame from the first estimate to the last was used (the probe's reader
    # counts them): none lost in the estimator's queue, none refused. How many there are
    # is the camera's rate on this machine, not the estimator's doing: 238 frames over
    # 11.8 s on an idle machine (20 Hz); in CI a starved fake hardware sent a quarter of
    # that (54 used, and its live twin stalled 1.6 s).
    first = estimates[0]
    seen = [stamp for stamp in probe.cloud_stamps
            if stamp_seconds(first.header.stamp) <= stamp <= stamp_seconds(last.header.stamp)]
    assert last.frames_rejected == first.frames_rejected and last.frames - first.frames + 1 >= len(seen), \
        (f'{last.frames - first.frames + 1} frames used of the {len(seen)} the camera sent from the first '
         f'estimate on, {last.frames_rejected - first.frames_rejected} refused')
    # The residual is the camera's noise (1 mm, fake_hardware.yaml), not a misfit.
    assert 0.7e-3 < last.residual < 1.5e-3
    if injecting:
        assert last.clouds_rejected == sent == 12, \
            f'{sent} bad clouds sent before the forward phase ended, {last.clouds_rejected} counted'


def test_an_estimator_stalled_during_the_lift_fits_no_frame_whose_pose_was_lost(cell):  # noqa: F811
    """The estimator's process stopped (SIGSTOP) for 1.2 s in every 1.8 s of the forward phase.
    Its readers take what came meanwhile when it goes on, the newest ``depth`` of each topic:
    with 50 joint states (0.5 s) and 100 clouds (5 s), the clouds of a stall's first 0.7 s
    fell between joint states 0.7 s apart. Fitted at poses interpolated over that gap (up to
    12 mm off) they took the estimate 14.8 % low, the truth outside its range and the
    residual at the camera's noise, as under CI's load (-5.4 %). Now the joint states are
    kept as long as the clouds (joint_state_queue_depth), and a frame between joint states
    further apart is not fitted (in_fold_joint_state_gap): the estimate holds the truth."""
    import os
    import signal
    import time

    probe = cell.get(3.0e5)
    estimator = cell.processes.processes['material_estimator'].pid
    before = len(probe.estimates)
    stalls = []

    def until(feedbacks):
        forward = feedbacks and feedbacks[-1].phase == 'forward'
        if forward and (not stalls or time.monotonic() - stalls[-1] > 0.6):
            os.killpg(estimator, signal.SIGSTOP)
            try:
                time.sleep(1.2)  # the stall's length, not a wait for an event
            finally:
                os.killpg(estimator, signal.SIGCONT)
            stalls.append(time.monotonic())
        return past_forward(feedbacks)

    handle, _ = probe.fold_with_feedback(fold_goal(), until=until)
    handle.cancel_goal_async()
    probe.result(handle)
    estimates = probe.estimates[before:]
    # The forward phase lasts 12 s past the clamp (a 1 m strip, the firm bvp trajectory).
    assert len(stalls) >= 5, f'{len(stalls)} stalls before the forward phase ended'
    last = estimates[-1]
    # Which part of the forward phase the fitted frames came from, and how late they came:
    # a failure tells a twin lagging under load from frames fitted at a wrong pose or
    # on another category's table.
    print(f'\nstalled {len(stalls)} x 1.2 s: in-fold {last.eta:.4g} [{last.eta_min:.4g}, {last.eta_max:.4g}] '
          f'({100 * (last.eta / 3.0e5 - 1):+.1f} %), {last.frames} frames used, '
          f'{last.frames_rejected} rejected; table of eta_t {last.trajectory_eta_t:.3g}, samples '
          f'{estimates[0].sample}-{last.sample} (trajectories: {sorted({e.trajectory_eta_t for e in estimates})}), '
          f'largest lag {max(probe.estimate_lags[before:]):.2f} s, residual {1e3 * last.residual:.2f} mm')
    # The fold's own estimates (their frame count grows from its placement on), every fifth:
    # where a bias enters, and on which table, says which frames carried it.
    own = len(estimates) - 1
    while own > 0 and estimates[own - 1].frames < estimates[own].frames:
        own -= 1
    print('trail (sample: deviation, frames, table, rejected): ' + ', '.join(
        f'{e.sample}: {100 * (e.eta / 3.0e5 - 1):+.0f} %, {e.frames}, {e.trajectory_eta_t:.2g}, '
        f'{e.frames_rejected}' for e in estimates[own::5] + [last]))
    assert last.eta_min <= 3.0e5 <= last.eta_max
    assert last.trajectory_eta_t == FIRM
    # The residual is the camera's noise (1 mm, fake_hardware.yaml), not a misfit.
    assert 0.7e-3 < last.residual < 1.5e-3
