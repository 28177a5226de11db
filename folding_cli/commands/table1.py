"""``folding-cell table1``: the paper's Table 1, simulated d next to the measured d, elastic
and with friction (published KES values, each fabric's eta identified from its h_m with
its friction, and a single value fitted to the table); with ``--trajectories`` each fabric
with its friction folded along every kind of trajectory (``folding_planner.fabric_folds``)."""


def run(args):
    from folding_planner.displacement_map import table_1_side_by_side, table_1_with_friction

    if args.trajectories:
        from folding_planner.fabric_folds import compare_trajectories, summary

        rows = compare_trajectories(progress=not args.json)
        return {'trajectory_rows': rows, 'summary': summary(rows)}
    rows = table_1_side_by_side()
    if args.elastic:
        return {'rows': rows}
    rows, fit = table_1_with_friction(rows, progress=not args.json)
    return {'rows': rows, 'friction_fit': fit}


def _trajectories_human(result):
    from folding_planner.fabric_folds import TRAJECTORIES

    labels = [how[0] for how in TRAJECTORIES]
    lines = [f'{"material":20s} {"kappa_f":>7s} {"eta_f":>8s} {"meas":>5s} ' + ' '.join(f'{label:>24s}' for label in labels),
             f'{"":20s} {"":7s} {"":8s} {"":5s} ' + ' '.join(f'{"fabric (snaps) elastic":>24s}' for _ in labels)]
    for r in result['trajectory_rows']:
        cells = []
        for label in labels:
            t = r['trajectories'][label]
            cells.append(f'{t["d_mm"]:+7.1f} ({t["snaps"] if t["snaps"] is not None else "-"}) '
                         f'{t["d_elastic_mm"]:+7.1f} ({t["snaps_elastic"] if t["snaps_elastic"] is not None else "-"})')
        lines.append(f'{r["material"]:20s} {r["kappa_f_per_m"]:7.1f} {r["eta_friction"]:8.3g} '
                     f'{r["d_measured_mm"]:5.0f} ' + ' '.join(f'{c:>24s}' for c in cells))
    lines.append('d in mm (l = 1 m) of the fabric (eta_f, kappa_f) and of the elastic strip eta_m, snaps in brackets')
    for label, s in result['summary'].items():
        lines.append(f'{label:24s} fabrics within 3 mm: {s["within_bound"]} of {s["folded"]}, rms {s["rms_mm"]:.1f} mm, '
                     f'worst {s["worst_mm"]:.1f} mm; snaps {s["snaps"]} (elastic strips {s["snaps_elastic"]})')
    return '\n'.join(lines)


def _human(result):
    if 'trajectory_rows' in result:
        return _trajectories_human(result)
    friction = 'friction_fit' in result
    lines = [f'{"material":20s} {"h_m":>4s} {"eta_m":>8s} {"eta_t":>8s} {"d meas":>7s} {"d sim":>7s} {"sim-meas":>8s}'
             + (f' {"kappa_f":>7s} {"eta_f":>8s} {"mu":>5s} {"d@eta_m":>7s} {"d hyst":>7s} {"band":>13s} {"loo":>6s}'
                if friction else '')]
    for r in result['rows']:
        line = (f'{r["material"]:20s} {r["h_m_mm"]:4d} {r["eta_m"]:8.2g} {r["eta_t"]:8.2g} '
                f'{r["d_measured_mm"]:7.1f} {r["d_simulated_mm"]:7.1f} {r["overestimate_mm"]:8.1f}')
        if friction:
            band = r['d_hysteresis_band_mm']
            band = f'{band[0]:6.1f}..{band[1]:5.1f}' if band else ''
            proxy = '' if r['friction_evidence'] != 'none' else f' (proxy: {r["friction_kind"]})'
            line += (f' {r["kappa_f_per_m"]:7.1f} {r["eta_friction"]:8.2g} {r["mu"]:5.2f}'
                     f' {r["d_hysteresis_table_eta_mm"]:7.1f} {r["d_hysteresis_mm"]:7.1f} {band:>13s}'
                     f' {r["loo_error_mm"]:6.1f}{proxy}')
        lines.append(line + (f'  ({r["error"]})' if r['error'] else ''))
    lines.append('d in mm; l = 1 m; negative: the grasped edge lands short of the fixed edge')
    if friction:
        fit = result['friction_fit']
        lines.append('eta_f: the eta whose free fold with friction has the h_m of eta_m\'s elastic fold; '
                     'd hyst: folded with (eta_f, kappa_f); d@eta_m: with kappa_f at Table 1\'s eta')
        lines.append(f'kappa_f = 2HB / (2B) [1/m] (KES, fabrics_kes.yaml), mu = kappa_f eta_f^(-1/3); '
                     f'fit to Table 1: kappa_f = {fit["kappa_f_per_m"]:.1f} per m, rms {fit["rms_mm"]:.1f} mm, '
                     f'leave-one-out rms {fit["loo_rms_mm"]:.1f} mm (loo: each fabric at the value fitted to the others)')
    return '\n'.join(lines)


def register(subparsers, common):
    parser = subparsers.add_parser('table1', parents=[common],
                                   help="Table 1 side by side: simulated vs measured displacement")
    parser.add_argument('--elastic', action='store_true',
                        help='the ideal elastic strip only (no friction: 18 s instead of about 8 min)')
    parser.add_argument('--trajectories', action='store_true',
                        help='each fabric with its friction folded along every kind of trajectory '
                             '(bvp-paper, bvp, linear, circular, bvp for its elastic eta, bvp designed '
                             'with its friction): which folds fabrics best (minutes)')
    parser.set_defaults(func=run, human=_human)
