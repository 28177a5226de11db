"""``folding-cell categories``: design the fewest trajectory categories for a range."""

import sys


def run(args):
    from tqdm import tqdm

    from folding_common.errors import InvalidInputError
    from folding_workcell.categories import load_categories
    from material_estimator.category_design import (check_categories, design_categories,
                                                    snap_free_range)

    bar = tqdm(desc='simulating', unit='fold', file=sys.stderr, disable=args.json)

    def progress(done, total):
        bar.total = max(bar.total or 0, done)
        bar.update(done - bar.n)

    try:
        if args.check:
            design = load_categories(args.check)
            checked = check_categories(design, args.method, args.per_decade, args.pliable_error,
                                       progress, args.friction, args.design_friction)
        else:
            if args.friction or args.design_friction:
                raise InvalidInputError('--friction and --design-friction check categories '
                                        '(--check FILE); the design is elastic')
            if None in (args.eta_min, args.eta_max, args.max_displacement):
                raise InvalidInputError('--eta-min, --eta-max and --max-displacement are needed '
                                        'to design (or --check FILE)')
            design, checked = design_categories(args.eta_min, args.eta_max,
                                                args.max_displacement, args.length, args.method,
                                                args.per_decade, progress, args.pliable_error)
            with open(args.output, 'w', encoding='utf-8') as handle:
                handle.write(design.to_yaml())
    finally:
        bar.close()
    categories = []
    for c in design.categories:
        mine = [m for m in checked if m.eta_t == c.eta_t and m.accepted]
        if args.check:
            # a check asks no bound: its materials of the range and the pliable ones
            mine = [m for m in mine if c.eta_min <= m.eta_m <= args.pliable_error * c.eta_t]
        free = snap_free_range(checked, c.eta_t)
        categories.append({
            'name': c.name, 'eta_t': c.eta_t, 'eta_min': c.eta_min, 'eta_max': c.eta_max,
            'worst_displacement': max((abs(m.displacement) for m in mine), default=0.0),
            'pliable_margin': max(m.eta_m for m in mine) / c.eta_t,
            'snapping_materials': sum(1 for m in mine if m.snaps),
            'snap_free_range': free,
            'snap_free_margin': None if free is None else free[1] / c.eta_t,
            'materials': [{'eta_m': m.eta_m, 'displacement': m.displacement, 'snaps': m.snaps}
                          for m in mine]})
    return {'output': None if args.check else args.output, 'checked': args.check,
            'count': len(design.categories), 'categories': categories,
            'worst_displacement': max((abs(c.displacement) for c in checked if c.accepted),
                                      default=0.0),
            'simulations': len(checked), 'friction': args.friction,
            'design_friction': args.design_friction}


def _human(result):
    where = f'checked in {result["checked"]}' if result['checked'] else f'written to {result["output"]}'
    friction = ''
    if result['friction'] or result['design_friction']:
        friction = (f'; fabrics with kappa_f {result["friction"]:g} 1/m, trajectories designed '
                    f'with {result["design_friction"]:g} 1/m')
    lines = [f'{result["count"]} categories ({result["simulations"]} simulated folds), {where}{friction}:']
    for c in result['categories']:
        free = ('its own material snaps' if c['snap_free_margin'] is None
                else f'snap-free up to {c["snap_free_margin"]:.2f} eta_t')
        lines.append(f'  {c["name"]:4s} eta_t {c["eta_t"]:9.3g}   covers ({c["eta_min"]:.3g}, '
                     f'{c["eta_max"]:.3g}], |d| <= {c["worst_displacement"] * 1e3:.2f} mm up to '
                     f'{c["pliable_margin"]:.2f} eta_t; {c["snapping_materials"]} of its materials '
                     f'snap, {free}')
    lines.append(f'worst |d| inside the categories: {result["worst_displacement"] * 1e3:.2f} mm')
    return '\n'.join(lines)


def register(subparsers, common):
    parser = subparsers.add_parser(
        'categories', parents=[common],
        help='design the fewest trajectories (pliable end of each range) keeping |d| <= D')
    parser.add_argument('--eta-min', type=float, help='stiffest material [1/m^3]')
    parser.add_argument('--eta-max', type=float, help='most pliable material [1/m^3]')
    parser.add_argument('--max-displacement', type=float, help='largest acceptable |d| [m], e.g. 0.01')
    parser.add_argument('--check', metavar='FILE',
                        help='instead of designing, fold every category of this YAML as designed '
                             '(its range and up to the pliable error) and report d and snaps')
    parser.add_argument('--length', type=float, default=1.0, help='strip length [m] (default 1.0)')
    parser.add_argument('--method', default='bvp', choices=['bvp', 'bvp-paper'],
                        help='trajectory method (material-aware only; default bvp)')
    parser.add_argument('--per-decade', type=int, default=20,
                        help='materials simulated per decade of eta (default 20)')
    parser.add_argument('--pliable-error', type=float, default=1.1,
                        help='estimates may be this factor too stiff: materials up to it times '
                             'eta_t must fold within D too (default 1.1)')
    parser.add_argument('--friction', type=float, default=0.0, metavar='KAPPA_F',
                        help='with --check: the materials are fabrics with this internal friction, '
                             'the friction curvature [1/m] (Table 1\'s kinds 18-53; default 0)')
    parser.add_argument('--design-friction', type=float, default=0.0, metavar='KAPPA_F',
                        help='with --check: each category\'s bvp trajectory designed for its eta_t '
                             'with this friction [1/m] (default 0, the elastic design)')
    parser.add_argument('--output', default='categories-designed.yaml',
                        help='category YAML to write (the estimator accepts it)')
    parser.set_defaults(func=run, human=_human)
