"""``folding-cell demo``: the whole cell on fake hardware folds one strip.

Brings up every node (the fake hardware's strip twin gets the true material
``--eta-m``), waits until the cell's interface is up, sends a fold with the
operator's measured ``--h-m`` (so the executor asks the estimator for the
category), records the fold as an MCAP bag, stops the cell and prints the
report: with the bag, also the twin check (``folding_recorder.report.twin_check``:
the planned-path and executed-path d of the twin's material, their
difference and d per mm of path offset). Defaults: Table 1's denim,
h_m = 22 mm measured, true eta_m = 7.7e4 1/m^3. ``--twin-friction`` gives the
strip internal friction (the fold's outcome is the fabric's, with the ideal
elastic strip's beside it).

``--closed-loop`` folds the same strip twice, open loop and then closed loop
(the executor re-plans the rest of the fold from the in-fold estimate of the
fake hardware's strip camera), and reports both displacements and a PNG of
the in-fold estimate over both folds (``closed_loop_report``).

Every demo makes the estimator's in-fold tables for the strip's length first
(cached on disk: minutes the first time, then a load), so the in-fold estimate
is there from the first fold on (``_prepare_in_fold_tables``).
"""

import os
import sys
import time

from folding_cli.commands.fold import add_strip_arguments, strip_from_args


def run(args):
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from folding_cli.bringup import CellProcesses
    from folding_cli.fold_client import FoldClientError, format_report, send_fold

    strip = strip_from_args(args)
    os.makedirs('log', exist_ok=True)
    log_path = os.path.abspath(os.path.join('log', f'demo-{time.strftime("%Y%m%d-%H%M%S")}.log'))
    overrides = {'fake_hardware': [('eta_m', repr(float(args.eta_m))),
                                   ('friction_curvature', repr(float(args.twin_friction))),
                                   ('strip_length', repr(float(strip['length'])))]}
    if not args.no_bag:
        overrides['folding_executor'] = [('record_bags', 'true'),
                                         ('bag_dir', os.path.abspath(args.bag_dir))]
    say = (lambda text: None) if args.json else (lambda text: print(text, file=sys.stderr))
    _prepare_in_fold_tables(strip['length'], say)
    with open(log_path, 'w', encoding='utf-8') as log:
        cell = CellProcesses(overrides=overrides, stdout=log)
        say(f'demo: bringing up the cell on fake hardware (node logs: {log_path})')
        cell.start()
        try:
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            probe = rclpy.create_node('demo_probe')
            try:
                missing = _wait_until_up(cell, probe, args.ready_timeout, log_path)
            finally:
                probe.destroy_node()
                rclpy.try_shutdown()
            if missing:
                raise FoldClientError(f'the cell did not come up within {args.ready_timeout:g} s; '
                                      f'missing: {"; ".join(missing)} (see {log_path})')
            friction = (f', internal friction kappa_f = {args.twin_friction:g} 1/m' if args.twin_friction
                        else '')
            say(f'demo: folding a {strip["length"]:g} m x {strip["width"]:g} m strip, '
                f'measured h_m = {args.h_m * 1e3:.1f} mm, true eta_m = {args.eta_m:.3g} 1/m^3{friction}')
            if args.closed_loop:
                result = _open_and_closed_loop(strip, args, say)
            else:
                result = send_fold(strip, h_m=args.h_m, method=args.method, progress=not args.json)
        finally:
            codes = cell.stop()
    result.update({'h_m': args.h_m, 'eta_m': args.eta_m, 'twin_friction': args.twin_friction,
                   'node_exit_codes': codes,
                   'log': log_path})
    if args.closed_loop:
        from folding_cli.closed_loop_report import format_closed_loop_report

        args.human = format_closed_loop_report
        args.exit_code = 0 if result['open_loop']['success'] and result['closed_loop']['success'] else 1
        return result
    if result.get('bag_path'):
        from folding_recorder.mcap_bag import read_bag
        from folding_recorder.report import twin_check

        say('demo: checking the twin against the plan (offline simulations of the planned, the '
            'executed and the shifted planned path)')
        result['twin'] = twin_check(read_bag(result['bag_path']))
    args.human = format_report
    args.exit_code = 0 if result['success'] else 1
    return result


def _prepare_in_fold_tables(length, say):
    """The estimator's in-fold tables for ``length`` (built once, then from the disk cache),
    before the cell comes up, for every demo: the estimator builds them at start too, and
    a demo's cell stopped before they were done (a fold is 40 s) kept none, so on a fresh
    cache every demo's estimator took a whole core for its whole life and no demo reported
    an in-fold estimate."""
    from folding_workcell.categories import load_default_categories
    from material_estimator.in_fold_session import table_etas
    from material_estimator.in_fold_table import trajectory_tables

    etas = table_etas(load_default_categories())
    trajectory_tables(etas, length, progress=lambda eta_t: say(
        f'demo: in-fold table of eta_t = {eta_t:.3g} ({len(etas)} tables; cached after the first demo)'))


def _open_and_closed_loop(strip, args, say):
    """The same strip folded open loop, then closed loop; both results, the PNG."""
    from folding_cli.closed_loop_report import InFoldTrack, plot_in_fold_tracks
    from folding_cli.fold_client import send_fold
    from folding_workcell.categories import load_default_categories

    folds = []
    for label, closed in (('open loop', False), ('closed loop', True)):
        say(f'demo: {label} fold')
        track = InFoldTrack()
        result = send_fold(strip, h_m=args.h_m, method=args.method, progress=not args.json,
                           closed_loop=closed, on_feedback=track)
        folds.append((label, track, result))
    png = os.path.abspath(args.png)
    plot_in_fold_tracks(folds, args.eta_m, load_default_categories(), png,
                        f'in-fold estimate: measured h_m = {1e3 * args.h_m:.1f} mm, true eta_m = {args.eta_m:.3g}')
    return {'open_loop': folds[0][2], 'closed_loop': folds[1][2], 'png': png,
            'in_fold_track': [list(sample[:4]) for sample in folds[1][1].samples]}


def _wait_until_up(cell, probe, timeout, log_path):
    """Wait for the cell's interface; a node that exits ends the wait at once."""
    from folding_cli.cell_graph import wait_for_cell
    from folding_cli.fold_client import FoldClientError

    deadline = time.monotonic() + timeout
    while True:
        missing = wait_for_cell(probe, timeout=1.0)
        exited = cell.exited()
        if exited:
            with open(log_path, encoding='utf-8') as handle:
                last = [line.strip() for line in handle if line.strip()][-3:]
            raise FoldClientError(
                'node(s) stopped during start-up: '
                + ', '.join(f'{n} (exit {c})' for n, c in exited.items()) + '; ' + ' | '.join(last))
        if not missing or time.monotonic() > deadline:
            return missing


def register(subparsers, common):
    parser = subparsers.add_parser(
        'demo', parents=[common],
        help='bring up the cell on fake hardware, fold one strip, print a report')
    parser.add_argument('--h-m', type=float, default=0.022,
                        help='measured folded height [m] (default 0.022, Table 1 denim)')
    parser.add_argument('--eta-m', type=float, default=7.7e4,
                        help='true eta of the fake hardware\'s strip [1/m^3] (default 7.7e4)')
    parser.add_argument('--twin-friction', type=float, default=0.0, metavar='KAPPA_F',
                        help="internal friction of the fake hardware's strip, the friction curvature "
                             'kappa_f [1/m] (denim 40.4: `estimate --fabric-kind denim`); the outcome gives '
                             'the ideal elastic strip beside it (default 0: elastic)')
    parser.add_argument('--ready-timeout', type=float, default=90.0,
                        help='seconds to wait for the cell to come up (default 90)')
    parser.add_argument('--bag-dir', default='bags',
                        help='where the fold\'s MCAP bag goes (default ./bags)')
    parser.add_argument('--no-bag', action='store_true', help='do not record the fold')
    parser.add_argument('--closed-loop', action='store_true',
                        help='fold the strip open loop and then closed loop (re-planned from the in-fold '
                             'estimate); report both and a PNG of the estimate')
    parser.add_argument('--png', default='demo-closed-loop.png',
                        help='where --closed-loop draws the in-fold estimate (default ./demo-closed-loop.png)')
    add_strip_arguments(parser)
    parser.set_defaults(func=run)
