"""ROS node of the executor: the ``/folding_executor/execute_fold`` action
(folding_interfaces/action/ExecuteFold)."""

from folding_common.node_runner import run_node
from folding_common.params import ParamSpec

NODE_NAME = 'folding_executor'

PARAMETERS = (
    ParamSpec('joint_state_timeout', 1.0,
              'abort a fold when /joint_states is older than this [s]', min=0.05, max=60.0),
)


def make_node():
    from rclpy.action import ActionServer
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.node import Node

    from folding_common.params import declare_parameters
    from folding_interfaces.action import ExecuteFold

    class ExecutorNode(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            self.params = declare_parameters(self, PARAMETERS)
            self.action_server = ActionServer(
                self, ExecuteFold, '~/execute_fold', self.execute,
                callback_group=ReentrantCallbackGroup())

        def execute(self, goal_handle):
            goal_handle.abort()
            return ExecuteFold.Result(success=False, message='not implemented yet')

        def destroy_node(self):
            self.action_server.destroy()
            super().destroy_node()

    return ExecutorNode()


def main(argv=None):
    return run_node(make_node, NODE_NAME, PARAMETERS, argv)
