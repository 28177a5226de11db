"""The fake hardware's strip camera over real DDS (fake_hardware as a process):
clouds in the world frame of the strip lying on the table, and the camera
switched off and on while running."""

import math

import numpy as np
import pytest

from folding_cell.client import set_node_parameter, spin_until, start_nodes

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def camera():
    import rclpy
    from sensor_msgs.msg import PointCloud2

    from folding_common.qos import LATCHED
    from folding_interfaces.msg import StripPlacement

    processes = start_nodes('fake_hardware', overrides={'fake_hardware': [('camera_seed', '3')]})
    rclpy.init()
    node = rclpy.create_node('strip_camera_probe')
    clouds = []
    node.create_subscription(PointCloud2, '/strip_camera/points', clouds.append, 50)
    placement = node.create_publisher(StripPlacement, '/folding_executor/strip', LATCHED)
    yield node, clouds, placement
    node.destroy_node()
    rclpy.shutdown()
    assert processes.stop()['fake_hardware'] == 0


PLACEMENT = dict(x=0.3, y=-0.45, yaw=math.pi / 2, length=1.0, width=0.05)


def test_no_strip_no_clouds_then_the_flat_strip_in_the_world_frame(camera):
    from folding_common.point_cloud import read_xyz
    from folding_workcell.cell import build_cell
    from folding_workcell.placement import StripPlacement as Placement
    from folding_workcell.strip_camera import world_to_profile
    from folding_interfaces.msg import StripPlacement

    node, clouds, placement = camera
    # Before a strip is placed the camera has nothing to show: half a second
    # of the node's joint states and no cloud.
    joint_states_pass(node, 50)
    assert not clouds
    placement.publish(StripPlacement(**PLACEMENT))
    spin_until(node, lambda: len(clouds) >= 10, 30, '10 clouds')
    cell = build_cell()
    for cloud in clouds[:10]:
        assert cloud.header.frame_id == 'world'
        profile, off_plane = world_to_profile(cell.world_from_table, Placement(**PLACEMENT), read_xyz(cloud))
        # On the fold plane (float32 of world coordinates: 1e-6 m), on the
        # table at the float height 1 mm (model.Y_REST) with the camera's
        # 1 mm noise (within 6 sigma), along the whole strip.
        assert np.max(np.abs(off_plane)) < 1e-5
        assert np.max(np.abs(profile[:, 1] - 1e-3)) < 6e-3
        assert profile[:, 0].min() < 0.05 and profile[:, 0].max() > 0.95
        # 201 points every 5 mm, less those the gripper hides, 5 % dropout.
        assert 150 < len(profile) <= 201


def joint_states_pass(node, count):
    """Spin until ``count`` joint states of the node came: its own clock, 100 Hz."""
    from sensor_msgs.msg import JointState

    states = []
    subscription = node.create_subscription(JointState, '/joint_states', states.append, 10)
    try:
        spin_until(node, lambda: len(states) >= count, 30, f'{count} joint states')
    finally:
        node.destroy_subscription(subscription)


def test_the_camera_is_switched_off_and_on_while_running(camera):
    from folding_interfaces.msg import StripPlacement

    node, clouds, placement = camera
    # Its own strip, so that it does not depend on the test before it having run.
    placement.publish(StripPlacement(**PLACEMENT))
    spin_until(node, lambda: len(clouds) >= 1, 30, 'a cloud')
    assert set_node_parameter(node, 'fake_hardware', 'camera_enabled', False).successful
    # A cloud already on its way when it was switched off may still come.
    joint_states_pass(node, 20)
    settled = len(clouds)
    # A second of the node's clock: 20 frames at camera_rate, none published.
    joint_states_pass(node, 100)
    assert len(clouds) == settled
    assert set_node_parameter(node, 'fake_hardware', 'camera_enabled', True).successful
    spin_until(node, lambda: len(clouds) >= settled + 5, 30, '5 clouds after switching on')
