"""ROS node standing in for the two arms: publishes ``/joint_states`` and
listens on ``/dual_arm_controller/joint_trajectory``."""

from folding_common.node_runner import run_node
from folding_common.params import ParamSpec

NODE_NAME = 'fake_hardware'

ARM_JOINTS = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint',
              'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint')

PARAMETERS = (
    ParamSpec('publish_rate', 100.0, 'rate of /joint_states [Hz]', min=50.0, max=1000.0),
    ParamSpec('joint_names', [f'{arm}_{j}' for arm in ('r1', 'r2') for j in ARM_JOINTS],
              'joints of the dual-arm cell, in /joint_states order'),
)


def make_node():
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from rclpy.node import Node
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from folding_common.params import declare_parameters
    from folding_interfaces.msg import ControllerStatus

    class FakeHardwareNode(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            self.params = declare_parameters(self, PARAMETERS)
            self.positions = [0.0] * len(self.params['joint_names'])
            group = MutuallyExclusiveCallbackGroup()
            self.joint_state_pub = self.create_publisher(JointState, '/joint_states', 10)
            self.status_pub = self.create_publisher(
                ControllerStatus, '/dual_arm_controller/status',
                QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
            self.create_subscription(JointTrajectory, '/dual_arm_controller/joint_trajectory',
                                     self.on_trajectory, 10, callback_group=group)
            self.create_timer(1.0 / self.params['publish_rate'], self.publish_joint_states,
                              callback_group=group)

        def publish_joint_states(self):
            msg = JointState()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.name = list(self.params['joint_names'])
            msg.position = list(self.positions)
            msg.velocity = [0.0] * len(self.positions)
            self.joint_state_pub.publish(msg)

        def on_trajectory(self, msg):
            self.status_pub.publish(ControllerStatus(
                stamp=self.get_clock().now().to_msg(), state='rejected',
                message='not implemented yet: holding position'))

    return FakeHardwareNode()


def main(argv=None):
    return run_node(make_node, NODE_NAME, PARAMETERS, argv)
