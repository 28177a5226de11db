"""A node ends with the process that started it, however that process ends.

A command stopped by a signal stops its nodes (``folding_cli.stopping``), but a
process killed with SIGKILL (or a test worker ended by its runner, a crash)
runs no handler: its nodes were re-parented to init and ran on, measured in
this repository's own test runs (a pytest worker stopped with SIGTERM left its
cell's three nodes running 11 min later, publishing joint states into a ROS
domain the next run's tests use).

So the starter holds the write end of a pipe (``lifeline``), each node it starts
the read end (``ENV`` names the descriptor, passed with ``pass_fds``). Only the
starter can write to it, so the read sees end-of-file exactly when the starter's
last descriptor closes, when it exits for whatever reason; the node then stops
itself as on Ctrl-C (``watch``). Not PR_SET_PDEATHSIG: it fires when the *thread*
that started the child ends, not the process (``folding_planner.library.init_worker``).
"""

import os
import threading

ENV = 'FOLDING_CELL_LIFELINE'


def lifeline():
    """``(read end, write end)``: the starter keeps the write end open while its nodes
    run and passes the read end to each (both not inherited by anything else)."""
    return os.pipe()


def child_environment(read_end, environment=None):
    """The environment of a node that holds ``read_end``."""
    return dict(os.environ if environment is None else environment, **{ENV: str(read_end)})


def watch(stop):
    """In a node: call ``stop()`` once the starter has ended (a daemon thread waiting on
    the lifeline); nothing without one (a node started by hand). The variable is
    removed, so processes the node starts do not watch the node's starter."""
    fd = os.environ.pop(ENV, None)
    if fd is None:
        return None
    fd = int(fd)
    os.set_inheritable(fd, False)

    def wait():
        try:
            while os.read(fd, 1):
                pass
        except OSError:
            pass
        stop()

    thread = threading.Thread(target=wait, name='lifeline', daemon=True)
    thread.start()
    return thread
