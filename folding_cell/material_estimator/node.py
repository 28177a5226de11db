"""ROS node of the estimator: ``/material_estimator/estimate``
(folding_interfaces/srv/EstimateMaterial)."""

from folding_common.node_runner import run_node
from folding_common.params import ParamSpec

NODE_NAME = 'material_estimator'

PARAMETERS = (
    ParamSpec('default_length', 1.0, 'strip length assumed when a request gives 0 [m]',
              min=0.1, max=2.0),
    ParamSpec('default_uncertainty', 0.0005, 'h_m uncertainty assumed when a request gives 0 [m]',
              min=0.0, max=0.01),
)


def make_node():
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.node import Node

    from folding_common.params import declare_parameters
    from folding_interfaces.srv import EstimateMaterial

    class EstimatorNode(Node):
        def __init__(self):
            super().__init__(NODE_NAME)
            self.params = declare_parameters(self, PARAMETERS)
            self.create_service(EstimateMaterial, '~/estimate', self.on_estimate,
                                callback_group=ReentrantCallbackGroup())

        def on_estimate(self, request, response):
            response.success = False
            response.message = 'not implemented yet'
            return response

    return EstimatorNode()


def main(argv=None):
    return run_node(make_node, NODE_NAME, PARAMETERS, argv)
