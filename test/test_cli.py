"""The ``./folding-cell`` entry point: usage errors and help."""

import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = os.path.join(ROOT, 'folding-cell')


def run(*args):
    return subprocess.run([CLI, *args], capture_output=True, text=True, timeout=120)


def test_help_lists_the_subcommands():
    result = run('--help')
    assert result.returncode == 0
    for command in ('bringup', 'bench'):
        assert command in result.stdout


@pytest.mark.parametrize('args', [(), ('no-such-command',), ('bench', '--repeats', 'many'),
                                  ('bringup', '--nodes', 'teapot'),
                                  ('bringup', '--set', 'nonsense')])
def test_bad_invocations_print_usage_and_exit_nonzero(args):
    result = run(*args)
    assert result.returncode != 0
    assert 'usage:' in result.stderr
    assert 'Traceback' not in result.stderr


def test_estimate_answers_a_cantilever_reading_outside_the_categories():
    import json

    # The reading: eta L^3 = 16 at a 0.1 m overhang hangs at 57.386 deg
    # (the heavy elastica; test_estimator checks it independently): eta = 1.6e4,
    # stiffer than every Table 1 category.
    result = run('estimate', '--cantilever', '--overhang', '0.1', '--angle', '57.386',
                 '--angle-uncertainty', '0.5', '--overhang-uncertainty', '0.001', '--json')
    assert result.returncode == 0, result.stderr
    found = json.loads(result.stdout)
    assert abs(found['eta_m'] / 1.6e4 - 1) < 0.01
    assert found['eta_m_min'] < 1.6e4 < found['eta_m_max']
    assert found['category'] == '' and found['eta_t'] == found['eta_m_max']
    assert 'outside every category' in found['note']


def test_estimate_refuses_a_reading_the_model_cannot_produce_naming_the_range():
    result = run('estimate', '--cantilever', '--overhang', '0.1', '--angle', '89')
    assert result.returncode != 0
    assert 'eta in [1e+03, 1e+06]' in result.stderr and 'Traceback' not in result.stderr


@pytest.mark.parametrize('args, message', [
    (('plan', '--eta-t', '1e5', '--method', 'linear', '--friction', '10'), 'bvp design only'),
    (('plan', '--eta-t', '1e5', '--friction', 'nan'), 'outside the valid range [0, 200] 1/m'),
    (('categories', '--eta-min', '5e4', '--eta-max', '5e5', '--max-displacement', '0.003',
      '--friction', '20'), '--friction and --design-friction check categories')])
def test_friction_where_it_does_not_apply_is_refused_before_any_work(args, message):
    result = run(*args)
    assert result.returncode != 0 and message in result.stderr, result.stderr
    assert 'Traceback' not in result.stderr
