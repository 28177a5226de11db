"""Executor core: grasp poses, IK and Ruckig timing of one fold path.

The path is the circular baseline (rigid half hinged at the fold line) at the
planner's resolution, 200 samples of a 1 m strip; the issue's budget for one
fold is 2 s.
"""

import functools
import math

import numpy as np

from folding_cli.bench import BenchCase

SAMPLES = 200
TARGET_S = 2.0


def circular_fold_path(length, samples):
    """Grasped edge of a rigid half turning about the hinge at x = l/2 by phi:
    ``x = l/2 (1 - cos phi), y = l/2 sin phi, theta = pi - phi``."""
    phi = np.linspace(0.0, math.pi, samples)
    return 0.5 * length * (1.0 - np.cos(phi)), 0.5 * length * np.sin(phi), math.pi - phi


@functools.lru_cache(maxsize=1)
def _cell():
    from folding_executor.cell import build_cell, load_cell_config
    from folding_executor.ik import IKSettings
    from folding_executor.timing import JointLimits

    config = load_cell_config()
    cell = build_cell(config)
    return (config, cell, IKSettings.from_config(config['ik']),
            JointLimits.from_config(config['joint_limits'], cell.joint_names))


def fold_motion(placement):
    """Everything the executor computes before publishing, for one fold."""
    from folding_executor.ik import solve_fold_ik
    from folding_executor.placement import assign_grasps, grasp_poses
    from folding_executor.timing import time_fold_path

    config, cell, ik_settings, limits = _cell()
    path = circular_fold_path(placement.length, SAMPLES)
    grasps = assign_grasps(placement, cell, config['placement']['two_arm_width'],
                           config['placement']['single_arm'])
    joint_path = solve_fold_ik(cell, grasp_poses(placement, grasps, cell.world_from_table, *path),
                               ik_settings)
    timing = config['timing']
    return time_fold_path(joint_path.q, *path, limits, timing['grasp_speed_max'],
                          timing['rotation_length'], timing['sample_period'])


def cases():
    from folding_executor.placement import StripPlacement

    def default_strip():
        return StripPlacement(**_cell()[0]['default_placement'])

    wide = StripPlacement(0.0, 0.0, 0.0, 0.6, 0.6)
    return [
        BenchCase(f'execution: 1 m strip, one arm, {SAMPLES} samples',
                  run=lambda: fold_motion(default_strip()), setup=_cell, target_s=TARGET_S),
        BenchCase(f'execution: 0.6 m sheet, two arms, {SAMPLES} samples',
                  run=lambda: fold_motion(wide), setup=_cell, target_s=TARGET_S),
    ]
