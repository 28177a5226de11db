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
