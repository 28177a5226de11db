"""``folding-cell estimate``: eta_m and its category from a free fold or cantilever test."""

import math

from folding_cli.main import UsageError


def _human(result):
    lines = [f'method     {result["method"]}']
    if result['method'] == 'free_fold':
        lines.append(f'h_m        {result["h_m"] * 1e3:.2f} mm  (strip {result["length"]:g} m)')
        lines.append(f'eta_m      {result["eta_m"]:.3g} 1/m^3  '
                     f'[{result["eta_m_min"]:.3g}, {result["eta_m_max"]:.3g}]')
    else:
        lines.append(f'eta_m      {result["eta_m"]:.3g} 1/m^3  '
                     f'(Peirce\'s approximation: {result["eta_peirce"]:.3g})')
    lines.append(f'c          {result["bending_length"] * 1e3:.1f} mm bending length')
    lines.append(f'category   {result["category"]}  (eta_t = {result["eta_t"]:.3g} 1/m^3)')
    return '\n'.join(lines)


def run(args):
    from material_estimator.categories import load_categories, load_default_categories
    from material_estimator.estimate import estimate_material, estimate_material_cantilever

    categories = load_categories(args.categories) if args.categories else load_default_categories()
    if args.cantilever:
        if args.overhang is None or args.angle is None:
            raise UsageError('--cantilever needs --overhang L and --angle DEG')
        result = estimate_material_cantilever(args.overhang, math.radians(args.angle), categories)
    else:
        if args.h_m is None:
            raise UsageError('give --h-m H (free fold test) or --cantilever')
        result = estimate_material(args.h_m, args.length, args.uncertainty, categories)
    return result.as_dict()


def register(subparsers, common):
    parser = subparsers.add_parser(
        'estimate', parents=[common],
        help='estimate eta_m and its trajectory category from a free fold or cantilever test')
    parser.add_argument('--h-m', type=float, help='measured folded height [m] (free fold test)')
    parser.add_argument('--length', type=float, default=1.0, help='strip length [m] (default 1.0)')
    parser.add_argument('--uncertainty', type=float, default=0.5e-3,
                        help='uncertainty of h_m [m] (default 0.0005)')
    parser.add_argument('--cantilever', action='store_true', help='cantilever bending test')
    parser.add_argument('--overhang', type=float, help='cantilever overhang length [m]')
    parser.add_argument('--angle', type=float, help='cantilever tip chord angle [deg]')
    parser.add_argument('--categories', help='category YAML (default: config/categories.yaml)')
    parser.set_defaults(func=run, human=_human)
