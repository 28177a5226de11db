"""What a fold does to the cell and asks of it, as the executor node wires it.

The fold's goal, its motion monitor and the closed loop's watch take a
:class:`CellIO` rather than the node: the node fills it with its publishers,
service clients, clock and logger, a test with plain functions, so each of
them runs without ROS.
"""

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class CellIO:
    """The node's side of a fold.

    ``publish_trajectory(trajectory, start=None)`` sends a ``timing.TimedTrajectory``
    to the controller (its first sample, the current state, left out), its time 0 at
    ``start`` on ``now()``'s clock (None: when it arrives); ``stop_arms()``
    sends the empty trajectory; ``publish_strip(msg)`` the placement (latched);
    ``now()`` is the node's clock [s], the clock of the joint states', statuses'
    and estimates' stamps; ``log`` has ``info`` and ``warning``;
    ``estimate(request, what)`` and ``plan(request, what)`` call the estimator
    and the planner (a ``FoldingCellError`` naming ``what`` when they fail).
    """

    publish_trajectory: Callable
    stop_arms: Callable
    publish_strip: Callable
    now: Callable
    log: object
    estimate: Callable
    plan: Callable


def stamp_seconds(stamp):
    """A message's ``builtin_interfaces/Time`` in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec
