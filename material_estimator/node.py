"""ROS node of the estimator: ``/material_estimator/estimate``
(folding_interfaces/srv/EstimateMaterial).

The node converts messages and calls :mod:`material_estimator.estimate`. Every
answer is also published, latched, on ``~/estimate_result`` so that a fold's
bag holds the estimate it was planned from.

In-fold estimate (``in_fold_session``, ``in_fold_fit``): from the strip camera's
``sensor_msgs/PointCloud2`` (``camera_topic``), ``/joint_states`` and the strip
placement the executor latches on ``/folding_executor/strip``, the eta that fits
the strip's profile at the gripper's pose, published on ``~/in_fold_estimate``
(``InFoldEstimate``) for every frame used. The tables of the categories'
trajectories are loaded or built in the background (``default_length`` at
start with ``warm_up``, another length when a strip of it is placed). Without
a camera nothing is published and everything else is as before. A cloud that
cannot be read, holds no finite point or is in another frame than
``camera_frame`` is ignored with a counted warning.

The answers are sent by a :class:`folding_common.responses.ResponseDelivery`:
every one reaches the client that asked, also one whose response reader matches
late; the request queue is deeper than the services default of 10, so a burst
of requests is queued, not dropped.
"""

# First: malloc is configured before numpy and scipy start their threads (node_runner).
from folding_common.node_runner import run_node

import math
import threading
import time

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2

from folding_common.errors import FoldingCellError
from folding_common.params import ParamSpec, declare_parameters
from folding_common.polled_subscription import PolledSubscription
from folding_common.point_cloud import read_xyz
from folding_common.qos import LATCHED, service_qos
from folding_common.responses import (
    RESPONSE_PARAMETERS, create_delivering_service, delivery_settings)
from folding_planner.fabric_kinds import kind_names
from folding_workcell.cell import load_checked_cell
from folding_workcell.placement import StripPlacement
from folding_interfaces.msg import InFoldEstimate, MaterialEstimate
from folding_interfaces.msg import StripPlacement as StripPlacementMsg
from folding_interfaces.srv import EstimateMaterial
from material_estimator.cantilever_reading import DEFAULT_ANGLE_UNCERTAINTY, DEFAULT_OVERHANG_UNCERTAINTY
from folding_workcell.categories import load_categories, load_default_categories
from material_estimator.estimate import estimate_material, estimate_material_cantilever, with_friction
from material_estimator.free_fold import height_curve
from material_estimator.in_fold_fit import FrameRejected
from material_estimator.in_fold_session import InFoldSession, table_etas
from material_estimator.in_fold_table import trajectory_tables

NODE_NAME = 'material_estimator'

# Longest wait of a camera frame for the joint state of its stamp [s]: the
# frame's own callback group waits, nothing else does.
JOINT_STATE_WAIT = 0.1

PARAMETERS = (
    ParamSpec('default_length', 1.0, 'strip length assumed when a request gives 0 [m]',
              min=0.1, max=2.0),
    ParamSpec('default_uncertainty', 0.0005, 'h_m uncertainty assumed when a request gives 0 [m]',
              min=0.0, max=0.01),
    ParamSpec('default_angle_uncertainty', DEFAULT_ANGLE_UNCERTAINTY,
              'cantilever chord angle uncertainty assumed when a request gives 0 [rad] (0.5 deg)',
              min=0.0, max=0.2),
    ParamSpec('default_overhang_uncertainty', DEFAULT_OVERHANG_UNCERTAINTY,
              'cantilever overhang uncertainty assumed when a request gives 0 [m]', min=0.0, max=0.05),
    ParamSpec('categories_file', '', 'category YAML; empty = config/categories.yaml'),
    ParamSpec('warm_up', True, 'compute the h_m(eta) curve and the in-fold tables of default_length '
              'at start so the first answers are fast'),
    ParamSpec('cell_config', '', "the cell's YAML (for the gripper's pose); empty: config/cell.yaml"),
    ParamSpec('camera_topic', '/strip_camera/points', 'the strip camera (sensor_msgs/PointCloud2)'),
    ParamSpec('camera_queue_depth', 100,
              'clouds held while the estimator is busy: every frame of the forward phase is a '
              'measurement of the fit, and a loaded machine stalls it for seconds '
              "(100: 5 s of the camera's 20 Hz)", min=1, max=10000),
    ParamSpec('camera_frame', 'world', 'the frame the camera publishes in; clouds in others are ignored'),
    ParamSpec('camera_noise', 0.001, "the camera's standard deviation of a profile point [m]",
              min=1e-5, max=0.05),
    ParamSpec('in_fold_systematic', 0.01,
              "the in-fold table's systematic error, a standard deviation in log eta", min=0.0, max=1.0),
    ParamSpec('in_fold_pose_tolerance', 0.001,
              "frames are used while the gripper is this close to a category's trajectory [m]",
              min=1e-5, max=0.05),
    ParamSpec('in_fold_outlier_distance', 0.02,
              'camera points further than this from the fitted profile are not the strip [m]',
              min=1e-3, max=0.5),
    ParamSpec('in_fold_plane_tolerance', 0.3,
              'camera points further than this off the fold plane are not the strip [m]',
              min=1e-3, max=2.0),
    ParamSpec('in_fold_joint_state_gap', 0.025,
              'frames whose two joint states around their stamp are further apart are not used: '
              "joint states were lost and the gripper's pose between them is not known to the "
              "hundredths of a millimetre the fit needs (0.025: one lost message of 100 Hz; joint "
              'states slower than 40 Hz need about 2.5 of their periods) [s]',
              min=1e-3, max=1.0),
    ParamSpec('joint_state_queue_depth', 500,
              'joint states held between camera frames and while the estimator is busy, as long '
              'as its clouds (500: 5 s of 100 Hz): a stall that overflows this queue loses the '
              'poses of queued frames', min=10, max=100000),
    ParamSpec('request_queue_depth', 256,
              'requests queued before DDS drops any (services default to 10)', min=10, max=10000),
) + RESPONSE_PARAMETERS


def request_error(request):
    """Why a request cannot be answered, or None (checked before any computation)."""
    method = request.method or 'free_fold'
    if method not in ('free_fold', 'cantilever'):
        return f'unknown method "{request.method}" (use "free_fold" or "cantilever")'
    numbers = {'h_m': request.h_m, 'uncertainty': request.uncertainty, 'length': request.length,
               'overhang': request.overhang, 'angle': request.angle,
               'angle_uncertainty': request.angle_uncertainty,
               'overhang_uncertainty': request.overhang_uncertainty}
    for name, value in numbers.items():
        if not math.isfinite(value):
            return f'{name} must be finite (got {value})'
    defaulted = ('uncertainty', 'length', 'angle_uncertainty', 'overhang_uncertainty')
    negative = [name for name in defaulted if numbers[name] < 0]
    if negative:
        return f'{" and ".join(negative)} must not be negative (0 means the default)'
    if method == 'free_fold' and request.h_m <= 0:
        return f'h_m must be a positive height in metres (got {request.h_m})'
    if method == 'cantilever' and (request.overhang <= 0 or request.angle <= 0):
        return 'a cantilever estimate needs overhang > 0 [m] and angle > 0 [rad]'
    if method == 'cantilever' and request.fabric_kind:
        return 'fabric_kind (eta with friction) is for a free fold reading, not a cantilever test'
    if request.fabric_kind and request.fabric_kind not in kind_names():
        return (f'no published KES values for the fabric kind "{request.fabric_kind}" '
                f'(kinds: {", ".join(kind_names())})')
    return None


class EstimatorNode(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        self.params = declare_parameters(self, PARAMETERS)
        path = self.params['categories_file']
        self.categories = load_categories(path) if path else load_default_categories()
        self.curve_lock = threading.Lock()
        # Latched, as the planner's plan_result: the answer comes at a fold's start.
        self.result_pub = self.create_publisher(MaterialEstimate, '~/estimate_result', LATCHED)
        self.service = create_delivering_service(
            self, EstimateMaterial, '~/estimate', self.on_estimate,
            qos_profile=service_qos(self.params['request_queue_depth']),
            callback_group=ReentrantCallbackGroup(), **delivery_settings(self.params))
        config, cell = load_checked_cell(self.params['cell_config'] or None)
        self.in_fold = InFoldSession(cell, config, self.categories, dict(
            noise=self.params['camera_noise'], systematic=self.params['in_fold_systematic'],
            pose_tolerance=self.params['in_fold_pose_tolerance'],
            outlier_distance=self.params['in_fold_outlier_distance']),
            self.params['in_fold_plane_tolerance'], self.params['in_fold_joint_state_gap'])
        self.tables_building = set()
        self.clouds_rejected = 0
        self.in_fold_pub = self.create_publisher(InFoldEstimate, '~/in_fold_estimate', 10)
        # The joint states are read at a camera frame's stamp only: their reader keeps
        # the newest joint_state_queue_depth, and each frame takes what came since
        # (take_joint_states). A callback for each of the 100 per second, frame or
        # none, kept an idle estimator at 15 % of a core.
        self.joint_states = PolledSubscription(self, f'{NODE_NAME}_joint_states', JointState,
                                               '/joint_states', self.params['joint_state_queue_depth'])
        self.create_subscription(StripPlacementMsg, '/folding_executor/strip', self.on_placement,
                                 LATCHED, callback_group=MutuallyExclusiveCallbackGroup())
        # A frame takes milliseconds: a group of its own, so joint states keep coming.
        self.create_subscription(PointCloud2, self.params['camera_topic'], self.on_cloud,
                                 self.params['camera_queue_depth'],
                                 callback_group=MutuallyExclusiveCallbackGroup())
        if self.params['warm_up']:
            threading.Thread(target=self.warm_up, daemon=True).start()

    def warm_up(self):
        with self.curve_lock:
            height_curve(self.params['default_length'])
        self.get_logger().info('h_m(eta) curve ready')
        self.build_tables(self.params['default_length'])

    def build_tables(self, length):
        """The in-fold tables of the categories' trajectories for ``length`` (disk cache or built)."""
        key = round(length, 6)
        if key in self.tables_building:
            return
        self.tables_building.add(key)
        try:
            tables = trajectory_tables(table_etas(self.categories), length)
        except FoldingCellError as reason:
            self.get_logger().warning(f'in-fold tables for a {length:g} m strip: {reason}')
            return
        self.in_fold.add_tables(length, tables)
        self.get_logger().info(f'in-fold tables ready for a {length:g} m strip '
                               f'({len(tables)} trajectories)')

    def take_joint_states(self):
        """Hand the joint states that came since the last frame to the in-fold session,
        oldest first (the camera frames' callback group only)."""
        for msg in self.joint_states.take():
            self.on_joint_state(msg)

    def on_joint_state(self, msg):
        names = self.in_fold.cell.joint_names
        index = {name: k for k, name in enumerate(msg.name)}
        if len(msg.position) != len(msg.name) or not all(name in index for name in names):
            return
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.in_fold.joint_state(stamp, [msg.position[index[name]] for name in names])

    def on_placement(self, msg):
        placement = StripPlacement(msg.x, msg.y, msg.yaw, msg.length, msg.width)
        try:
            self.in_fold.place(placement, self.get_clock().now().nanoseconds * 1e-9)
        except FoldingCellError as reason:
            self.get_logger().warning(f'strip placement ignored: {reason}')
            return
        if round(placement.length, 6) not in self.in_fold.tables:
            threading.Thread(target=self.build_tables, args=(placement.length,), daemon=True).start()

    def reject_cloud(self, reason):
        self.clouds_rejected += 1
        self.get_logger().warning(f'strip camera cloud ignored ({self.clouds_rejected} so far): {reason}',
                                  throttle_duration_sec=1.0)

    def on_cloud(self, msg):
        if msg.header.frame_id != self.params['camera_frame']:
            self.reject_cloud(f'frame "{msg.header.frame_id}", expected "{self.params["camera_frame"]}"')
            return
        try:
            points = read_xyz(msg)
        except FoldingCellError as reason:
            self.reject_cloud(str(reason))
            return
        points = points[np.all(np.isfinite(points), axis=1)]
        if len(points) == 0:
            self.reject_cloud('no finite point')
            return
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        # The frame's joint state may still be on its way (another topic): wait for it.
        deadline = time.monotonic() + JOINT_STATE_WAIT
        self.take_joint_states()
        while not self.in_fold.has_joint_state(stamp) and time.monotonic() < deadline:
            time.sleep(0.002)
            self.take_joint_states()
        try:
            estimate, category, pose = self.in_fold.frame(stamp, points)
        except FrameRejected as reason:
            self.get_logger().debug(f'camera frame not used: {reason}')
            return
        self.in_fold_pub.publish(InFoldEstimate(
            header=msg.header, eta=estimate.eta, eta_min=estimate.eta_min, eta_max=estimate.eta_max,
            residual=estimate.residual, frames=estimate.frames, points=estimate.points,
            points_in_frame=estimate.points_in_frame, trajectory_eta_t=estimate.trajectory_eta_t,
            sample=estimate.sample, gripper_height=float(pose[1]), at_grid_edge=estimate.at_grid_edge,
            category=category.name if category else '', category_eta_t=category.eta_t if category else 0.0,
            frames_rejected=self.in_fold.frames_rejected, clouds_rejected=self.clouds_rejected))

    def on_estimate(self, request, response):
        problem = request_error(request)
        if problem:
            response.success, response.message = False, problem
            return response
        try:
            if (request.method or 'free_fold') == 'free_fold':
                with self.curve_lock:
                    found = estimate_material(
                        request.h_m, request.length or self.params['default_length'],
                        request.uncertainty or self.params['default_uncertainty'],
                        self.categories)
                if request.fabric_kind:
                    found = with_friction(found, request.fabric_kind)
            else:
                found = estimate_material_cantilever(
                    request.overhang, request.angle,
                    request.angle_uncertainty or self.params['default_angle_uncertainty'],
                    request.overhang_uncertainty or self.params['default_overhang_uncertainty'],
                    self.categories)
        except FoldingCellError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.estimate = MaterialEstimate(
            method=found.method, h_m=found.h_m, length=found.length, eta_m=found.eta_m,
            eta_m_min=found.eta_m_min, eta_m_max=found.eta_m_max,
            bending_length=found.bending_length, category=found.category, eta_t=found.eta_t,
            uncertainty=found.uncertainty, angle=found.angle,
            angle_uncertainty=found.angle_uncertainty,
            overhang_uncertainty=found.overhang_uncertainty, note=found.note,
            friction_kind=found.friction_kind, friction_curvature=found.friction_curvature,
            friction_curvature_min=found.friction_curvature_min,
            friction_curvature_max=found.friction_curvature_max,
            eta_m_friction=found.eta_m_friction, eta_m_friction_min=found.eta_m_friction_min,
            eta_m_friction_max=found.eta_m_friction_max, friction_source=found.friction_source)
        response.success = True
        response.message = (f'eta_m = {found.eta_m:.3g} 1/m^3 in [{found.eta_m_min:.3g}, '
                            f'{found.eta_m_max:.3g}], '
                            + (f'category {found.category} (eta_t = {found.eta_t:.3g})'
                               if found.category else f'no category: {found.note}')
                            + (f'; with {found.friction_kind}\'s friction {found.friction_curvature:.3g} 1/m: '
                               f'eta = {found.eta_m_friction:.3g} in [{found.eta_m_friction_min:.3g}, '
                               f'{found.eta_m_friction_max:.3g}]' if found.friction_kind else ''))
        self.result_pub.publish(response.estimate)
        return response

    def destroy_node(self):
        self.service.delivery.close()
        self.joint_states.destroy()
        super().destroy_node()


def main(argv=None):
    return run_node(EstimatorNode, NODE_NAME, PARAMETERS, argv)
