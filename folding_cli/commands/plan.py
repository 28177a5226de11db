"""``folding-cell plan``: a folding trajectory for a material and strip length."""


def run(args):
    from dataclasses import asdict

    from folding_planner.trajectories import plan_trajectory

    trajectory = plan_trajectory(args.eta_t, args.length, args.method, args.samples,
                                 friction=args.friction)
    result = asdict(trajectory)
    result.pop('states')
    result.pop('state_phases')
    return result


def _human(result):
    phases = result['phase']
    counts = ', '.join(f'{p}: {phases.count(p)}' for p in dict.fromkeys(phases))
    lines = [f'{result["method"]} trajectory for eta_t = {result["eta_t"]:g} 1/m^3, '
             f'l = {result["length"]:g} m: {len(phases)} samples ({counts}); ends at '
             f'x = {result["x"][-1]:.4f} m, y = {result["y"][-1]:.4f} m, theta = {result["theta"][-1]:.3f} rad']
    if result.get('eta_design') is not None:
        lines.append(f'made of the states of eta = {result["eta_design"]:g} 1/m^3'
                     + (f', its touch shot folding eta_t with internal friction kappa_f = '
                        f'{result["friction"]:g} 1/m' if result.get('friction') else ''))
    stable = result.get('stable') or []
    if stable:
        lines.append(f'{stable.count(False)} of {len(stable)} samples with unstable states; '
                     f'its own material following it snaps {len(result["snaps"])} time(s)'
                     + ''.join(f'\n  at sample {snap["sample"]:.2f}: falls '
                               f'{snap["max_travel"] * 1e3:.1f} mm, lands ({snap["landed"]})'
                               for snap in result['snaps']))
    return '\n'.join(lines)


def register(subparsers, common):
    from folding_planner.trajectories import METHODS

    parser = subparsers.add_parser('plan', parents=[common],
                                   help='folding trajectory (grasped-edge poses) for eta_t and length')
    parser.add_argument('--eta-t', type=float, required=True, help='weight-to-stiffness ratio [1/m^3]')
    parser.add_argument('--length', type=float, default=1.0, help='strip length [m] (default 1)')
    parser.add_argument('--method', choices=METHODS, default='bvp',
                        help='bvp (with a stability margin), bvp-paper (the paper\'s), linear, circular')
    parser.add_argument('--samples', type=int, default=None, help='number of poses (default 400)')
    parser.add_argument('--friction', type=float, default=0.0, metavar='KAPPA_F',
                        help='bvp: design for a fabric of eta_t with this internal friction, the '
                             'friction curvature [1/m] (default 0, the ideal elastic strip)')
    parser.set_defaults(func=run, human=_human)
