"""The closed loop of a running fold: in-fold estimates in, a re-planned trajectory out.

``closed_loop`` decides when a fold is re-planned and ``splice`` how; this
module is the part that runs with the fold. :func:`prepare_closed_loop` makes a
fold's ``ClosedLoop`` at goal start (every other category's trajectory prepared
for a splice, or a note why the fold is open loop). During the motion a
:class:`ClosedLoopWatch` takes the estimates of this fold's frames, publishes
the spliced remainder when the loop decides (:meth:`ClosedLoopWatch.switch`),
and takes the controller's answer to it (:meth:`ClosedLoopWatch.answer`).
:func:`report_closed_loop` puts the switches, the last estimate of the forward
phase and the notes into the fold's result.
"""

import threading
import time
from concurrent.futures import Future
from dataclasses import replace

from folding_common.errors import FoldingCellError, InvalidInputError
from folding_executor.cell_io import stamp_seconds
from folding_executor.closed_loop import (
    OWN, ClosedLoop, Reading, Switch, category_of_trajectory, estimates_expected_from, overlaps)
from folding_executor.splice import SpliceError, remaining_trajectory, splice_index, splice_motion
from folding_executor.timing import TimingError
from folding_interfaces.msg import FoldSwitch

# Points of a re-planned trajectory start this long after it is published
# (two sample periods): the controller goes from its current state to the first.
REPLAN_GAP = 0.04


def prepare_closed_loop(categories, eta_t, wanted, method, params, lead, candidate_of):
    """The fold's :class:`ClosedLoop`: active, with every other category's
    ``splice.Candidate`` (``candidate_of(category)``, or a ``FoldingCellError``),
    when the fold is ``wanted`` closed loop and can be: the ``bvp`` method and a
    category's ``eta_t``. ``params``: the executor's ``min_in_fold_frames``,
    ``max_replans`` and ``in_fold_timeout``; ``lead``: ``splice_lead`` [s]."""
    current = category_of_trajectory(categories, eta_t)
    loop = ClosedLoop(categories, current, {}, params['min_in_fold_frames'], params['max_replans'],
                      params['in_fold_timeout'], lead, active=False, candidate_of=candidate_of)
    if not wanted:
        return loop
    if (method or 'bvp') != 'bvp':
        loop.notes.append(f'closed loop needs the bvp method (the in-fold tables follow the '
                          f'categories\' bvp trajectories), not {method}; folded open loop')
        return loop
    if current is None:
        loop.notes.append(f'closed loop: eta_t = {eta_t:.3g} is no category\'s trajectory; folded open loop')
        return loop
    for category in categories.categories:
        if category == current:
            continue
        try:
            loop.candidates[category.name] = candidate_of(category)
        except FoldingCellError as reason:
            loop.notes.append(f'closed loop: no {category.name} trajectory to switch to ({reason})')
    # the strip's own trajectory is planned when an estimate needs it, whatever was prepared
    loop.active = True
    return loop


def report_closed_loop(loop, result):
    """The closed loop's switches, estimate and notes in ``result`` (ExecuteFold.Result)."""
    for switch in loop.switches:
        result.switches.append(FoldSwitch(**vars(switch)))
        result.message += (f'; re-planned at fold sample {switch.from_sample}: eta_t {switch.old_eta_t:.3g} -> '
                           f'{switch.new_eta_t:.3g} ({switch.reason}; {1e3 * switch.latency:.0f} ms)')
    if loop.switches:
        result.final_eta_t = loop.switches[-1].new_eta_t
    if loop.at_forward_end is not None:
        reading = loop.at_forward_end
        result.in_fold_eta, result.in_fold_eta_min, result.in_fold_eta_max = (
            reading.eta, reading.eta_min, reading.eta_max)
    for note in loop.notes:
        result.message += f'; {note}'


class ClosedLoopWatch:
    """One motion's closed loop while it runs (every fold's: an open-loop one's
    ``loop`` is inactive and only keeps the estimates).

    ``motion`` is the plan the arms are on, ``eta_t`` its trajectory's; both
    change with a splice, and back when the controller rejects it. ``in_fold``
    is the ``MessageLog`` of in-fold estimates; only those stamped from now on
    (this fold's frames) are taken. ``settings`` is the fold's
    ``splice.SpliceSettings`` (its lead is the loop's, which grows after a late
    re-plan); ``running`` the watching loop's ``RunningClock``.
    """

    def __init__(self, loop, motion, eta_t, cell, placement, settings, in_fold, running, io):
        self.loop = loop
        self.motion = motion
        self.eta_t = eta_t
        self.cell = cell
        self.placement = placement
        self.settings = settings
        self.in_fold = in_fold
        self.running = running
        self.io = io
        self.expected_from = estimates_expected_from(motion, placement.length)
        self.seen = in_fold.count()
        self.start_stamp = io.now()
        # (the motion before the splice, when the splice was published on the
        # timeline) until the controller answers the splice.
        self.replaced = None
        # The strip's own trajectory being planned: (target, reason, future of its
        # candidate, when it was asked for [monotonic s]); whether a plan of it failed.
        self.own = None
        self.own_failed = False

    def take_estimates(self, phase, started, stamp):
        """Take the estimates that came since the last call; the warning when they
        stopped coming, else ''. ``started``: the controller's start stamp (None
        before), ``stamp`` the joint state's: estimates are expected once the strip
        is lifted enough to be estimated."""
        expected = started is not None and stamp - started >= self.expected_from
        news, self.seen = self.in_fold.since(self.seen)
        for msg in news:
            if stamp_seconds(msg.header.stamp) >= self.start_stamp:
                self.loop.observe(Reading(msg.eta, msg.eta_min, msg.eta_max, msg.frames, self.running.now()),
                                  phase)
        warning = self.loop.stale(phase, expected, self.running.now())
        if warning:
            self.warn(warning)
        return warning or ''

    def warn(self, note):
        """Log ``note`` as a warning and keep it for the fold's result; ``note``."""
        self.io.log.warning(note)
        self.loop.notes.append(note)
        return note

    def switch(self, started):
        """Re-plan when the loop decides (``started``: the controller's start stamp
        of the motion's timeline); the event to report, or None when it does not."""
        loop = self.loop
        if not loop.active or self.replaced is not None:
            return None
        now = self.io.now() - started
        index = splice_index(self.motion, now, loop.lead)
        if self.own is not None:
            return self.own_arrived(started, now, index)
        decision = loop.decide(self.motion, index)
        if decision is None:
            return None
        target, reason = decision
        if target.name == OWN:
            kept = loop.candidates.get(OWN)
            if kept is not None and overlaps(kept.target, loop.latest):
                # the own trajectory planned before (a splice that came late) still holds
                return self.replan((kept.target, reason), started, now)
            if self.own_failed:
                return None
            return self.ask_own(target, reason)
        return self.replan(decision, started, now)

    def ask_own(self, target, reason):
        """Ask for the strip's own trajectory (``target``) in a thread of its own while
        the arms move; the event."""
        future = Future()

        def plan():
            try:
                future.set_result(self.loop.candidate_of(target))
            except BaseException as exc:  # kept for the watch, which reports it
                future.set_exception(exc)

        self.own = (target, reason, future, time.monotonic(), self.loop.latest)
        threading.Thread(target=plan, name='own trajectory', daemon=True).start()
        event = (f'planning the strip\'s own trajectory eta_t {target.eta_t:.3g} while folding on '
                 f'{self.loop.current.name} ({self.eta_t:.3g}): {reason}')
        self.io.log.info(event)
        return event

    def own_arrived(self, started, now, index):
        """The own trajectory asked for, once its plan is done: spliced in when the splice
        still falls in the forward phase, else the note that it was not ready in time."""
        target, reason, future, asked, reading = self.own
        in_forward = (index < len(self.motion.sample_phase) - 1
                      and self.motion.sample_phase[index] == 'forward')
        waited = time.monotonic() - asked
        if not future.done() and in_forward:
            return None
        self.own = None
        if not future.done() or not in_forward:
            self.own_failed = True
            return self.warn(f'closed loop: the strip\'s own trajectory eta_t {target.eta_t:.3g} was not '
                             f'ready before the forward phase ended ({waited:.1f} s since it was asked for); '
                             f'folded on {self.loop.current.name} ({self.eta_t:.3g})')
        try:
            candidate = future.result()
        except FoldingCellError as failure:
            self.own_failed = True
            return self.warn(f'closed loop: no own trajectory eta_t {target.eta_t:.3g} ({failure}); '
                             f'folding on {self.loop.current.name} ({self.eta_t:.3g})')
        self.loop.candidates[OWN] = replace(candidate, category=OWN, target=target)
        return self.replan((target, f'{reason}; planned in {waited:.2f} s while the arms moved'),
                           started, now, reading)

    def replan(self, decision, started, now, reading=None):
        """Splice the decided category's trajectory onto the motion and publish the
        rest of it; the event (a warning when nothing was published). ``reading``: the
        estimate decided on (default the latest; the own trajectory's was asked for)."""
        target, reason = decision
        loop = self.loop
        reading = loop.latest if reading is None else reading
        decided = time.monotonic()
        old = loop.current
        try:
            spliced = splice_motion(self.cell, self.placement, self.motion, loop.candidates[target.name], now,
                                    replace(self.settings, lead=loop.lead))
            published = self.io.now() - started
            if published + REPLAN_GAP > spliced.splice_time:
                return self.warn(loop.late(target.name, published - now, REPLAN_GAP, spliced.splice_time))
            # Stamped with its place on the timeline: the time it takes to reach the
            # controller does not shift it (fake_hardware; a controller starting it on
            # arrival, 300 ms late in CI, met arms already past its first point).
            self.io.publish_trajectory(remaining_trajectory(spliced.motion.trajectory, published, REPLAN_GAP),
                                       start=started + published)
        except (SpliceError, TimingError, InvalidInputError) as failure:
            loop.active = False
            return self.warn(f'closed loop: re-planning for {target.name} failed ({failure}); folded on open loop')
        switch = Switch(old_eta_t=old.eta_t, new_eta_t=target.eta_t, old_category=old.name,
                        new_category=target.name, from_sample=spliced.from_sample, to_sample=spliced.to_sample,
                        time=spliced.splice_time, eta=reading.eta, eta_min=reading.eta_min,
                        eta_max=reading.eta_max, latency=time.monotonic() - decided, reason=reason)
        loop.switches.append(switch)
        loop.current = target
        self.replaced = (self.motion, published)
        self.motion, self.eta_t = spliced.motion, target.eta_t
        event = (f're-planned: eta_t {old.eta_t:.3g} ({old.name}) -> {target.eta_t:.3g} ({target.name}) at '
                 f'fold sample {switch.from_sample}, {switch.time:.2f} s into the motion: {reason}; '
                 f'{1e3 * switch.latency:.0f} ms')
        self.io.log.info(event)
        return event

    def answers(self, status):
        """Whether the controller's ``status`` is its answer to a published splice."""
        return self.replaced is not None and status.state in ('executing', 'rejected')

    def answer(self, status, started):
        """The controller's answer to the splice: ``executing`` moves the timeline's
        origin to where it started it, ``rejected`` goes back to the old motion;
        the timeline's start stamp.

        A splice rejected when it reached the controller after its transition had
        begun (the rejection's stamp) is late, as a re-plan that took too long: the
        arms had left the path the two motions share, and the controller refused the
        way back to it (fresh-clone make test beside a busy core: delivered 0.19 s
        after publishing, "r1_wrist_3_joint average velocity 5.124 exceeds its limit
        2"). The decision still holds: it is planned again with a longer lead."""
        old_motion, published = self.replaced
        self.replaced = None
        if status.state == 'executing':
            return stamp_seconds(status.stamp) - published
        loop = self.loop
        switch = loop.switches.pop()
        loop.current = category_of_trajectory(loop.categories, switch.old_eta_t)
        self.motion, self.eta_t = old_motion, switch.old_eta_t
        reached = stamp_seconds(status.stamp) - started
        if reached > switch.time:
            self.warn(loop.late(switch.new_category, switch.latency + reached - published, REPLAN_GAP,
                                switch.time, what='reached the controller'))
            return started
        loop.active = False
        self.warn(f'closed loop: the controller rejected the re-planned trajectory ({status.message}); '
                  'folding on the old one')
        return started
