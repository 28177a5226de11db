"""The closed-loop fold: when the in-fold estimate re-plans the rest of the fold.

The paper's categories (Sect. 4.4) fold every material of a range with the
trajectory at its pliable end. An operator's ``h_m`` puts the strip into a
category before anything moves; the in-fold estimate
(``material_estimator/in_fold_estimate``) says, while the forward phase lifts
the strip, which material it is. The fold is re-planned when

- the estimate's whole range lies outside the category being folded (its
  uncertainty included, so noise does not switch a fold),
- it rests on at least ``min_frames`` camera frames,
- the splice (``splice``) would start while the motion is still in its
  forward phase (afterwards the strip's shape says little more, and the
  backward phase lays it down: no time to change the path), and
- fewer than ``max_replans`` switches were made.

A re-plan that reaches the controller after its splice (the machine was slower
than the lead allows) changes nothing on the arms; the decision still holds,
so it is planned again at once with a longer lead (:meth:`ClosedLoop.late`),
for as long as the splice still falls in the forward phase.

The new trajectory is that of the category holding the pliable end of the
estimate's range, ``eta_max``: the paper's rule for a material known to lie in
a range (Sect. 4.1 and 4.4: a trajectory for a larger eta than the
material's costs less than one for a smaller eta). A range that overlaps no
category (a strip stiffer or more pliable than every one) is folded with the
strip's own trajectory, planned for the range's pliable end (issue 16's rule for
an estimate no category covers, :func:`own_target`) once the range is narrow
(``OWN_RANGE_RATIO``): the executor asks the
planner for it while the arms move (``closed_loop_watch``) and splices it in
like a category's when it comes before the forward phase ends. Without an estimate for
``timeout`` seconds of the forward phase once the strip is lifted enough to be
told apart (``estimates_expected_from``; a camera that stopped, an estimator
that is down) the fold goes on open loop with one warning.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from folding_common.errors import InvalidInputError
from folding_planner.clamped_strip import START_LIFT
from folding_planner.strip.model import Y_REST
from folding_workcell.categories import Category

# A re-plan that missed its splice is planned again with a lead this many times
# what the late one needed (its time and its transport), and at least this many
# times the lead it missed: a re-plan as slow again still makes it, and as the
# lead grows geometrically the end of the forward phase ends the attempts.
# Measured over DDS: 35-127 ms a re-plan on a quiet machine, and once more than
# splice_lead's 150 ms under CI's full suite on 2 cores.
LATE_LEAD_FACTOR = 2.0
# The name a switch to the strip's own trajectory gives its target (``FoldSwitch.new_category``).
OWN = 'own'
# The strip's own trajectory is planned once the in-fold range is this narrow
# (``eta_max / eta_min``). It is planned for the range's pliable end, and the strip
# may be as stiff as its other end; a strip stiffer than a bvp trajectory's eta_t
# lands beyond the fixed edge, measured over DDS (demo, eta_m = 3e4): +6.2 mm on
# 7.2e4 (2.4 times), +3.6 mm on 4.15e4 (1.38 times, an early range [1e4, 4.15e4]
# the own trajectory was planned for), about 0.6 mm more per 10 %. The estimator
# has tables for the categories' trajectories only, so after the splice no estimate
# refines it: a range this narrow keeps the strip within about 1 mm of its own
# trajectory's d. The demo's ranges narrow to it about 7 s into the forward phase
# (of 12 s), and settle at 1.06-1.08 by its end.
OWN_RANGE_RATIO = 1.12


@dataclass(frozen=True)
class Reading:
    """One in-fold estimate as the executor received it (``received``: the executor's
    running clock, ``running_clock``)."""

    eta: float
    eta_min: float
    eta_max: float
    frames: int
    received: float


@dataclass(frozen=True)
class Switch:
    """A re-plan (the fields of ``FoldSwitch.msg``)."""

    old_eta_t: float
    new_eta_t: float
    old_category: str
    new_category: str
    from_sample: int
    to_sample: int
    time: float
    eta: float
    eta_min: float
    eta_max: float
    latency: float
    reason: str


def estimates_expected_from(motion, length):
    """Time on ``motion``'s timeline from which in-fold estimates can come: the fold
    path's first sample lifted ``clamped_strip.START_LIFT`` of the strip's length
    (below it every material lies flat alike and the estimator has no table)."""
    lifted = np.flatnonzero(np.asarray(motion.path.y) - Y_REST >= START_LIFT * length)
    if lifted.size == 0:
        return math.inf
    s = motion.fold_sample_s[lifted[0]]
    return motion.approach_duration + float(np.interp(s, motion.fold.s, motion.fold.time))


def category_of_trajectory(categories, eta_t):
    """The category whose trajectory is ``eta_t`` (relative 1e-6), or None."""
    return next((c for c in categories.categories if abs(c.eta_t / eta_t - 1.0) <= 1e-6), None)


def nearest_category(categories, eta):
    """The category whose range is nearest ``eta`` in ``log eta``."""
    def gap(category):
        if category.contains(eta):
            return 0.0
        return min(abs(math.log(eta / category.eta_min)), abs(math.log(eta / category.eta_max)))

    return min(categories.categories, key=gap)


def overlaps(category, reading):
    """Whether the estimate's range meets ``category``'s ``(eta_min, eta_max]``."""
    return category.eta_min < reading.eta_max and reading.eta_min <= category.eta_max


def own_target(reading):
    """The strip's own trajectory for ``reading``: a ``Category`` named ``OWN`` planned at the
    range's pliable end (``eta_t = eta_max``) and covering the range, so that later
    estimates inside it keep it."""
    return Category(OWN, reading.eta_max, reading.eta_min, reading.eta_max)


def replan_target(categories, current, reading):
    """``(category, reason)`` to switch to, or ``(None, '')`` while the estimate's
    range overlaps the current category (module docstring). A range that overlaps no
    category gives the strip's own trajectory (:func:`own_target`)."""
    if overlaps(current, reading):
        return None, ''
    if not any(overlaps(category, reading) for category in categories.categories):
        if reading.eta_max > OWN_RANGE_RATIO * reading.eta_min:
            return None, ''  # not settled enough to plan the strip's own trajectory for
        target = own_target(reading)
        low, high = categories.eta_range
        where = (f'it overlaps no category (they cover ({low:.3g}, {high:.3g}]): its own trajectory, '
                 f'eta_t = {target.eta_t:.3g} (the range\'s pliable end)')
    else:
        try:
            target = categories.classify(reading.eta_max)
            where = f'its pliable end is {target.name} ({target.eta_min:.3g}, {target.eta_max:.3g}]'
        except InvalidInputError:
            target = nearest_category(categories, reading.eta_max)
            where = f'its pliable end is outside every category; the nearest is {target.name}'
    if target == current:
        return None, ''
    return target, (f'in-fold estimate {reading.eta:.3g} [{reading.eta_min:.3g}, {reading.eta_max:.3g}] '
                    f'1/m^3 from {reading.frames} frames lies outside {current.name} '
                    f'({current.eta_min:.3g}, {current.eta_max:.3g}]: {where}')


@dataclass
class ClosedLoop:
    """The closed-loop state of one fold.

    ``candidates`` maps a category name to its prepared ``splice.Candidate``;
    ``current`` is the category being folded (None: the fold's trajectory is
    no category's, and nothing is re-planned); ``lead`` [s] is how long after
    a decision its splice starts (``splice_lead``, longer after a late re-plan).
    """

    categories: object
    current: object
    candidates: dict
    min_frames: int
    max_replans: int
    timeout: float
    lead: float
    active: bool
    switches: list = field(default_factory=list)
    latest: Reading = None
    at_forward_end: Reading = None
    forward_since: float = None
    warned: bool = False
    notes: list = field(default_factory=list)
    # ``candidate_of(category)``: a ``splice.Candidate`` of a category's trajectory or
    # of the strip's own (``own_target``), planned on demand
    candidate_of: object = None

    def observe(self, reading, phase):
        """An estimate arrived while the fold was in ``phase``."""
        self.latest = reading
        if phase == 'forward':
            self.at_forward_end = reading

    def stale(self, phase, expected, now):
        """The warning, once, when no estimate came for ``timeout`` s of the forward
        phase since estimates are ``expected`` (``now`` on the readings' clock)."""
        if not self.active or phase != 'forward' or not expected or self.warned:
            return None
        if self.current is not None and self.current.name == OWN:
            # the estimator's tables follow the categories' trajectories: none comes now
            return None
        if self.forward_since is None:
            self.forward_since = now
        last = max(self.forward_since, self.latest.received if self.latest else -math.inf)
        if now - last <= self.timeout:
            return None
        self.warned = True
        return (f'closed loop: no in-fold estimate for {self.timeout:g} s of the forward phase '
                f'(is the strip camera publishing?); folding on open loop')

    def late(self, category, took, gap, splice_time, what='took'):
        """A re-plan to ``category`` that took ``took`` s and needs ``gap`` s to reach
        the controller missed its splice at ``splice_time`` [s]: the next attempt's
        lead (``LATE_LEAD_FACTOR``); the note saying so (``what`` the re-plan did in
        ``took``)."""
        missed = self.lead
        self.lead = LATE_LEAD_FACTOR * max(took + gap, missed)
        return (f'closed loop: the re-plan for {category} {what} {1e3 * took:.0f} ms, past its splice at '
                f'{splice_time:.2f} s ({1e3 * missed:.0f} ms lead); planning it again with a '
                f'{1e3 * self.lead:.0f} ms lead')

    def decide(self, motion, splice_index):
        """``(category, reason)`` to re-plan to now, or None (module docstring).
        ``splice_index`` is the sample of ``motion.trajectory`` the splice would start at."""
        reading = self.latest
        if (not self.active or self.current is None or reading is None or reading.frames < self.min_frames
                or len(self.switches) >= self.max_replans
                or splice_index >= len(motion.sample_phase) - 1
                or motion.sample_phase[splice_index] != 'forward'):
            return None
        target, reason = replan_target(self.categories, self.current, reading)
        if target is None or (target.name not in self.candidates and target.name != OWN):
            return None
        return target, reason
