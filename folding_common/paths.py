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
    cache again inside the block, so the ones that waited read what the first built
    (:func:`built_once`).
    """
    with open(f'{path}.lock', 'w') as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        yield True


def built_once(path, load, build, wait=True):
    """``(entry, built)``: the cache entry ``path`` as ``load()`` reads it (None: not
    stored), else made by ``build()`` (which stores it) while held (:func:`building`)
    and read again once held, since the process held up may have built it.
    ``built`` says whether this call built it; with ``wait`` False, an entry another
    process is building gives ``(None, False)`` at once."""
    entry = load()
    if entry is not None:
        return entry, False
    with building(path, wait) as held:
        if not held:
            return None, False
        entry = load()
        if entry is not None:
            return entry, False
        return build(), True
