"""The closed loop of a running fold without ROS (folding_executor.closed_loop_watch):
the loop prepared at goal start, the estimates a fold takes, the splice published
and the controller's answer to it, the result."""

import logging
import math
import time

import pytest
from std_msgs.msg import Header

from folding_common.errors import FoldingCellError
from folding_executor.cell_io import CellIO
from folding_executor.closed_loop import OWN, Reading, Switch, replan_target
from folding_executor.closed_loop_watch import (
    REPLAN_GAP, ClosedLoopWatch, prepare_closed_loop, report_closed_loop)
from folding_executor.message_log import MessageLog
from folding_executor.running_clock import RunningClock
from folding_executor.splice import splice_settings
from folding_interfaces.action import ExecuteFold
from folding_interfaces.msg import ControllerStatus, InFoldEstimate
from folding_workcell.categories import load_default_categories
from test_motion_monitor import stamp
from test_splice import fold  # noqa: F401 (the firm fold and the pliable candidate)

# The executor's defaults (node.PARAMETERS).
PARAMS = {'min_in_fold_frames': 10, 'max_replans': 3, 'in_fold_timeout': 2.0}
LEAD = 0.15
FIRM = 1.0e5  # config/categories.yaml: firm's trajectory; pliable's is 5.2e5
# An estimate inside pliable (1.9e5, 5.2e5] from more than min_in_fold_frames frames.
PLIABLE_READING = dict(eta=3.5e5, eta_min=2.5e5, eta_max=4.5e5, frames=20)


@pytest.fixture(scope='module')
def categories():
    return load_default_categories()


class Cell:
    """The node's side of a fold, recorded. Its clock (``time``) stands still: on the
    node's clock a splice computed in 154 ms of a loaded machine missed its 150 ms lead
    (make test, four workers), and a test of what the watch does with a splice that
    comes in time failed. A test moves it to where the fold is (``started``)."""

    def __init__(self):
        self.published, self.starts = [], []
        self.time = time.monotonic()
        self.io = CellIO(publish_trajectory=self.publish, stop_arms=None, publish_strip=None,
                         now=lambda: self.time, log=logging.getLogger(__name__), estimate=None, plan=None)

    def publish(self, trajectory, start=None):
        self.published.append(trajectory)
        self.starts.append(start)


def estimate(stamped, **fields):
    return InFoldEstimate(header=Header(stamp=stamp(stamped)), **fields)


def test_a_fold_not_asking_for_it_is_open_loop_without_a_note(categories):
    loop = prepare_closed_loop(categories, FIRM, False, 'bvp', PARAMS, LEAD, candidate_of=None)
    assert not loop.active and not loop.notes and loop.current.name == 'firm'


@pytest.mark.parametrize('eta_t, method, note', [
    (FIRM, 'linear', 'closed loop needs the bvp method'),
    # Between firm's 1e5 and medium's 1.9e5: no category's trajectory.
    (1.5e5, 'bvp', 'eta_t = 1.5e+05 is no category\'s trajectory'),
])
def test_a_fold_that_cannot_be_closed_loop_says_why(categories, eta_t, method, note):
    loop = prepare_closed_loop(categories, eta_t, True, method, PARAMS, LEAD, candidate_of=None)
    assert not loop.active and len(loop.notes) == 1 and note in loop.notes[0]


def test_every_other_category_is_prepared_and_one_without_a_trajectory_is_named(categories):
    asked = []

    def candidate_of(category):
        asked.append(category.name)
        if category.name == 'stiff':
            raise FoldingCellError('planner (stiff): no answer')
        return category.name

    loop = prepare_closed_loop(categories, FIRM, True, '', PARAMS, LEAD, candidate_of)
    assert asked == ['pliable', 'medium', 'stiff']
    assert loop.active and set(loop.candidates) == {'pliable', 'medium'}
    assert loop.notes == ['closed loop: no stiff trajectory to switch to (planner (stiff): no answer)']
    assert (loop.min_frames, loop.max_replans, loop.timeout, loop.lead) == (10, 3, 2.0, LEAD)


def test_the_result_has_the_switches_the_last_forward_estimate_and_the_notes(categories):
    loop = prepare_closed_loop(categories, FIRM, False, 'bvp', PARAMS, LEAD, None)
    loop.switches.append(Switch(FIRM, 5.2e5, 'firm', 'pliable', 40, 12, 7.5, 3.5e5, 2.5e5, 4.5e5, 0.053,
                                'outside firm'))
    loop.observe(Reading(3.6e5, 2.6e5, 4.6e5, 30, 1.0), 'forward')
    loop.observe(Reading(9e5, 8e5, 1e6, 40, 2.0), 'backward_a')
    loop.notes.append('a note')
    result = ExecuteFold.Result(message='folded')
    report_closed_loop(loop, result)
    assert [s.new_category for s in result.switches] == ['pliable'] and result.final_eta_t == 5.2e5
    # The forward phase's last estimate, not the later one.
    assert (result.in_fold_eta, result.in_fold_eta_min, result.in_fold_eta_max) == (3.6e5, 2.6e5, 4.6e5)
    assert result.message == ('folded; re-planned at fold sample 40: eta_t 1e+05 -> 5.2e+05 (outside firm; '
                              '53 ms); a note')


def watch_of(cell, config, fold, categories):  # noqa: F811
    placement, motion, candidate = fold

    def candidate_of(category):
        if category.name != 'pliable':
            raise FoldingCellError(f'only pliable is prepared here, not {category.name}')
        return candidate

    loop = prepare_closed_loop(categories, FIRM, True, 'bvp', PARAMS, LEAD, candidate_of)
    recorder, in_fold = Cell(), MessageLog()
    watch = ClosedLoopWatch(loop, motion, FIRM, cell, placement, splice_settings(cell, config, 0.5, LEAD),
                            in_fold, RunningClock(0.1), recorder.io)
    return watch, in_fold, recorder


def test_only_this_folds_estimates_are_taken(cell, config, fold, categories):  # noqa: F811
    watch, in_fold, _ = watch_of(cell, config, fold, categories)
    in_fold.append(estimate(watch.start_stamp - 1.0, eta=9e5, eta_min=8e5, eta_max=1e6, frames=50))
    assert watch.take_estimates('approach', None, 0.0) == ''
    assert watch.loop.latest is None
    in_fold.append(estimate(watch.start_stamp + 0.5, **PLIABLE_READING))
    watch.take_estimates('forward', None, 0.0)
    assert watch.loop.latest.eta == 3.5e5 and watch.loop.at_forward_end.frames == 20


def test_estimates_that_stop_coming_are_warned_once_into_the_notes(cell, config, fold, categories):  # noqa: F811
    watch, _, _ = watch_of(cell, config, fold, categories)
    # The controller started at 0; a joint state stamped where estimates are expected.
    lifted = watch.expected_from + 0.1
    assert watch.take_estimates('forward', 0.0, lifted) == ''
    # in_fold_timeout of running time later (its step caps a gap at 0.1 s: tick through
    # it, until it has counted that long, however long a loaded machine takes).
    since = watch.running.tick()
    while watch.running.tick() < since + 2.0 + 0.5:
        time.sleep(0.05)
    warning = watch.take_estimates('forward', 0.0, lifted)
    assert 'no in-fold estimate for 2 s' in warning and watch.loop.notes[-1] == warning
    assert watch.take_estimates('forward', 0.0, lifted) == ''


def test_a_splice_is_published_and_a_rejected_one_goes_back_to_the_old_motion(cell, config, fold, categories):  # noqa: F811
    watch, in_fold, recorder = watch_of(cell, config, fold, categories)
    old_motion = watch.motion
    in_fold.append(estimate(watch.start_stamp + 0.5, **PLIABLE_READING))
    watch.take_estimates('forward', None, 0.0)
    # Decided 6 s into the fold, the forward phase (test_splice's decision).
    started = recorder.time - (old_motion.approach_duration + 6.0)
    event = watch.switch(started)
    assert event.startswith('re-planned: eta_t 1e+05 (firm) -> 5.2e+05 (pliable)')
    assert len(recorder.published) == 1 and watch.eta_t == 5.2e5 and watch.motion is not old_motion
    # The published rest starts at the controller's current state, then REPLAN_GAP on,
    # its time 0 stamped on the fold's timeline: when it was published.
    assert recorder.published[0].time[0] == 0.0 and recorder.published[0].time[1] >= REPLAN_GAP
    assert started + watch.replaced[1] == recorder.starts[0] == recorder.time
    assert watch.switch(started) is None, 'one splice at a time, until the controller answers'
    executing = ControllerStatus(state='executing')
    assert watch.answers(executing) and not watch.answers(ControllerStatus(state='done'))
    assert watch.answer(ControllerStatus(state='rejected', message='point 0: too fast'), started) == started
    assert watch.motion is old_motion and watch.eta_t == FIRM
    assert watch.loop.current.name == 'firm' and not watch.loop.active and not watch.loop.switches
    assert 'rejected the re-planned trajectory (point 0: too fast)' in watch.loop.notes[-1]
    assert not watch.answers(executing)


def test_a_splice_rejected_after_it_reached_the_controller_past_its_splice_is_planned_again(
        cell, config, fold, categories):  # noqa: F811
    watch, in_fold, recorder = watch_of(cell, config, fold, categories)
    old_motion = watch.motion
    in_fold.append(estimate(watch.start_stamp + 0.5, **PLIABLE_READING))
    watch.take_estimates('forward', None, 0.0)
    started = recorder.time - (old_motion.approach_duration + 6.0)
    watch.switch(started)
    splice_time = watch.loop.switches[-1].time
    # Delivered 0.19 s after it was published, past its splice (fresh-clone make test).
    came = started + splice_time + 0.05
    rejected = ControllerStatus(state='rejected', stamp=stamp(came), message='point 0: too fast')
    assert watch.answer(rejected, started) == started
    assert watch.motion is old_motion and watch.eta_t == FIRM and not watch.loop.switches
    assert watch.loop.active and watch.loop.lead > LEAD
    assert 'reached the controller' in watch.loop.notes[-1] and 'planning it again' in watch.loop.notes[-1]
    # The decision holds: the next check splices again, with the longer lead.
    recorder.time += 0.1
    assert watch.switch(started).startswith('re-planned: eta_t 1e+05 (firm) -> 5.2e+05 (pliable)')
    assert watch.loop.switches[-1].time >= recorder.time - started + watch.loop.lead - 1e-9


def test_an_executing_splice_moves_the_timeline_to_the_controllers_start(cell, config, fold, categories):  # noqa: F811
    watch, in_fold, recorder = watch_of(cell, config, fold, categories)
    in_fold.append(estimate(watch.start_stamp + 0.5, **PLIABLE_READING))
    watch.take_estimates('forward', None, 0.0)
    started = recorder.time - (watch.motion.approach_duration + 6.0)
    watch.switch(started)
    published = watch.replaced[1]
    # The controller started the spliced rest at 1000 s of its clock: the timeline's
    # origin is then when it would have started the whole spliced motion.
    origin = watch.answer(ControllerStatus(state='executing', stamp=stamp(1000.0)), started)
    assert origin == pytest.approx(1000.0 - published, abs=1e-9)
    assert watch.eta_t == 5.2e5 and watch.loop.switches[-1].new_category == 'pliable'
    assert math.isfinite(watch.loop.switches[-1].latency)
    # Published after the decision and, with REPLAN_GAP, before its splice (else it is late).
    # The decision's time on the timeline as the watch reckons it: ``started`` is rounded
    # (the clock at 3.3e4 s: 3.4e-12 s below approach_duration + 6.0 in a fresh-clone run).
    assert recorder.time - started <= published < watch.loop.switches[-1].time - REPLAN_GAP


# Issue 25: the strip's own trajectory. The categories cover (5e4, 5.2e5] (config/categories.yaml).
# The strip, eta_m = 3e4, stiffer than every category: its in-fold range at the
# end of the forward phase (demo) overlaps none.
STIFFER_READING = dict(eta=3.01e4, eta_min=2.92e4, eta_max=3.11e4, frames=40)


@pytest.mark.parametrize('reading, current', [
    (Reading(3.01e4, 2.92e4, 3.11e4, 40, 1.0), 'stiff'),
    # more pliable than the pliable category's 5.2e5
    (Reading(7.0e5, 6.8e5, 7.4e5, 40, 1.0), 'pliable'),
])
def test_a_range_outside_every_category_gives_the_strips_own_trajectory_at_its_pliable_end(
        categories, reading, current):
    start = next(c for c in categories.categories if c.name == current)
    target, reason = replan_target(categories, start, reading)
    assert target.name == OWN and target.eta_t == reading.eta_max  # issue 16's rule
    assert (target.eta_min, target.eta_max) == (reading.eta_min, reading.eta_max)
    assert 'overlaps no category' in reason and f'{reading.eta_max:.3g}' in reason
    # Later estimates inside the planned range keep it.
    assert replan_target(categories, target, Reading(3.05e4, 2.95e4, 3.15e4, 60, 2.0)
                         if current == 'stiff' else Reading(7.1e5, 6.9e5, 7.5e5, 60, 2.0))[0] is None


def test_no_own_trajectory_is_planned_for_a_range_not_yet_settled(categories):
    stiff = next(c for c in categories.categories if c.name == 'stiff')
    # The demo's closed-loop fold of the 3e4 strip 7 s into the motion: outside every
    # category, but four times wide; its pliable end 4.15e4 put the strip +3.6 mm
    # beyond the fixed edge. Planned once it is within OWN_RANGE_RATIO.
    assert replan_target(categories, stiff, Reading(1.46e4, 1.0e4, 4.15e4, 52, 1.0)) == (None, '')
    assert replan_target(categories, stiff, Reading(2.9e4, 2.75e4, 3.05e4, 120, 2.0))[0].name == OWN


def test_a_range_that_overlaps_a_category_switches_to_a_category_not_an_own_trajectory(categories):
    stiff = next(c for c in categories.categories if c.name == 'stiff')
    # [4.5e4, 5.5e4] reaches into stiff (5e4, 7.2e4]: no re-plan from stiff
    assert replan_target(categories, stiff, Reading(5e4, 4.5e4, 5.5e4, 40, 1.0))[0] is None


def own_watch(cell, config, fold, categories, plan_seconds):  # noqa: F811
    """The firm fold's watch whose own trajectory takes ``plan_seconds`` to plan (the
    test_splice candidate stands for it: the splice does not care whose path it is)."""
    placement, motion, candidate = fold
    asked = []

    def candidate_of(category):
        asked.append(category)
        if category.name != OWN:
            raise FoldingCellError(f'only the own trajectory here, not {category.name}')
        time.sleep(plan_seconds)
        return candidate

    loop = prepare_closed_loop(categories, FIRM, True, 'bvp', PARAMS, LEAD, candidate_of)
    recorder, in_fold = Cell(), MessageLog()
    watch = ClosedLoopWatch(loop, motion, FIRM, cell, placement, splice_settings(cell, config, 0.5, LEAD),
                            in_fold, RunningClock(0.1), recorder.io)
    in_fold.append(estimate(watch.start_stamp + 0.5, **STIFFER_READING))
    watch.take_estimates('forward', None, 0.0)
    return watch, recorder, asked


def test_the_own_trajectory_is_planned_while_the_arms_move_and_spliced_when_it_comes(
        cell, config, fold, categories):  # noqa: F811
    watch, recorder, asked = own_watch(cell, config, fold, categories, plan_seconds=0.3)
    started = recorder.time - (watch.motion.approach_duration + 6.0)
    event = watch.switch(started)
    # Asked for, not waited for: the watch goes on checking the arms meanwhile.
    assert event.startswith("planning the strip's own trajectory eta_t 3.11e+04 while folding on firm")
    assert not recorder.published and watch.eta_t == FIRM
    assert watch.switch(started) is None, 'one plan at a time'
    assert [c.eta_t for c in asked if c.name == OWN] == [3.11e4]
    deadline = time.monotonic() + 10.0
    while event is None or event.startswith('planning'):
        assert time.monotonic() < deadline
        time.sleep(0.05)
        event = watch.switch(started)
    assert event.startswith('re-planned: eta_t 1e+05 (firm) -> 3.11e+04 (own)')
    assert len(recorder.published) == 1 and watch.eta_t == 3.11e4
    switch = watch.loop.switches[-1]
    assert (switch.new_category, switch.new_eta_t, switch.old_category) == (OWN, 3.11e4, 'firm')
    assert 'overlaps no category' in switch.reason and 'while the arms moved' in switch.reason
    result = ExecuteFold.Result(message='folded')
    report_closed_loop(watch.loop, result)
    assert result.final_eta_t == 3.11e4 and result.switches[0].new_category == OWN


def test_an_own_trajectory_not_ready_before_the_forward_phase_ends_leaves_the_category_running(
        cell, config, fold, categories):  # noqa: F811
    watch, recorder, _ = own_watch(cell, config, fold, categories, plan_seconds=1.0)
    motion = watch.motion
    started = recorder.time - (motion.approach_duration + 6.0)
    assert watch.switch(started).startswith('planning')
    # The forward phase ends before the plan: the splice would fall after it.
    forward_end = max(t for t, phase in zip(motion.trajectory.time, motion.sample_phase) if phase == 'forward')
    late = recorder.time - forward_end
    event = watch.switch(late)
    assert 'was not ready before the forward phase ended' in event and 'folded on firm (1e+05)' in event
    assert not recorder.published and watch.eta_t == FIRM and not watch.loop.switches
    result = ExecuteFold.Result(message='folded')
    report_closed_loop(watch.loop, result)
    assert 'was not ready before the forward phase ended' in result.message and result.final_eta_t == 0.0
