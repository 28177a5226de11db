"""Helpers for tests that talk to the cell's nodes over real DDS."""

import rclpy

from folding_cli.bringup import CellProcesses


def call(node, client, request, timeout=60.0):
    """Call a service from the test's own node and wait for the answer."""
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise TimeoutError(f'no answer from {client.srv_name} within {timeout} s')
    return future.result()


def start_nodes(*names, overrides=None):
    """Start the named nodes as separate processes (stopped by the caller)."""
    return CellProcesses(nodes=names, overrides=overrides or {}).start()


def serve(node_name, srv_type, srv_name, probe_name, qos_profile=None):
    """Start ``node_name`` and yield (test node, client of ``srv_name``); a
    module fixture body. The node must stop cleanly afterwards."""
    cell = start_nodes(node_name)
    rclpy.init()
    node = rclpy.create_node(probe_name)
    client = (node.create_client(srv_type, srv_name) if qos_profile is None
              else node.create_client(srv_type, srv_name, qos_profile=qos_profile))
    assert client.wait_for_service(timeout_sec=60.0), f'{srv_name} did not come up'
    yield node, client
    node.destroy_node()
    rclpy.shutdown()
    assert cell.stop()[node_name] == 0, f'{node_name} did not stop cleanly'
