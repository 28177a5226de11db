"""The operator's action client of ``/folding_executor/execute_fold``.

Like ``ros2 action send_goal --feedback``: sends one fold, shows the executor's
feedback as a progress bar, cancels the goal on Ctrl-C (the executor then stops
the arms where they are) and returns the result as a dict in SI units.
"""

import math
import sys
import time
import uuid
import weakref

import yaml

from folding_common.errors import FoldingCellError
from folding_common.paths import config_path


ACTION = '/folding_executor/execute_fold'


class FoldClientError(FoldingCellError):
    """The fold could not be sent or its result not received."""


def default_placement():
    """The strip placement of ``config/cell.yaml`` (table frame)."""
    with open(config_path('cell.yaml'), encoding='utf-8') as handle:
        return dict(yaml.safe_load(handle)['default_placement'])


def result_dict(result):
    return {'success': bool(result.success), 'message': result.message,
            'category': result.category, 'eta_t': result.eta_t, 'duration': result.duration,
            'max_path_deviation': result.max_path_deviation,
            'displacement': result.displacement, 'bag_path': result.bag_path,
            'final_eta_t': result.final_eta_t,
            'in_fold_eta': result.in_fold_eta, 'in_fold_eta_min': result.in_fold_eta_min,
            'in_fold_eta_max': result.in_fold_eta_max,
            'switches': [{name: getattr(switch, name) for name in switch.get_fields_and_field_types()}
                         for switch in result.switches]}


def send_fold(strip, eta_t=0.0, h_m=0.0, method='', server_timeout=10.0, progress=True, closed_loop=False,
              on_feedback=None):
    """Send one fold goal and wait for its result; return the result dict.
    ``on_feedback(feedback)``, when given, sees every feedback message too."""
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.signals import SignalHandlerOptions

    from folding_interfaces.action import ExecuteFold
    from folding_interfaces.msg import StripPlacement

    goal = ExecuteFold.Goal(strip=StripPlacement(**{k: float(v) for k, v in strip.items()}),
                            eta_t=float(eta_t), h_m=float(h_m), method=method, closed_loop=bool(closed_loop))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('fold_client')
    bar = _ProgressBar(progress)
    try:
        client = ActionClient(node, ExecuteFold, ACTION)
        if not client.wait_for_server(timeout_sec=server_timeout):
            raise FoldClientError(f'no {ACTION} server; is the cell up (./folding-cell bringup)?')
        def feedback(message):
            bar.update(message.feedback)
            if on_feedback is not None:
                on_feedback(message.feedback)

        handle = send_goal(node, client, goal, feedback, server_timeout)
        if not handle.accepted:
            raise FoldClientError('the executor rejected the fold goal (another fold running?)')
        try:
            response = wait_for_result(node, handle)
        except KeyboardInterrupt:
            print('\nfold: cancelling; the arms stop where they are', file=sys.stderr)
            try:
                _spin_until(node, handle.cancel_goal_async(), 10.0, 'cancellation')
                response = wait_for_result(node, handle, timeout=30.0)
            except FoldClientError as reason:
                # Interrupted it stays, answered or not: a command that brought the cell
                # up stops its nodes on the same signal (folding_cli.stopping), the
                # executor too, which may never answer (demo SIGINT in a fresh-clone
                # make test: 10 s waited, then exit 1 instead of 130).
                print(f'fold: {reason} (a cell stopping does not answer)', file=sys.stderr)
                raise KeyboardInterrupt from None
        return result_dict(response.result)
    finally:
        bar.close()
        node.destroy_node()
        rclpy.try_shutdown()


def send_goal(node, client, goal, feedback_callback=None, timeout=10.0, response_wait=2.0):
    """The goal handle of ``goal`` sent by ``client``, an ActionClient of ``ACTION``.

    rmw_fastrtps drops a service response when the server has not matched the
    client's response reader within 100 ms ("client will not receive
    response", ros2/rmw_fastrtps#706): a goal sent right after discovery on a
    loaded machine is accepted and runs, but its acceptance never arrives.
    Without one after ``response_wait`` the goal is looked for, by its id, in
    the server's goal statuses; found there, it was accepted, and its handle
    is made from its status and registered with ``client`` as rclpy registers
    the handle of an acceptance (its private ``_goal_handles``), so that the
    goal's later statuses reach it; the lost request is dropped, a late
    acceptance is then ignored. Unregistered, the handle's status stayed 0
    (unknown) for the whole fold. Raises FoldClientError after ``timeout``.
    """
    import rclpy
    from action_msgs.msg import GoalStatusArray
    from rclpy.action.client import ClientGoalHandle
    from rclpy.qos import qos_profile_action_status_default
    from unique_identifier_msgs.msg import UUID

    from folding_interfaces.action import ExecuteFold

    goal_id = UUID(uuid=list(uuid.uuid4().bytes))
    sent = client.send_goal_async(goal, feedback_callback=feedback_callback, goal_uuid=goal_id)
    accepted, watch = [], None

    def look_for_goal(message):
        accepted.extend(ExecuteFold.Impl.SendGoalService.Response(
            accepted=True, stamp=status.goal_info.stamp) for status in message.status_list
            if bytes(status.goal_info.goal_id.uuid) == bytes(goal_id.uuid))

    start = time.monotonic()
    try:
        while not sent.done():
            if accepted:
                handle = ClientGoalHandle(client, goal_id, accepted[0])
                client._remove_pending_goal_request(sent)
                client._goal_handles[bytes(goal_id.uuid)] = weakref.ref(handle)
                return handle
            waited = time.monotonic() - start
            if waited > timeout:
                raise FoldClientError(f'timed out after {timeout:g} s waiting for goal acceptance')
            if watch is None and waited > response_wait:
                watch = node.create_subscription(GoalStatusArray, f'{ACTION}/_action/status',
                                                 look_for_goal, qos_profile_action_status_default)
            rclpy.spin_once(node, timeout_sec=0.1)
        return sent.result()
    finally:
        if watch is not None:
            node.destroy_subscription(watch)


def wait_for_result(node, handle, timeout=None, grace=2.0):
    """The result response of an accepted goal.

    The goal status topic and the result service are separate DDS entities; a
    result response can be lost while the status says the goal has ended. Once
    the status is terminal and no result came within ``grace`` seconds, the
    result is requested again (the server keeps it for its result timeout).
    """
    import rclpy
    from action_msgs.msg import GoalStatus

    terminal = (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED, GoalStatus.STATUS_ABORTED)
    future = handle.get_result_async()
    start = time.monotonic()
    ended_at = None
    while not future.done():
        now = time.monotonic()
        if timeout is not None and now - start > timeout:
            raise FoldClientError(f'no fold result within {timeout:g} s (last goal status: '
                                  f'{handle.status})')
        if handle.status in terminal:
            ended_at = ended_at or now
            if now - ended_at > grace:
                future = handle.get_result_async()
                ended_at = now
        rclpy.spin_once(node, timeout_sec=0.1)
    return future.result()


def _spin_until(node, future, timeout, what):
    import rclpy

    deadline = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > deadline:
            raise FoldClientError(f'timed out after {timeout:g} s waiting for {what}')
        rclpy.spin_once(node, timeout_sec=0.1)
    return future.result()


class _ProgressBar:
    """tqdm bar driven by ExecuteFold feedback (phase and progress 0..1)."""

    def __init__(self, enabled):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=100, unit='%', file=sys.stderr, leave=False,
                            bar_format='{desc:>12s} {bar} {n:.0f}% [{elapsed}]')

    def update(self, feedback):
        if self.bar is None:
            return
        self.bar.set_description_str(feedback.phase)
        self.bar.n = max(0.0, min(100.0, 100.0 * feedback.progress))
        self.bar.set_postfix_str(f'dev {feedback.path_deviation * 1e3:.2f} mm')
        if feedback.event:
            self.bar.write(feedback.event)
        self.bar.refresh()

    def close(self):
        if self.bar is not None:
            self.bar.close()


def format_report(result):
    """The short report an operator reads after a fold."""
    def mm(value):
        return 'n/a' if value is None or not math.isfinite(value) else f'{value * 1e3:.2f} mm'

    lines = [f'fold        {"succeeded" if result["success"] else "FAILED"}: {result["message"]}']
    if result.get('category'):
        lines.append(f'category    {result["category"]}')
    elif result.get('h_m') and result.get('eta_t'):
        lines.append('category    none covers the estimate: eta_t is a trajectory of its own '
                     '(the pliable end of the estimate\'s range)')
    if result.get('eta_t'):
        lines.append(f'eta_t       {result["eta_t"]:.3g} 1/m^3')
    for switch in result.get('switches', []):
        lines.append(f're-planned  eta_t {switch["old_eta_t"]:.3g} -> {switch["new_eta_t"]:.3g} at fold sample '
                     f'{switch["from_sample"]} ({1e3 * switch["latency"]:.0f} ms): {switch["reason"]}')
    if math.isfinite(result.get('in_fold_eta', math.nan)):
        lines.append(f'in-fold eta {result["in_fold_eta"]:.3g} [{result["in_fold_eta_min"]:.3g}, '
                     f'{result["in_fold_eta_max"]:.3g}] 1/m^3 (end of the forward phase)')
    lines += [f'duration    {result["duration"]:.2f} s',
              f'path dev.   {mm(result["max_path_deviation"])} (executed vs planned grasp path)',
              f'displacement {mm(result["displacement"])} (negative: short of the fixed edge)']
    if result.get('bag_path'):
        lines.append(f'bag         {result["bag_path"]}')
    if 'twin' in result:
        lines += twin_lines(result['twin'])
    return '\n'.join(lines)


def twin_lines(twin):
    """The twin check (``folding_recorder.report.twin_check``) as report lines."""
    if isinstance(twin, str):
        return [f'twin check  {twin}']

    def d(entry):
        if math.isfinite(entry['d_m']):
            snaps = entry['snaps']
            return f'{entry["d_m"] * 1e3:+.2f} mm ({snaps} snap{"" if snaps == 1 else "s"})'
        return f'none ({entry.get("error", "no d")})'

    def mm(value):
        return 'n/a' if not math.isfinite(value) else f'{value * 1e3:+.2f} mm'

    lines = [f'twin d      eta_m {twin["eta_m"]:.3g} 1/m^3 along the executed path {d(twin["executed"])}, '
             f'offline; the fake hardware reported {mm(twin["twin_d_m"])} '
             f'(minus offline: {mm(twin["twin_minus_executed_m"])})',
             f'            along the planned path {d(twin["planned"])}; executed minus planned: '
             f'{mm(twin["difference_m"])}']
    if 'simulate' in twin:
        lines.append(f'            ./folding-cell simulate of the plan (with its states) '
                     f'{d(twin["simulate"])}; planned path minus simulate: '
                     f'{mm(twin["planned_minus_simulate_m"])}')
    sensitivity = twin.get('sensitivity')
    if sensitivity:
        def rate(axis):
            value = sensitivity[f'{axis}_mm_per_mm']
            return 'n/a' if not math.isfinite(value) else f'{value:+.2f}'
        lines.append(f'sensitivity {rate("x")} (x), {rate("y")} (y) mm of d per mm of path offset '
                     f'(the planned path shifted by +-{sensitivity["offset_m"] * 1e3:g} mm)')
    return lines
