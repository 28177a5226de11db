"""ROS node of the executor: the ``/folding_executor/execute_fold`` action
(folding_interfaces/action/ExecuteFold).

The node is the fold's ROS wiring, as ros2/examples' minimal action server:
its parameters, the action server (one goal at a time, claimed at acceptance),
the subscriptions to ``/joint_states``, ``/dual_arm_controller/status``,
``/fake_hardware/fold_outcome`` and ``/material_estimator/in_fold_estimate``,
the publishers of ``/dual_arm_controller/joint_trajectory``,
``/folding_executor/strip`` and ``/robot_description`` (the cell's URDF, once,
latched) and the clients of ``/material_estimator/estimate`` and
``/folding_planner/plan``. What a goal does is in ROS-free modules the node
hands its wiring to (``cell_io.CellIO``): ``fold_goal`` (the steps of a fold,
its feedback and result), ``joint_states`` (the newest joint state and the rest
posture a fold starts from), ``motion_monitor`` (following the motion until the
controller is done), ``closed_loop_watch`` (the in-fold estimates and the
re-plan of a running fold) and ``fold_bag`` (one bag per fold with
``record_bags``).
"""

# First: malloc is configured before numpy and scipy start their threads (node_runner).
from folding_common.node_runner import run_node

import threading
from dataclasses import replace

from rclpy.action import CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from folding_common.errors import FoldingCellError
from folding_common.params import ParamSpec, change_at_runtime, declare_parameters
from folding_common.polled_subscription import PolledSubscription
from folding_common.qos import LATCHED
from folding_common.responses import DeliveringActionServer
from folding_executor.cell_io import CellIO, stamp_seconds
from folding_executor.fold_bag import FoldBag
from folding_executor.fold_goal import FoldGoals
from folding_executor.joint_states import JointStates
from folding_executor.message_log import MessageLog
from folding_executor.motion_monitor import MonitorSettings, MotionMonitor
from folding_executor.running_clock import RunningClock
from folding_executor.splice import splice_settings
from folding_interfaces.action import ExecuteFold
from folding_interfaces.msg import ControllerStatus, FoldOutcome, InFoldEstimate
from folding_interfaces.msg import StripPlacement as StripPlacementMsg
from folding_interfaces.srv import EstimateMaterial, PlanFold
from folding_recorder.config import load_recorder_config, recorder_kwargs
from folding_recorder.recorder import FoldRecorder
from folding_workcell.categories import load_categories, load_default_categories
from folding_workcell.cell import load_checked_cell

NODE_NAME = 'folding_executor'

PARAMETERS = (
    ParamSpec('joint_state_timeout', 1.0,
              'abort a fold when /joint_states has been silent this long while the executor watched '
              '(running_clock) [s]', min=0.05, max=60.0),
    ParamSpec('cell_config', '', "the cell's YAML (model, limits, placement); empty: config/cell.yaml"),
    ParamSpec('service_timeout', 300.0,
              'longest wait for the estimator or the planner (a new BVP plan takes minutes) [s]',
              min=1.0, max=3600.0),
    ParamSpec('execution_margin', 5.0,
              'abort when the controller is not done this long after the planned duration [s]',
              min=0.1, max=600.0),
    ParamSpec('monitor_rate', 20.0, 'rate of feedback and checks during the motion [Hz]',
              min=1.0, max=200.0),
    ParamSpec('outcome_timeout', 120.0,
              'longest wait after the motion for the fold outcome of the (fake) hardware; 0: none [s]',
              min=0.0, max=3600.0),
    ParamSpec('service_wait', 10.0,
              'a fold fails when the estimator or planner service, or the first /joint_states, is not '
              'found within this (discovery of a node that has just started takes up to 6 s on a '
              'loaded machine) [s]',
              min=0.1, max=60.0),
    ParamSpec('result_keep', 60.0,
              'how long the result of a finished fold is kept for a client that asks for it [s]',
              min=1.0, max=3600.0),
    ParamSpec('path_tolerance', 0.05,
              'abort when a measured joint is further than this from the planned trajectory at '
              'the same time [rad]', min=1e-4, max=3.2),
    ParamSpec('record_bags', False, 'record every fold in one MCAP bag (topics of config/recorder.yaml)'),
    ParamSpec('bag_outcome_wait', 10.0,
              'longest wait, before a recorded fold\'s bag is closed, for the bag to hold the fold '
              'outcome the executor received [s]', min=0.1, max=120.0),
    ParamSpec('bag_dir', '', 'where the bags go; empty: ~/.local/share/folding_cell/bags'),
    ParamSpec('closed_loop', False,
              'fold every goal closed loop (re-plan from the in-fold estimate), not only those asking'),
    ParamSpec('categories_file', '', "the estimator's category YAML; empty: config/categories.yaml"),
    ParamSpec('in_fold_timeout', 2.0,
              'closed loop: without an in-fold estimate this long in the forward phase, fold open '
              'loop with a warning [s]', min=0.1, max=60.0),
    ParamSpec('min_in_fold_frames', 10, 'closed loop: camera frames an estimate must rest on to re-plan',
              min=1, max=10000),
    ParamSpec('max_replans', 3, 'closed loop: re-plans of one fold at most', min=0, max=10),
    ParamSpec('splice_duration', 0.5,
              'shortest transition from the running trajectory onto the re-planned one [s]',
              min=0.05, max=10.0),
    ParamSpec('splice_lead', 0.15,
              'the transition starts this long after the decision (re-plan and transport) [s]',
              min=0.02, max=5.0),
)

# What an operator may change while the node runs (ros2 param set); the others
# are read at start.
RUNTIME_PARAMETERS = ('splice_lead',)

# The executor's timeouts count the time its watching loops ran (running_clock):
# a loop ticks every monitor period plus its work, and a gap between two ticks
# counts this many periods at most. A longer one is a stall of the executor (a
# re-plan's 35-130 ms also count less: the subscriptions ran meanwhile).
WATCH_STEP_PERIODS = 2

# The watch needs the newest joint state, not every one: best effort, as ROS's
# sensor data profile. A reliable reader that lost samples (its process stopped,
# its socket full) holds every later sample until the writer's repair: after the
# executor resumed from a 1.5 s stop it received no joint state for 1.7 s while
# the controller published at 100 Hz, and aborted the fold as stale.
JOINT_STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)

OUTCOME_TOPIC = '/fake_hardware/fold_outcome'


def service_owner(service_name):
    """The node a service of the cell belongs to: ``/folding_planner/plan`` -> ``folding_planner``."""
    return service_name.strip('/').split('/')[0]


def joint_trajectory_msg(joint_names, trajectory, start=None):
    """The timed trajectory as a ``JointTrajectory`` whose time 0 is ``start``
    [s] (header.stamp; None: 0, start on arrival). Its first sample, the current
    state, is left out: the controller starts from its own current state."""
    msg = JointTrajectory(joint_names=list(joint_names))
    if start is not None:
        msg.header.stamp = Time(nanoseconds=round(start * 1e9)).to_msg()
    for t, q, qd, qdd in zip(trajectory.time[1:], trajectory.q[1:], trajectory.qd[1:], trajectory.qdd[1:]):
        msg.points.append(JointTrajectoryPoint(
            positions=q.tolist(), velocities=qd.tolist(), accelerations=qdd.tolist(),
            time_from_start=Duration(nanoseconds=round(t * 1e9)).to_msg()))
    return msg


class ExecutorNode(Node):
    """The executor's parameters, topics, services and action (module docstring)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.params = declare_parameters(self, PARAMETERS)
        self.config, self.cell = load_checked_cell(self.params['cell_config'] or None)
        path = self.params['categories_file']
        categories = load_categories(path) if path else load_default_categories()
        self.splice_settings = splice_settings(self.cell, self.config, self.params['splice_duration'],
                                               self.params['splice_lead'])
        self.busy = threading.Lock()
        self.recorder = self.make_recorder() if self.params['record_bags'] else None
        # The recorder's callbacks need a thread of their own while a fold blocks one.
        self.executor_threads = 5 if self.recorder is not None else 4
        self.statuses = MessageLog()
        self.outcomes = MessageLog()
        in_fold = MessageLog()
        self.trajectory_pub = self.create_publisher(
            JointTrajectory, '/dual_arm_controller/joint_trajectory', 10)
        strip_pub = self.create_publisher(StripPlacementMsg, '~/strip', LATCHED)
        self.description_pub = self.create_publisher(String, '/robot_description', LATCHED)
        self.description_pub.publish(String(data=self.cell.urdf))
        clients = ReentrantCallbackGroup()
        planner = self.create_client(PlanFold, '/folding_planner/plan', callback_group=clients)
        estimator = self.create_client(EstimateMaterial, '/material_estimator/estimate', callback_group=clients)
        self.io = CellIO(
            publish_trajectory=lambda trajectory, start=None: self.trajectory_pub.publish(
                joint_trajectory_msg(self.cell.joint_names, trajectory, start)),
            stop_arms=self.stop_arms, publish_strip=strip_pub.publish, now=self.now, log=self.get_logger(),
            estimate=lambda request, what: self.call(estimator, request, what),
            plan=lambda request, what: self.call(planner, request, what))
        running = RunningClock(WATCH_STEP_PERIODS / self.params['monitor_rate'])
        # Read when a watching loop asks: a callback for each of the 100 per second kept
        # an idle executor at 31 % of a core (bench: idle CPU per node).
        self.joint_state_reader = PolledSubscription(self, f'{NODE_NAME}_joint_states', JointState,
                                                     '/joint_states', JOINT_STATE_QOS)
        self.joint_states = JointStates(self.cell.joint_names, running, self.params['joint_state_timeout'],
                                        self.now, poll=self.take_joint_states)
        monitor = MotionMonitor(self.cell, self.io, self.joint_states, self.statuses, MonitorSettings(
            self.params['monitor_rate'], self.params['execution_margin'], self.params['path_tolerance']))
        bag = FoldBag(self.recorder, self.outcomes, OUTCOME_TOPIC, self.params['bag_dir'],
                      self.params['bag_outcome_wait'], self.get_logger())
        self.goals = FoldGoals(self.cell, self.config, categories, self.params, self.io, self.joint_states,
                               self.statuses, self.outcomes, in_fold, monitor, bag)
        inputs = ReentrantCallbackGroup()
        self.create_subscription(ControllerStatus, '/dual_arm_controller/status', self.statuses.append,
                                 LATCHED, callback_group=inputs)
        self.create_subscription(FoldOutcome, OUTCOME_TOPIC, self.outcomes.append,
                                 LATCHED, callback_group=inputs)
        self.create_subscription(InFoldEstimate, '/material_estimator/in_fold_estimate', in_fold.append,
                                 10, callback_group=inputs)
        # Results are sent again while a client's reader is not matched, and kept for
        # result_keep, not rclpy's 900 s: every goal kept is memory and an entry of every
        # goal status message.
        self.action_server = DeliveringActionServer(
            self, ExecuteFold, '~/execute_fold', self.execute_callback,
            goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
            callback_group=ReentrantCallbackGroup(), result_timeout=int(self.params['result_keep']))
        self.add_on_set_parameters_callback(lambda parameters: change_at_runtime(
            parameters, RUNTIME_PARAMETERS, NODE_NAME, self.params, self.apply_parameter))

    def apply_parameter(self, name, value):
        # A fold under way keeps the lead it started with.
        self.splice_settings = replace(self.splice_settings, lead=float(value))
        self.get_logger().info(f'{name} now {value:g} s')

    def make_recorder(self):
        return FoldRecorder(self, history=False, **recorder_kwargs(load_recorder_config()))

    def now(self):
        """This node's clock [s]."""
        return self.get_clock().now().nanoseconds * 1e-9

    def take_joint_states(self):
        for msg in self.joint_state_reader.take():
            self.on_joint_state(msg)

    def on_joint_state(self, msg):
        self.joint_states.take(msg.name, msg.position, msg.velocity, stamp_seconds(msg.header.stamp))

    def goal_callback(self, _goal):
        # Claimed here, released when execute_callback() returns: a second goal is
        # refused from acceptance on, not only once the first one runs.
        if self.busy.acquire(blocking=False):
            return GoalResponse.ACCEPT
        self.get_logger().warning('fold goal rejected: another fold is running (one at a time)')
        return GoalResponse.REJECT

    def cancel_callback(self, _goal_handle):
        return CancelResponse.ACCEPT

    def execute_callback(self, goal_handle):
        try:
            return self.goals.execute(goal_handle, self.splice_settings)
        finally:
            self.busy.release()

    def call(self, client, request, what):
        """A service call from inside the action's callback (another thread
        of the executor delivers the answer)."""
        wait = self.params['service_wait']
        if not client.service_is_ready():
            self.get_logger().info(f'{what}: waiting up to {wait:g} s for {client.srv_name}')
        if not client.wait_for_service(timeout_sec=wait):
            raise FoldingCellError(f'{what}: {client.srv_name} is not available after {wait:g} s; '
                                   f'is the {service_owner(client.srv_name)} node running?')
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self.params['service_timeout']):
            client.remove_pending_request(future)
            raise FoldingCellError(f'{what}: no answer within {self.params["service_timeout"]} s')
        response = future.result()
        if not response.success:
            raise FoldingCellError(f'{what}: {response.message}')
        return response

    def stop_arms(self):
        self.trajectory_pub.publish(JointTrajectory(joint_names=list(self.cell.joint_names)))

    def destroy_node(self):
        self.action_server.destroy()
        self.joint_state_reader.destroy()
        if self.recorder is not None:
            self.recorder.destroy()
        super().destroy_node()


def main(argv=None):
    # The action's thread blocks while a fold runs; joint states, controller
    # status, service answers and cancel requests need threads of their own
    # (one more, executor_threads, for the recorder when it records).
    return run_node(ExecutorNode, NODE_NAME, PARAMETERS, argv, threads=4)
