"""The trajectory library: planned trajectories cached on disk (issue 5).

Planning a material-aware trajectory takes a BVP continuation; a cell folds
the same few categories all day. Each trajectory is stored once, keyed by
everything that determines it: eta_t, strip length, method and the strip
model's version (a new model version never answers from an old file). Files
are written to a temporary name and renamed, so a reader never sees half a
file, and concurrent planners can share one library: a trajectory one of them is
planning is waited for by the others (``paths.built_once``), not planned again.
"""

import importlib
import json
import multiprocessing
import os
import signal
import threading
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import resource_tracker
from dataclasses import dataclass

import numpy as np

from folding_common.errors import InvalidInputError
from folding_common.paths import built_once, cache_dir
from folding_planner.simulation import Snap
from folding_planner.strip.model import MODEL_VERSION
from folding_planner.trajectories import FoldTrajectory, plan_trajectory

ARRAY_FIELDS = ('x', 'y', 'theta')


def library_key(eta_t, length, method, model_version):
    """File stem for one trajectory; eta_t to 6 significant digits, length to 0.1 mm."""
    return f'{method}_eta{float(eta_t):.5e}_L{float(length):.4f}_{model_version}'


@dataclass
class TrajectoryLibrary:
    root: str

    @classmethod
    def default(cls):
        return cls(cache_dir('trajectories'))

    def _path(self, eta_t, length, method):
        return os.path.join(self.root, library_key(eta_t, length, method, MODEL_VERSION) + '.npz')

    def load(self, eta_t, length, method):
        """The stored trajectory, or None when it is not in the library."""
        path = self._path(eta_t, length, method)
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data['meta']))
                arrays = {name: np.array(data[name]) for name in ARRAY_FIELDS}
                phase = [str(p) for p in data['phase']]
        except (OSError, KeyError, ValueError):
            return None

        margin = meta.get('stability_margin', [])
        return FoldTrajectory(eta_t=meta['eta_t'], length=meta['length'], method=meta['method'],
                              model_version=meta['model_version'], phase=phase, **arrays,
                              eta_design=meta.get('eta_design'), stability_margin=margin,
                              stable=[None if m is None else m > 0.0 for m in margin],
                              snaps=[Snap(**snap) for snap in meta.get('snaps', [])])

    def store(self, trajectory):
        if trajectory.friction:
            # keyed by eta_t, length and method: a fabric's design would stand in for the elastic one
            raise InvalidInputError('the trajectory library keeps elastic designs only, not one '
                                    f'designed with friction {trajectory.friction:g} 1/m')
        path = self._path(trajectory.eta_t, trajectory.length, trajectory.method)
        from dataclasses import asdict

        meta = {name: getattr(trajectory, name)
                for name in ('eta_t', 'length', 'method', 'model_version', 'eta_design',
                             'stability_margin')}
        meta['snaps'] = [asdict(snap) for snap in trajectory.snaps]
        tmp = f'{path}.{os.getpid()}.tmp.npz'
        np.savez(tmp, meta=json.dumps(meta), phase=np.array(trajectory.phase, dtype=str),
                 **{name: np.asarray(getattr(trajectory, name)) for name in ARRAY_FIELDS})
        os.replace(tmp, path)
        return path

    def plan(self, eta_t, length, method='bvp', executor=None):
        """(trajectory, from_cache): the stored one, or a new one planned and stored
        (``executor``: a pool of two processes planning it, ``plan_trajectory``)."""
        def plan_and_store():
            trajectory = plan_trajectory(eta_t, length, method, executor=executor)
            self.store(trajectory)
            return trajectory

        trajectory, planned = built_once(self._path(eta_t, length, method),
                                         lambda: self.load(eta_t, length, method), plan_and_store)
        return trajectory, not planned


def start_workers(processes, module):
    """A pool of ``processes`` spawned workers (:func:`init_worker`), started now, each
    having imported ``module``: a node's pool starts with the node.

    A ProcessPoolExecutor of the spawn context starts a worker per job submitted while
    none is idle, so left alone it started the planner's workers on the first plan the
    library did not hold (a 61 MiB RSS step in mid-operation, the workers' imports on
    that plan's time). One import job per worker, submitted together, starts them all:
    none is idle before its job is done. Spawned, not forked: a fork copies no thread
    but the one forking, and rclpy's DDS threads hold locks the child then needs.

    The workers are spawned with SIGINT blocked in this thread, a mask the children
    inherit: a SIGINT to the node's group in the second or so before a worker's
    initializer ignores it (Python starting, the node's module imported again by
    spawn) raised KeyboardInterrupt there, and a cell stopped just after it came up
    printed the worker's traceback (make test on four workers, test_cell_interface's
    SIGTERM). The node's own SIGINT goes to its other threads meanwhile.
    multiprocessing's resource tracker is started first: starting it unblocks SIGINT
    in the thread that asks for it (``resource_tracker.ensure_running``), which the
    pool's first lock does."""
    resource_tracker.ensure_running()
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        pool = ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context('spawn'),
                                   initializer=init_worker)
        for _ in range(processes):
            pool.submit(importlib.import_module, module)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
    return pool


def init_worker():
    """Initializer of a node's worker process (the planner's pool, the fake hardware's
    twin).

    Ctrl-C and the bring-up's SIGINT reach the whole process group; the node stops
    its pool, the workers must not die first: they ignore SIGINT. And a worker ends
    with its node: a node killed alone (``kill -9 PID``, the OOM killer) never stops
    its pool, and every worker holds the pool's queue open for the others, so none
    of them sees the queue end; measured, the workers and multiprocessing's resource
    tracker were still running 60 s after the planner's SIGKILL. multiprocessing's
    parent sentinel (a pipe whose other end only the node holds) ends when the node
    does, whichever of its threads spawned the worker; the tracker ends when the node
    and the workers, the holders of its pipe, have. Not PR_SET_PDEATHSIG: it fires
    when the *thread* that spawned the worker ends, and a pool spawns its workers from
    the thread that submits a job (an executor thread; test_node_kill).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Born with SIGINT blocked (start_workers): one that came meanwhile is dropped now.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    threading.Thread(target=_end_with, args=(multiprocessing.parent_process(),),
                     name='end with the node', daemon=True).start()


def _end_with(parent):
    parent.join()
    os._exit(1)


def stop_workers(pool, kill):
    """Stop a node's worker pool and join it, before the node returns.

    ``kill``: end the workers at once (the job they compute has nobody to go to once
    the node stops; its future fails with ``BrokenProcessPool``), else each ends after
    its job. The queued jobs are cancelled.

    Joined here, not left to the interpreter's exit: CPython 3.12's ``_python_exit``
    (concurrent/futures/process.py) writes to every pool's wake-up pipe that is still
    open, without the pool's lock, while the pool's manager thread may be closing it.
    The write then fails with EBADF, a traceback at the node's exit (CI: the fake
    hardware, shut down without waiting, at the cell's SIGTERM), or the exit
    deadlocks (the planner's workers killed by a SIGTERM to the process group, its
    module docstring). A joined pool's pipe is closed, and ``_python_exit`` skips it.
    """
    if kill:
        # The pool's workers are the node's only multiprocessing children.
        for worker in multiprocessing.active_children():
            worker.kill()
    pool.shutdown(wait=True, cancel_futures=True)


def plan_on_workers(pool, root, eta_t, length, method, use_library):
    """One trajectory planned on a node's ``pool``, through the library at ``root`` when
    ``use_library``: a ``bvp`` trajectory's build and simulation in one worker, the
    stability of its states beside them in the other (``trajectories.stable_bvp_trajectory``);
    other methods as one job (``plan_in_worker``). Runs in the thread that waits for it."""
    if method != 'bvp':
        return pool.submit(plan_in_worker, root, eta_t, length, method, use_library).result()
    if use_library:
        return TrajectoryLibrary(root).plan(eta_t, length, method, executor=pool)[0]
    return plan_trajectory(eta_t, length, method, executor=pool)


def plan_in_worker(root, eta_t, length, method, use_library):
    """A planning worker's job: one trajectory, through the library at ``root``
    when ``use_library``. Kept free of ROS so that a spawned worker imports
    only the planner's core."""
    if use_library:
        return TrajectoryLibrary(root).plan(eta_t, length, method)[0]
    return plan_trajectory(eta_t, length, method)
