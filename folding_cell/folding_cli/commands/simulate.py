"""``folding-cell simulate``: fold a material along a planned trajectory (eq. 9)."""


def run(args):
    from folding_planner.simulation import simulate_fold
    from folding_planner.trajectories import plan_trajectory

    trajectory = plan_trajectory(args.eta_t, args.length, args.method)
    result = simulate_fold(trajectory, args.eta_m)
    return {'eta_t': trajectory.eta_t, 'eta_m': result.eta_m, 'length': result.length,
            'method': trajectory.method, 'displacement': result.displacement,
            'touched': result.touched, 'touch_s': result.touch_s, 'touch_x': result.touch_x,
            'snaps': result.jumps}


def _human(result):
    return (f'{result["method"]} trajectory for eta_t = {result["eta_t"]:g} folding eta_m = '
            f'{result["eta_m"]:g}: d = {result["displacement"] * 1e3:+.1f} mm '
            f'({len(result["snaps"])} snap(s))')


def register(subparsers, common):
    parser = subparsers.add_parser('simulate', parents=[common],
                                   help='displacement d when a material eta_m follows the trajectory of eta_t')
    parser.add_argument('--eta-t', type=float, required=True, help='trajectory material [1/m^3]')
    parser.add_argument('--eta-m', type=float, required=True, help='folded material [1/m^3]')
    parser.add_argument('--length', type=float, default=1.0, help='strip length [m] (default 1)')
    parser.add_argument('--method', choices=('bvp', 'linear', 'circular'), default='bvp')
    parser.set_defaults(func=run, human=_human)
