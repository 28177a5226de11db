"""ROS node of the planner: ``/folding_planner/plan`` (folding_interfaces/srv/PlanFold).

The node only converts messages; planning is :mod:`folding_planner.trajectories`.
"""

from folding_common.node_runner import run_node
from folding_common.params import ParamSpec

NODE_NAME = 'folding_planner'

PARAMETERS = (
    ParamSpec('default_method', 'bvp', 'trajectory method used when a request leaves it empty',
              choices=('bvp', 'linear', 'circular')),
)


def make_node():
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.node import Node

    from folding_common.params import declare_parameters
    from folding_interfaces.srv import PlanFold

    class PlannerNode(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            self.params = declare_parameters(self, PARAMETERS)
            self.create_service(PlanFold, '~/plan', self.on_plan,
                                callback_group=ReentrantCallbackGroup())

        def on_plan(self, request, response):
            response.success = False
            response.message = 'not implemented yet'
            return response

    return PlannerNode()


def main(argv=None):
    return run_node(make_node, NODE_NAME, PARAMETERS, argv)
