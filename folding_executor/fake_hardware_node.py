"""ROS node standing in for the two arms: a joint_trajectory_controller on mock
hardware (the logic is ``fake_hardware.FakeController``), and the strip's
digital twin (``strip_twin``).

Takes ``trajectory_msgs/JointTrajectory`` on ``/dual_arm_controller/joint_trajectory``,
publishes ``/joint_states`` at ``publish_rate`` and every change of the
controller's state on ``/dual_arm_controller/status`` (latched). A trajectory
starts at its ``header.stamp``, or when it arrives if that is zero; one that
arrives after its start runs from the first point still ahead (``fake_hardware``).

Twin: given the strip's placement on ``/folding_executor/strip`` (latched), the
grasp path executed by each trajectory is recorded (its joints are kept too: a placement
that comes after its trajectory started, or replaces the last fold's, gives the path from the
motion's start under the new placement); when the trajectory is done,
a strip of the true ``eta_m`` and ``strip_length`` is folded along it (eq. 9) and
the outcome is published, latched, on ``/fake_hardware/fold_outcome``
(``FoldOutcome``), the strip's shape at the touch on
``/fake_hardware/strip_marker`` (``visualization_msgs/Marker``, a topic the
recorder records by default). With ``friction_curvature`` the twin is a fabric
with internal friction (the bending law with hysteresis, issue 23): the outcome
is its fold, and its message gives the ideal elastic strip's beside it, so a fold
planned on the elastic model meets the mismatch a real cell meets. The strip
camera's strip stays elastic (below).

Strip camera: the same strip followed live along the executed poses
(``live_twin``, a thread of its own fed by the joint-state tick) and seen by a
calibrated side camera (``strip_camera``: point spacing, occlusion by the
gripper, dropout, noise), published as ``sensor_msgs/PointCloud2`` in the
``world`` frame on ``/strip_camera/points`` at ``camera_rate``, stamped with
the joint state whose pose it shows. ``camera_enabled`` switches it off and
on while running. It is the elastic strip of ``eta_m`` whatever the friction:
the estimator's in-fold tables are elastic, and a frictional strip followed live
(an incremental problem per frame, ``folding_planner.strip.incremental``) is not built.

Concurrency, so that ``/joint_states`` keeps its rate whatever else happens:
the joint states tick in a thread of their own (``tick_joint_states``, a
failure there is the node's, through its ``done`` future), not on an
executor's timer: a wake of rclpy 7.1's executor rebuilds its wait set, and
with the 100 Hz timer an idle fake hardware took 14.3 % of a core without a
strip and 14.8 % with one under the camera, in this thread 4.6 % and 7.0 %
(10 s each, this machine; ``make bench``'s idle row has the cell's). The node
spins in a single-threaded executor (``executor_threads`` 1), whose callbacks
are all short (a trajectory of hundreds of points is converted in
milliseconds); rclpy 7.1's MultiThreadedExecutor held the joint-state timer
back for up to a second whenever a message came in: a fold's trajectory
reached the controller 1.0-1.3 s after the executor sent it and no joint state
came meanwhile, which the executor read as stale joint states (CI and this
repository's runs, ``fold failed: /joint_states stale: none came in 1.01 s``;
reproduced with a 100 Hz timer and one incoming message every 2 s: 1.04 s
without a sample; single-threaded 12 ms). The callback groups stay, for a user
who spins the node in an executor of their own. The controller's state is
shared under a lock with the live twin's thread, and the twin's fold after the
motion runs in a worker process: seconds of Python numerics in a thread of this
process held the GIL for up to a second (measured: no joint state for 1.03 s on
a loaded machine).

Stop: ``destroy_node`` kills the twin's worker (a twin fold in progress has
nobody to publish to) and joins its pool (``library.stop_workers``). A pool shut
down without waiting was left to the interpreter's exit, whose ``_python_exit``
then wrote to the wake-up pipe that the pool's manager thread was closing: CI's
SIGTERM test of the cell printed "OSError: [Errno 9] Bad file descriptor" from
this node's exit. What the node publishes between rclpy's shutdown of the context
and ``destroy_node`` is dropped (``publish_while_up``).
"""

# First: malloc is configured before numpy and scipy start their threads (node_runner).
from folding_common.node_runner import run_node

import math
import threading
import time
from concurrent.futures import CancelledError
from concurrent.futures.process import BrokenProcessPool

import numpy as np
from geometry_msgs.msg import Point
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from rclpy.time import Time
from sensor_msgs.msg import JointState, PointCloud2
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker

from folding_common.errors import FoldingCellError
from folding_common.point_cloud import xyz_cloud
from folding_common.params import ParamSpec, change_at_runtime, declare_parameters
from folding_common.qos import LATCHED
from folding_workcell.cell import grasp_poses_of
from folding_workcell.cell import load_checked_cell
from folding_executor.fake_hardware import (
    FakeController, JointTrajectoryCommand, Status, TrajectoryRejected, limits_from_cell)
from folding_executor.live_twin import LiveTwin
from folding_workcell.placement import StripPlacement, assign_grasps
from folding_workcell.strip_camera import CameraModel
from folding_workcell.strip_twin import fold_plane_pose, fold_twin, strip_points_in_world
from folding_workcell.cell import JointLimits
from folding_interfaces.msg import ControllerStatus, FoldOutcome
from folding_interfaces.msg import StripPlacement as StripPlacementMsg
from folding_planner.library import start_workers, stop_workers
from folding_planner.strip.hysteresis import FRICTION_MAX

NODE_NAME = 'fake_hardware'

PARAMETERS = (
    ParamSpec('publish_rate', 100.0, 'rate of /joint_states [Hz]', min=50.0, max=1000.0),
    ParamSpec('cell_config', '', "the cell's YAML (joints, limits, home posture); empty: config/cell.yaml"),
    ParamSpec('limit_tolerance', 1e-3,
              'relative margin by which a trajectory may exceed a velocity or acceleration limit',
              min=0.0, max=0.5),
    ParamSpec('start_tolerance', 1e-3,
              'largest distance of a point at time 0 from the current position [rad]', min=0.0, max=0.5),
    ParamSpec('eta_m', 7.7e4, "the twin strip's true weight-to-stiffness ratio [1/m^3]", min=1e3, max=1e6),
    ParamSpec('friction_curvature', 0.0,
              "the twin strip's internal friction, the friction curvature kappa_f = M0 / B of its "
              'bending law [1/m] (planner README; Table 1 fabrics 5-54); 0: the ideal elastic strip',
              min=0.0, max=FRICTION_MAX),
    ParamSpec('strip_length', 1.0, "the twin strip's length [m]", min=0.1, max=2.0),
    ParamSpec('twin_samples', 400, 'poses of the executed grasp path the twin is folded along',
              min=20, max=5000),
    ParamSpec('grasp_tolerance', 2e-3,
              'how close to the flat edge the gripper must come for the twin to count it held [m]',
              min=1e-4, max=0.05),
    ParamSpec('speed_scale', 1.0,
              "speed override as on an industrial arm's teach pendant: trajectories run at this "
              'fraction of their timing (0 pauses them); settable while running', min=0.0, max=1.0),
    ParamSpec('camera_enabled', True,
              'publish the strip camera on /strip_camera/points; settable while running'),
    ParamSpec('camera_rate', 20.0, 'frames per second of the strip camera [Hz]', min=1.0, max=60.0),
    ParamSpec('camera_point_spacing', 0.005,
              'arc length between the profile points the camera resolves [m]', min=5e-4, max=0.05),
    ParamSpec('camera_noise', 0.001,
              "standard deviation of a point's position in the fold plane [m]", min=0.0, max=0.02),
    ParamSpec('camera_dropout', 0.05, 'probability that a point is lost', min=0.0, max=0.9),
    ParamSpec('camera_occlusion_radius', 0.05,
              'points of the strip this close to the grasp point are hidden by the gripper [m]',
              min=0.0, max=0.5),
    ParamSpec('camera_seed', 0, "seed of the camera's noise and dropout; 0: a new one every start",
              min=0, max=2 ** 31 - 1),
)

RUNTIME_PARAMETERS = ('speed_scale', 'camera_enabled')


def outcome_message(twin, friction):
    """The fold outcome's text: the displacement, and with friction the elastic strip's."""
    text = (f'displacement {1e3 * twin.displacement:.2f} mm' if twin.touched
            else 'the upper layer never touched the lower one')
    if friction:
        elastic = 'never touched' if twin.elastic is None else f'{1e3 * twin.elastic:.2f} mm'
        text += f' with internal friction kappa_f = {friction:g} 1/m (the ideal elastic strip: {elastic})'
    return text


def trajectory_command(msg):
    """A ``JointTrajectory`` message as a :class:`JointTrajectoryCommand`."""
    points = msg.points
    if not points:
        return JointTrajectoryCommand(tuple(msg.joint_names), np.zeros(0),
                                      np.zeros((0, len(msg.joint_names))))
    fields = {}
    for name in ('positions', 'velocities', 'accelerations'):
        lengths = {len(getattr(point, name)) for point in points}
        if name != 'positions' and lengths == {0}:
            fields[name] = None
            continue
        if len(lengths) > 1:
            raise TrajectoryRejected(f'{name}: some points have {min(lengths)} values, others {max(lengths)}')
        # The fields are array.array('d'): numpy reads their buffers, no float objects made.
        fields[name] = np.array([getattr(point, name) for point in points], dtype=float).reshape(
            len(points), -1)
    times = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in points])
    return JointTrajectoryCommand(tuple(msg.joint_names), times, **fields)


class FakeHardwareNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        # run_node spins it single-threaded (module docstring, Concurrency).
        self.executor_threads = 1
        self.params = declare_parameters(self, PARAMETERS)
        self.config, self.cell = load_checked_cell(self.params['cell_config'] or None)
        cell = self.cell
        limits = limits_from_cell(
            cell, JointLimits.from_config(self.config['joint_limits'], cell.joint_names),
            self.params['limit_tolerance'], self.params['start_tolerance'])
        self.controller = FakeController(cell.joint_names, limits, cell.home)
        self.controller.speed_scale = self.params['speed_scale']
        self.fk_data = cell.model.createData()
        self.placement = None
        self.holding_arm = None
        self.recorded = None
        # The joints of the motion's samples: the placement and the trajectory come on
        # topics of their own, with no order between them, so a fold's placement may come
        # after its first samples (none yet, or the last fold's).
        self.motion = []
        # The controller, the placement and the recorded path, shared by the timer and
        # the subscriptions.
        self.lock = threading.Lock()
        # The worker starts and imports the simulation now, not after the first fold.
        self.twin_pool = start_workers(1, 'folding_planner.simulation')
        self.outcome_pub = self.create_publisher(FoldOutcome, '~/fold_outcome', LATCHED)
        self.marker_pub = self.create_publisher(Marker, '~/strip_marker', LATCHED)
        commands = MutuallyExclusiveCallbackGroup()
        self.create_subscription(StripPlacementMsg, '/folding_executor/strip', self.on_placement,
                                 LATCHED, callback_group=commands)
        self.joint_state_pub = self.create_publisher(JointState, '/joint_states', 10)
        self.status_pub = self.create_publisher(ControllerStatus, '/dual_arm_controller/status', LATCHED)
        self.create_subscription(JointTrajectory, '/dual_arm_controller/joint_trajectory',
                                 self.on_trajectory, 10, callback_group=commands)
        self.publish_status(self.controller.status)
        self.add_on_set_parameters_callback(lambda parameters: change_at_runtime(
            parameters, RUNTIME_PARAMETERS, NODE_NAME, self.params, self.apply_parameter))
        self.cloud_pub = self.create_publisher(PointCloud2, '/strip_camera/points', 10)
        rotation_length = self.config['timing']['rotation_length']
        self.live_twin = LiveTwin(
            self.params['eta_m'], self.params['strip_length'],
            CameraModel(point_spacing=self.params['camera_point_spacing'],
                        occlusion_radius=self.params['camera_occlusion_radius'],
                        dropout=self.params['camera_dropout'], noise=self.params['camera_noise']),
            self.params['camera_rate'], cell.world_from_table, self.publish_cloud,
            self.get_logger().warning, self.params['grasp_tolerance'],
            self.params['grasp_tolerance'] / rotation_length, seed=self.params['camera_seed'] or None)
        self.live_twin.enabled = self.params['camera_enabled']
        self.live_twin.start()
        # Completed with the joint-state thread's failure (run_node: the node's failure).
        self.done = Future()
        self.ticking = threading.Event()
        self.ticks = threading.Thread(target=self.tick_joint_states, name='joint_states', daemon=True)
        self.ticks.start()

    def tick_joint_states(self):
        """``publish_joint_states`` at ``publish_rate`` until the node is destroyed (module
        docstring, Concurrency); after a hold-up the next tick comes at once, not a burst."""
        period = 1.0 / self.params['publish_rate']
        deadline = time.monotonic()
        try:
            while not self.ticking.wait(max(0.0, deadline - time.monotonic())):
                deadline = max(deadline + period, time.monotonic())
                self.publish_joint_states()
        except Exception as exc:  # the node's failure, raised by run_node
            self.done.set_exception(exc)

    def publish_while_up(self, publisher, msg):
        """``publisher.publish(msg)``, or nothing once the context is shut down.

        rclpy's signal handler shuts the context down from its own thread while the
        live twin's thread and the executor's callbacks still run (until destroy_node):
        a message published in between raises RCLError ("publisher's context is
        invalid"), and has nobody to go to. A joint-state tick that met it printed "The
        following exception was never retrieved" at the node's stop. With the context
        up it is a failure."""
        try:
            publisher.publish(msg)
        except RuntimeError:
            if self.context.ok():
                raise

    def publish_cloud(self, points, stamp):
        self.publish_while_up(self.cloud_pub, xyz_cloud(points, 'world', stamp))

    def destroy_node(self):
        self.ticking.set()
        self.ticks.join(timeout=5.0)
        self.live_twin.stop()
        stop_workers(self.twin_pool, kill=True)
        super().destroy_node()

    def apply_parameter(self, name, value):
        if name == 'camera_enabled':
            self.live_twin.enabled = bool(value)
            self.get_logger().info(f'strip camera {"on" if value else "off"}')
        else:
            with self.lock:
                self.controller.speed_scale = float(value)
            self.get_logger().info(f'speed override now {value:g}')

    def publish_status(self, status, stamp=None):
        if status.state == 'rejected':
            self.get_logger().warning(f'trajectory rejected: {status.message}')
        else:
            self.get_logger().info(f'{status.state}: {status.message}')
        stamp = stamp or self.get_clock().now()
        self.publish_while_up(self.status_pub, ControllerStatus(
            stamp=stamp.to_msg(), state=status.state, message=status.message))

    def publish_joint_states(self):
        # One clock reading for the sample and its stamp: the executor
        # compares the stamp with the plan's timing (its path tolerance).
        with self.lock:
            stamp = self.get_clock().now()
            (position, velocity, _), change = self.controller.sample(stamp.nanoseconds * 1e-9)
            msg = JointState()
            msg.header.stamp = stamp.to_msg()
            msg.name = list(self.controller.joint_names)
            msg.position = position.tolist()
            msg.velocity = velocity.tolist()
            self.publish_while_up(self.joint_state_pub, msg)
            if self.recorded is not None:
                self.motion.append(np.array(position))
            if self.placement is not None:
                pose = self.grasp_pose(position)
                self.live_twin.offer(msg.header.stamp, pose)
                if self.recorded is not None:
                    self.recorded.append(pose)
            if change is None:
                return
            self.publish_status(change, stamp)
            if change.state == 'done' and self.recorded:
                self.fold_twin(self.recorded, self.placement)
            self.recorded, self.motion = None, []

    def grasp_pose(self, position):
        """The fold-plane pose of the holding arm's grasp frame (the lock held)."""
        grasp = grasp_poses_of(self.cell, position, self.fk_data)[self.holding_arm]
        return fold_plane_pose(self.cell.world_from_table, self.placement, grasp)

    def on_placement(self, msg):
        placement = StripPlacement(msg.x, msg.y, msg.yaw, msg.length, msg.width)
        placement_config = self.config['placement']
        arm = assign_grasps(placement, self.cell, placement_config['two_arm_width'],
                            placement_config['single_arm'])[0].arm
        with self.lock:
            self.placement, self.holding_arm = placement, arm
            if self.recorded is not None:
                # The fold began before its placement arrived: its path starts at its start.
                self.recorded = [self.grasp_pose(position) for position in self.motion]
            path = list(self.recorded or ())
        self.live_twin.place(placement, path)

    def fold_twin(self, recorded, placement):
        """Fold the twin along the recorded grasp path in the worker process; the outcome
        is published when it is done."""
        future = self.twin_pool.submit(
            fold_twin, recorded, self.params['strip_length'], self.params['eta_m'],
            self.params['twin_samples'], self.config['timing']['rotation_length'],
            self.params['grasp_tolerance'], self.params['friction_curvature'])
        future.add_done_callback(lambda done: self.publish_outcome(done, placement))

    def publish_outcome(self, future, placement):
        """The outcome of a twin fold (in the pool's thread, or at once when done)."""
        outcome = FoldOutcome(valid=False, eta_m=self.params['eta_m'], displacement=math.nan)
        try:
            twin = future.result()
        except (CancelledError, BrokenProcessPool):
            return  # the node is stopping
        except FoldingCellError as reason:
            outcome.message = f'the twin could not fold: {reason}'
        except Exception as reason:  # a numerical library's failure: the fold still ends with an outcome
            outcome.message = f'the twin could not fold: {type(reason).__name__}: {reason}'
        else:
            outcome.valid = twin.touched
            outcome.displacement = twin.displacement
            outcome.message = outcome_message(twin, self.params['friction_curvature'])
            self.publish_strip(placement, twin.x, twin.y)
        if not self.context.ok():
            return
        outcome.stamp = self.get_clock().now().to_msg()
        self.get_logger().info(f'fold outcome: {outcome.message}')
        self.outcome_pub.publish(outcome)

    def publish_strip(self, placement, x, y):
        marker = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns='strip')
        marker.header.frame_id = 'world'
        marker.header.stamp = self.get_clock().now().to_msg()
        marker.pose.orientation.w = 1.0
        marker.scale.x = min(placement.width, 0.05)
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = 0.2, 0.3, 0.8, 1.0
        points = strip_points_in_world(self.cell.world_from_table, placement, x, y)
        marker.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
        self.marker_pub.publish(marker)

    def on_trajectory(self, msg):
        # An accepted trajectory's status is stamped with the time it started: the
        # origin of its time_from_start for anyone following it; a rejection with
        # the time it came.
        try:
            command = trajectory_command(msg)
        except TrajectoryRejected as reason:
            command, status = None, Status('rejected', str(reason))
        start = Time.from_msg(msg.header.stamp)
        with self.lock:
            now = self.get_clock().now()
            if not (start.nanoseconds and start < now):
                start = now
            if command is not None:
                try:
                    status = self.controller.command(command, now.nanoseconds * 1e-9, start.nanoseconds * 1e-9)
                except TrajectoryRejected as reason:
                    status = Status('rejected', str(reason))
            stamp = start if status.state == 'executing' else now
            if status.state == 'executing':
                # A trajectory that replaces a running one (a re-planned fold)
                # continues the executed path; one that starts from rest begins it.
                if self.recorded is None:
                    self.recorded = []
            elif status.state != 'rejected':
                self.recorded, self.motion = None, []
            self.publish_status(status, stamp)


def main(argv=None):
    return run_node(FakeHardwareNode, NODE_NAME, PARAMETERS, argv)
