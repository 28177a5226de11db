"""``folding-cell estimate``: eta_m, its range and the trajectory to fold it with, from a
free fold or cantilever test."""

import math
import sys

from folding_cli.main import UsageError


def _human(result):
    lines = [f'method     {result["method"]}']
    if result['method'] == 'free_fold':
        lines.append(f'h_m        {result["h_m"] * 1e3:.2f} +- {result["uncertainty"] * 1e3:.2f} mm  '
                     f'(strip {result["length"]:g} m)')
    else:
        lines.append(f'reading    overhang {result["length"] * 1e3:.1f} +- '
                     f'{result["overhang_uncertainty"] * 1e3:.1f} mm, chord angle '
                     f'{math.degrees(result["angle"]):.2f} +- '
                     f'{math.degrees(result["angle_uncertainty"]):.2f} deg')
    lines.append(f'eta_m      {result["eta_m"]:.3g} 1/m^3  '
                 f'[{result["eta_m_min"]:.3g}, {result["eta_m_max"]:.3g}]')
    if result['method'] == 'cantilever':
        lines.append(f'Peirce     {result["eta_peirce"]:.3g} 1/m^3  (his approximation, for comparison)')
    lines.append(f'c          {result["bending_length"] * 1e3:.1f} mm bending length')
    if result['friction_kind']:
        lines.append(f'friction   {result["friction_kind"]}: kappa_f {result["friction_curvature"]:.3g} 1/m  '
                     f'[{result["friction_curvature_min"]:.3g}, {result["friction_curvature_max"]:.3g}]  '
                     f'({result["friction_source"]})')
        lines.append(f'eta_m      {result["eta_m_friction"]:.3g} 1/m^3 with that friction  '
                     f'[{result["eta_m_friction_min"]:.3g}, {result["eta_m_friction_max"]:.3g}]  '
                     f'(the category follows the elastic eta_m)')
    if result['category']:
        lines.append(f'category   {result["category"]}  (eta_t = {result["eta_t"]:.3g} 1/m^3)')
    else:
        lines.append(f'category   none  (eta_t = {result["eta_t"]:.3g} 1/m^3, its own trajectory)')
        lines.append(f'why        {result["note"]}')
    return '\n'.join(lines)


def run(args):
    from folding_workcell.categories import load_categories, load_default_categories
    from material_estimator.estimate import estimate_material, estimate_material_cantilever

    categories = load_categories(args.categories) if args.categories else load_default_categories()
    if args.cantilever and args.fabric_kind:
        raise UsageError('--fabric-kind is for a free fold reading (--h-m), not --cantilever')
    if args.cantilever:
        if args.overhang is None or args.angle is None:
            raise UsageError('--cantilever needs --overhang L and --angle DEG')
        result = estimate_material_cantilever(
            args.overhang, math.radians(args.angle), math.radians(args.angle_uncertainty),
            args.overhang_uncertainty, categories)
    else:
        if args.h_m is None:
            raise UsageError('give --h-m H (free fold test) or --cantilever')
        result = estimate_material(args.h_m, args.length, args.uncertainty, categories)
        if args.fabric_kind:
            result = _with_friction(result, args.fabric_kind, args.json)
    return result.as_dict()


def _with_friction(result, kind, quiet):
    from tqdm import tqdm

    from folding_planner.fabric_kinds import kind_friction
    from material_estimator.estimate import with_friction

    kind_friction(kind)  # an unknown kind is refused before the progress bar
    with tqdm(total=3, desc=f'eta with {kind}\'s friction', unit='inversion',
              file=sys.stderr, disable=quiet) as bar:
        return with_friction(result, kind, lambda done, total: bar.update(done - bar.n))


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
    parser.add_argument('--angle-uncertainty', type=float, default=0.5,
                        help='uncertainty of the chord angle [deg] (default 0.5)')
    parser.add_argument('--overhang-uncertainty', type=float, default=1e-3,
                        help='uncertainty of the overhang [m] (default 0.001)')
    parser.add_argument('--fabric-kind', metavar='KIND',
                        help='free fold: also eta with the internal friction of a fabric kind with '
                             'published KES values (folding_planner/fabrics_kes.yaml, e.g. denim); '
                             'about ten seconds')
    parser.add_argument('--categories', help='category YAML (default: config/categories.yaml)')
    parser.set_defaults(func=run, human=_human)
