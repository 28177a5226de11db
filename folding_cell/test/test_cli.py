"""The ``./folding-cell`` entry point: usage errors and help."""

import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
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
