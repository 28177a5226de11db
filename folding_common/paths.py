"""Where the cell's files are: the installed config/ and the on-disk caches."""

import contextlib
import fcntl
import os

_SOURCE_CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config')


def config_dir():
    """folding_cell's ``config/``: the installed share directory when the
    workspace is sourced, else the source tree (ROS-free use of the core)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return _SOURCE_CONFIG
    try:
        return os.path.join(get_package_share_directory('folding_cell'), 'config')
    except (PackageNotFoundError, OSError):
        # OSError: AMENT_PREFIX_PATH unset, i.e. the workspace is not sourced.
        return _SOURCE_CONFIG


def config_path(name):
    return os.path.join(config_dir(), name)


def cache_dir(*parts):
    """``$FOLDING_CELL_CACHE`` or ``~/.cache/folding_cell``, created on demand."""
    root = os.environ.get('FOLDING_CELL_CACHE') or os.path.join(
        os.path.expanduser('~'), '.cache', 'folding_cell')
    path = os.path.join(root, *parts)
    os.makedirs(path, exist_ok=True)
    return path


@contextlib.contextmanager
def building(path, wait=True):
    """Hold the cache entry ``path`` while it is built: an exclusive lock on a file
    beside it, released when the block ends (or the process does, killed too). The
    block gets True once the entry is held; with ``wait`` False it gets False at once
    when another process holds it.

    Processes sharing a cache (the estimator and the planner of one cell, cells of
    concurrent test workers) each asked for the same entry at once and each built
    it: the in-fold tables of a 1 m strip are 65 s of a core. A builder checks the
    cache again inside the block, so the ones that waited read what the first built.
    """
    with open(f'{path}.lock', 'w') as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        yield True
