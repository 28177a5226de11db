"""The closed-loop cell of the in-fold and closed-loop tests over DDS
(test_in_fold_ros.py, test_closed_loop_ros.py): one cell at a time for a twin
material, a probe that folds and watches the in-fold estimates, and the fold
they send; the module fixture ``cell`` that both modules import.

The folds are the paper's 1 m strip on the firm category's bvp trajectory (a
fold's motion is 35 s).
"""

import pytest

from folding_cell.client import CellClient, spin_until, start_nodes

FIRM, PLIABLE = 1.0e5, 5.2e5
NODES = ('fake_hardware', 'folding_planner', 'material_estimator', 'folding_executor')
# The camera's noise and dropout drawn from a fixed seed: a failure can be replayed.
CAMERA_SEED = '7'


def build_in_fold_tables():
    """The estimator's tables for the 1 m strip, made in this session's cache before any
    node starts (the nodes inherit FOLDING_CELL_CACHE), so a fold never waits for them."""
    from folding_workcell.categories import load_default_categories
    from material_estimator.in_fold_session import table_etas
    from material_estimator.in_fold_table import trajectory_tables

    trajectory_tables(table_etas(load_default_categories()), 1.0)


@pytest.fixture(scope='module')
def cell():
    """The module's cells (:class:`Cell`), the in-fold tables built before the first."""
    build_in_fold_tables()
    cells = Cell()
    yield cells
    cells.stop()


class Cell:
    """One cell at a time, started for a twin material and stopped before the next."""

    def __init__(self):
        self.key, self.processes, self.probe = None, None, None

    def get(self, eta_m, length=1.0):
        import rclpy

        key = (eta_m, length)
        if key != self.key:
            self.stop()
            self.processes = start_nodes(*NODES, overrides={'fake_hardware': [
                ('eta_m', repr(float(eta_m))), ('strip_length', repr(float(length))),
                ('camera_seed', CAMERA_SEED)]})
            rclpy.init()
            self.probe = Probe()
            self.key = key
        return self.probe

    def stop(self):
        import rclpy

        if self.processes is None:
            return
        self.probe.destroy()
        rclpy.shutdown()
        exited = self.processes.exited()
        codes = self.processes.stop()
        self.processes = None
        assert not exited, f'a node stopped during the tests: {exited}'
        assert all(code == 0 for code in codes.values()), codes


class Probe(CellClient):
    """The fold client, the in-fold estimates, the stamps of the camera's clouds (a
    cloud's reader of its own, as the estimator's) and a publisher of clouds."""

    def __init__(self):
        from sensor_msgs.msg import PointCloud2

        from folding_interfaces.msg import InFoldEstimate

        super().__init__('closed_loop_probe')
        self.estimates, self.estimate_lags = [], []
        self.node.create_subscription(InFoldEstimate, '/material_estimator/in_fold_estimate',
                                      self.on_estimate, 50)
        self.cloud_stamps, self.cloud_lags = [], []
        # A fold's clouds held between spins: 40 s of the camera's 20 Hz.
        self.node.create_subscription(PointCloud2, '/strip_camera/points', self.on_cloud, 800)
        self.clouds = self.node.create_publisher(PointCloud2, '/strip_camera/points', 10)

    def lag(self, msg):
        """How long after its stamp ``msg`` came [s]."""
        from folding_executor.cell_io import stamp_seconds

        return self.node.get_clock().now().nanoseconds * 1e-9 - stamp_seconds(msg.header.stamp)

    def on_cloud(self, msg):
        from folding_executor.cell_io import stamp_seconds

        self.cloud_stamps.append(stamp_seconds(msg.header.stamp))
        self.cloud_lags.append(self.lag(msg))

    def on_estimate(self, msg):
        self.estimates.append(msg)
        self.estimate_lags.append(self.lag(msg))

    def camera_record(self, clouds, estimates):
        """What the camera and the estimator gave since ``len(cloud_stamps)`` was
        ``clouds`` and ``len(estimates)`` was ``estimates``: a failed closed-loop
        assertion says whether frames stopped coming or the estimator refused them."""
        import numpy as np

        from folding_executor.cell_io import stamp_seconds

        def gaps(stamps):
            if len(stamps) < 2:
                return 'no gap'
            k = int(np.argmax(np.diff(stamps)))
            return f'largest gap {stamps[k + 1] - stamps[k]:.2f} s, {stamps[k] - stamps[0]:.1f} s after the first'

        stamps = self.cloud_stamps[clouds:]
        fitted = self.estimates[estimates:]
        lags = self.cloud_lags[clouds:]
        text = (f'{len(stamps)} camera clouds ({gaps(stamps)}, ' + (f'largest lag {max(lags):.2f} s' if lags else '')
                + f'), {len(fitted)} in-fold estimates')
        if fitted:
            last = fitted[-1]
            text += (f' ({gaps([stamp_seconds(m.header.stamp) for m in fitted])}, largest lag '
                     f'{max(self.estimate_lags[estimates:]):.2f} s; frames rejected '
                     f'{last.frames_rejected}, clouds rejected {last.clouds_rejected})')
        return text

    def fold_with_feedback(self, goal, until=None, timeout=200):
        """Send ``goal``; ``(handle, feedbacks)`` once ``until(feedbacks)`` holds, or
        ``(status, result, feedbacks)`` when the fold ended (``until`` None)."""
        feedbacks = []
        from folding_cli.fold_client import send_goal

        handle = send_goal(self.node, self.client, goal, lambda m: feedbacks.append(m.feedback), timeout=30.0)
        assert handle.accepted
        if until is not None:
            spin_until(self.node, lambda: until(feedbacks), timeout, 'the awaited feedback')
            return handle, feedbacks
        status, result = self.result(handle, timeout)
        return status, result, feedbacks


def fold_goal(eta_t=FIRM, closed_loop=False, length=1.0):
    from folding_interfaces.action import ExecuteFold
    from folding_interfaces.msg import StripPlacement

    from folding_cli.fold_client import default_placement

    placement = default_placement()
    placement['length'] = length
    return ExecuteFold.Goal(strip=StripPlacement(**{k: float(v) for k, v in placement.items()}),
                            eta_t=eta_t, method='bvp', closed_loop=closed_loop)


def past_forward(feedbacks):
    return any(f.phase in ('backward_a', 'backward_b') for f in feedbacks)
