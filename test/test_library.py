"""The trajectory library: stored once, keyed by everything that determines it."""

import os
import signal
import subprocess
import sys
import time

import dataclasses

import numpy as np
import pytest

from folding_common.errors import InvalidInputError
from folding_common.paths import building
from folding_cli.soak import children
from folding_planner.library import TrajectoryLibrary, library_key, start_workers, stop_workers


def test_a_stored_trajectory_comes_back_identical(tmp_path):
    library = TrajectoryLibrary(str(tmp_path))
    planned, cached = library.plan(1e5, 1.0, 'circular')
    assert not cached
    again, cached = library.plan(1e5, 1.0, 'circular')
    assert cached
    for name in ('x', 'y', 'theta'):
        np.testing.assert_array_equal(getattr(again, name), getattr(planned, name))
    assert again.phase == list(planned.phase)
    assert (again.eta_t, again.length, again.method, again.model_version) == \
        (planned.eta_t, planned.length, planned.method, planned.model_version)


def test_a_design_with_friction_is_not_stored_under_the_elastic_key(tmp_path):
    # the key has no friction: stored, a fabric's bvp would come back as the elastic one
    library = TrajectoryLibrary(str(tmp_path))
    planned, _ = library.plan(1e5, 1.0, 'circular')
    with pytest.raises(InvalidInputError, match='elastic designs only'):
        library.store(dataclasses.replace(planned, friction=40.4))
    assert library.load(1e5, 1.0, 'circular').friction == 0.0


def test_key_separates_every_input():
    base = library_key(1e5, 1.0, 'bvp', 'v1')
    assert len({base, library_key(1.01e5, 1.0, 'bvp', 'v1'), library_key(1e5, 0.5, 'bvp', 'v1'),
                library_key(1e5, 1.0, 'linear', 'v1'), library_key(1e5, 1.0, 'bvp', 'v2')}) == 5


def test_a_damaged_file_is_a_miss_not_an_error(tmp_path):
    library = TrajectoryLibrary(str(tmp_path))
    path = library.store(library.plan(2e5, 1.0, 'linear')[0])
    with open(path, 'wb') as handle:
        handle.write(b'not a numpy archive')
    assert library.load(2e5, 1.0, 'linear') is None
    assert library.plan(2e5, 1.0, 'linear')[1] is False


def blocked_on(path):
    """How many processes wait for the flock of ``path`` (``/proc/locks``: a waiter's
    line starts with ``->`` and names the file's device and inode)."""
    inode = os.stat(path).st_ino
    with open('/proc/locks', encoding='ascii') as locks:
        return sum(1 for line in locks
                   if '->' in line.split()[1:2] and line.split()[6].endswith(f':{inode}'))


def test_planners_sharing_a_library_plan_a_trajectory_once(tmp_path):
    # Two processes asking for the same missing trajectory at once: the one that takes
    # the entry's lock plans it, the other waits and reads it (paths.building). The
    # test holds the lock until both wait, so both have found the entry missing.
    library = TrajectoryLibrary(str(tmp_path))
    entry = library._path(1e5, 1.0, 'circular')
    ask = ('import sys; from folding_planner.library import TrajectoryLibrary; '
           f'print(TrajectoryLibrary({str(tmp_path)!r}).plan(1e5, 1.0, "circular")[1])')
    with building(entry):
        planners = [subprocess.Popen([sys.executable, '-c', ask], stdout=subprocess.PIPE, text=True)
                    for _ in range(2)]
        deadline = time.monotonic() + 60.0
        while blocked_on(f'{entry}.lock') < 2:
            assert time.monotonic() < deadline, 'the planners never waited for the entry'
            assert all(p.poll() is None for p in planners), 'a planner did not wait for the entry'
            time.sleep(0.05)
    from_cache = sorted(p.communicate(timeout=60)[0].strip() for p in planners)
    assert from_cache == ['False', 'True']


def test_an_entry_being_built_elsewhere_is_skipped_when_asked_not_to_wait(tmp_path):
    # in_fold_table.trajectory_tables' first pass: what another process builds is left
    # to it, so two processes needing the same tables build half each.
    entry = str(tmp_path / 'entry')
    ask = ('from folding_common.paths import building\n'
           f'with building({entry!r}, wait=False) as held: print(held)')
    with building(entry):
        busy = subprocess.run([sys.executable, '-c', ask], capture_output=True, text=True, timeout=60)
    free = subprocess.run([sys.executable, '-c', ask], capture_output=True, text=True, timeout=60)
    assert (busy.stdout.strip(), free.stdout.strip()) == ('False', 'True'), busy.stderr + free.stderr


def test_workers_sent_sigint_while_they_start_keep_running_without_a_traceback(capfd):
    """The bring-up's SIGINT reaches a node's whole process group, its workers too, also
    in the second after they were spawned, before their initializer ignores it
    (start_workers): then a worker died in spawn's bootstrap with KeyboardInterrupt,
    and its traceback was in the output of a cell stopped just after it came up."""
    before = set(children(os.getpid()))
    pool = start_workers(2, 'folding_planner.simulation')
    try:
        # start_workers does not wait for the workers: they are still starting Python.
        workers = set(children(os.getpid())) - before
        assert workers, 'no worker process found'
        for pid in workers:
            os.kill(pid, signal.SIGINT)
        answered = {pool.submit(os.getpid).result(timeout=120) for _ in range(8)}
        assert answered <= workers
    finally:
        stop_workers(pool, kill=False)
    assert 'KeyboardInterrupt' not in capfd.readouterr().err
