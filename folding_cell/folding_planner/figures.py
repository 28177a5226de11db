"""The paper's figures from the model: Fig. 3 (folded states), Fig. 4 (h_m against
eta), Fig. 5 (phases, linear and circular), Fig. 6 (trajectories per eta) and
Fig. 8 (the displacement map). Each function writes one PNG and returns its path.
"""

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, output):
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    _pyplot().close(fig)
    return str(output)


def folded_states_figure(output, etas=(1e3, 1e4, 1e5, 1e6), length=1.0):
    """Fig. 3: folded states (eq. 8) for several eta, near the fold."""
    from folding_planner.folded_state import maximal_height, solve_folded_state

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    state = None
    for eta in sorted(etas):
        state = solve_folded_state(eta, length, warm_start=state)
        ax.plot(state.x * 1e3, state.y * 1e3,
                label=f'eta = {eta:.0e} 1/m$^3$, h_m = {maximal_height(state) * 1e3:.1f} mm')
    ax.set_xlim(0.45 * length * 1e3, 0.85 * length * 1e3)
    ax.set_aspect('equal')
    ax.set_xlabel('x [mm] (fixed edge at x = l)')
    ax.set_ylabel('y [mm]')
    ax.set_title(f'Folded states (eq. 8), l = {length:g} m')
    ax.legend(fontsize=8)
    return _save(fig, output)


def hm_eta_figure(output, length=1.0):
    """Fig. 4: maximal height h_m of the folded strip against eta, with Table 1."""
    from folding_planner.folded_state import hm_curve

    etas = np.geomspace(1e3, 1e6, 31)
    heights = hm_curve(etas, length)
    table = [(12, 4.7e5), (14, 3.2e5), (16, 2.1e5), (17, 1.7e5), (18, 1.6e5), (19, 1.3e5),
             (20, 1.0e5), (21, 9.0e4), (22, 7.7e4), (25, 5.2e4)]
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(etas, heights * 1e3, label=f'model, l = {length:g} m')
    ax.semilogx([e for _, e in table], [h for h, _ in table], 'o', mfc='none',
                label='paper Table 1 (h_m, eta_m)')
    ax.set_xlabel('weight-to-stiffness ratio eta [1/m$^3$]')
    ax.set_ylabel('h_m [mm]')
    ax.set_title('Maximal height of the folded strip')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    return _save(fig, output)
