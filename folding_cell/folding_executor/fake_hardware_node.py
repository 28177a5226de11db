"""ROS node standing in for the two arms: a joint_trajectory_controller on mock
hardware (the logic is ``fake_hardware.FakeController``).

Takes ``trajectory_msgs/JointTrajectory`` on ``/dual_arm_controller/joint_trajectory``,
publishes ``/joint_states`` at ``publish_rate`` and every change of the
controller's state on ``/dual_arm_controller/status`` (latched). A trajectory
starts when it arrives (``header.stamp`` is not used).
"""

from folding_common.node_runner import run_node
from folding_common.params import ParamSpec

NODE_NAME = 'fake_hardware'

PARAMETERS = (
    ParamSpec('publish_rate', 100.0, 'rate of /joint_states [Hz]', min=50.0, max=1000.0),
    ParamSpec('cell_config', '', "the cell's YAML (joints, limits, home posture); empty: config/cell.yaml"),
    ParamSpec('limit_tolerance', 1e-3,
              'relative margin by which a trajectory may exceed a velocity or acceleration limit',
              min=0.0, max=0.5),
    ParamSpec('start_tolerance', 1e-3,
              'largest distance of a point at time 0 from the current position [rad]', min=0.0, max=0.5),
)


def trajectory_command(msg):
    """A ``JointTrajectory`` message as a :class:`JointTrajectoryCommand`."""
    import numpy as np

    from folding_executor.fake_hardware import JointTrajectoryCommand, TrajectoryRejected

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
        fields[name] = np.array([list(getattr(point, name)) for point in points], dtype=float).reshape(
            len(points), -1)
    times = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in points])
    return JointTrajectoryCommand(tuple(msg.joint_names), times, **fields)


def make_node():
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from rclpy.node import Node
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from folding_common.params import declare_parameters
    from folding_executor.cell import build_cell, load_cell_config
    from folding_executor.fake_hardware import FakeController, Status, TrajectoryRejected, limits_from_cell
    from folding_executor.timing import JointLimits
    from folding_interfaces.msg import ControllerStatus

    class FakeHardwareNode(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            self.params = declare_parameters(self, PARAMETERS)
            config = load_cell_config(self.params['cell_config'] or None)
            cell = build_cell(config)
            limits = limits_from_cell(cell, JointLimits.from_config(config['joint_limits'], cell.joint_names),
                                      self.params['limit_tolerance'], self.params['start_tolerance'])
            self.controller = FakeController(cell.joint_names, limits, cell.home)
            group = MutuallyExclusiveCallbackGroup()
            self.joint_state_pub = self.create_publisher(JointState, '/joint_states', 10)
            self.status_pub = self.create_publisher(
                ControllerStatus, '/dual_arm_controller/status',
                QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
            self.create_subscription(JointTrajectory, '/dual_arm_controller/joint_trajectory',
                                     self.on_trajectory, 10, callback_group=group)
            self.create_timer(1.0 / self.params['publish_rate'], self.publish_joint_states,
                              callback_group=group)
            self.publish_status(self.controller.status)

        def now(self):
            return self.get_clock().now().nanoseconds * 1e-9

        def publish_status(self, status):
            if status.state == 'rejected':
                self.get_logger().warning(f'trajectory rejected: {status.message}')
            else:
                self.get_logger().info(f'{status.state}: {status.message}')
            self.status_pub.publish(ControllerStatus(
                stamp=self.get_clock().now().to_msg(), state=status.state, message=status.message))

        def publish_joint_states(self):
            (position, velocity, _), change = self.controller.sample(self.now())
            msg = JointState()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.name = list(self.controller.joint_names)
            msg.position = position.tolist()
            msg.velocity = velocity.tolist()
            self.joint_state_pub.publish(msg)
            if change is not None:
                self.publish_status(change)

        def on_trajectory(self, msg):
            try:
                status = self.controller.command(trajectory_command(msg), self.now())
            except TrajectoryRejected as reason:
                status = Status('rejected', str(reason))
            self.publish_status(status)

    return FakeHardwareNode()


def main(argv=None):
    return run_node(make_node, NODE_NAME, PARAMETERS, argv)
