"""``folding-cell categories``: design the fewest trajectory categories for a range."""

import sys


def run(args):
    from tqdm import tqdm

    from material_estimator.category_design import design_categories

    bar = tqdm(desc='simulating', unit='fold', file=sys.stderr, disable=args.json)

    def progress(done, total):
        bar.total = max(bar.total or 0, done)
        bar.update(done - bar.n)

    try:
        design, checked = design_categories(args.eta_min, args.eta_max, args.max_displacement,
                                            args.length, args.method, args.per_decade, progress)
    finally:
        bar.close()
    with open(args.output, 'w', encoding='utf-8') as handle:
        handle.write(design.to_yaml())
    return {'output': args.output, 'count': len(design.categories),
            'categories': [{'name': c.name, 'eta_t': c.eta_t, 'eta_min': c.eta_min,
                            'eta_max': c.eta_max} for c in design.categories],
            'worst_displacement': max((abs(c.displacement) for c in checked if c.accepted),
                                      default=0.0),
            'simulations': len(checked)}


def _human(result):
    lines = [f'{result["count"]} categories ({result["simulations"]} simulated folds), '
             f'written to {result["output"]}:']
    for c in result['categories']:
        lines.append(f'  {c["name"]:4s} eta_t {c["eta_t"]:9.3g}   covers ({c["eta_min"]:.3g}, '
                     f'{c["eta_max"]:.3g}]')
    lines.append(f'worst |d| inside the categories: {result["worst_displacement"] * 1e3:.2f} mm')
    return '\n'.join(lines)


def register(subparsers, common):
    parser = subparsers.add_parser(
        'categories', parents=[common],
        help='design the fewest trajectories (pliable end of each range) keeping |d| <= D')
    parser.add_argument('--eta-min', type=float, required=True, help='stiffest material [1/m^3]')
    parser.add_argument('--eta-max', type=float, required=True, help='most pliable material [1/m^3]')
    parser.add_argument('--max-displacement', type=float, required=True,
                        help='largest acceptable |d| [m], e.g. 0.01')
    parser.add_argument('--length', type=float, default=1.0, help='strip length [m] (default 1.0)')
    parser.add_argument('--method', default='bvp', choices=['bvp'],
                        help='trajectory method (material-aware only)')
    parser.add_argument('--per-decade', type=int, default=20,
                        help='materials simulated per decade of eta (default 20)')
    parser.add_argument('--output', default='categories-designed.yaml',
                        help='category YAML to write (the estimator accepts it)')
    parser.set_defaults(func=run, human=_human)
