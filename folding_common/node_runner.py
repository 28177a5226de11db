"""Run one node of the cell: parameters checked first, clean stop on signals.

Stop: the executor spins in a thread of its own; the main thread waits for it
and for a stop signal. SIGINT and SIGTERM only note the stop (:class:`StopSignals`);
the main thread then completes the future the spin waits on and wakes the
executor, the spin returns, the node is destroyed, so stopping a node prints no
traceback and leaves no thread behind.

Why a flag and a wake, not an exception: an exception raised by a signal
handler lands at whatever bytecode the main thread runs, and a spinning main
thread runs rclpy's executor, inside ``threading``'s locks. Raised there, it
left a lock unreleased: measured in fresh-clone ``make test`` runs beside a
busy core, the recorder's SIGINT once ended in "release unlocked lock" (exit 1)
and once in a process that closed its bag and then never exited (60 s; its
interpreter's exit joined an executor thread waiting on such a lock). While
the node is built nothing spins yet, so there a signal still raises
KeyboardInterrupt: a node stopped while it loads stops at once.

Why the wake: rclpy's own handlers, installed over these by ``rclpy.init``,
call them, then wake the executor (a guard condition) and only then shut the
context down. An executor woken before the shutdown finds the context valid and
waits again, with no timeout, and a node that nothing else wakes (the planner:
no timer, no subscription) never stops. Python calls a handler on SIGINT only
when the process did not start with SIGINT ignored, and a non-interactive shell
starts its background jobs so (POSIX), and everything they start: a CI run's
nodes. Measured there (planner started with SIGINT ignored, idle, stopped as
``CellProcesses.stop`` does): 6 of 60 were still spinning 10 s after SIGINT,
the main thread in ``rcl_wait``; SIGTERM then ended 5 and left one deadlocked
in its interpreter's exit (-9 after SIGKILL; ``folding_planner.node``). So
StopSignals installs the handlers whatever the process inherited, and the main
thread wakes the executor after the stop's future is done, until the spin has
returned (test_reliability_stop).

After the spin has returned a further signal changes nothing, so
``destroy_node`` runs to its end; the interpreter's exit then joins the
executor's threads and a process pool's manager thread, so ``destroy_node`` must
end the work they wait for rather than wait for it (``folding_planner.node``:
its running plans).

A node that has not ended by the time a SIGTERM follows the stop is stuck
somewhere, and where is what its starter needs to know: from the first stop
signal on, SIGTERM writes every thread's stack to stderr (``faulthandler``, from
the signal itself, so also when the main thread waits in C code holding the
interpreter's lock, as the planner's deadlocked exit above did) before the
handlers it had run as before. ``CellProcesses.stop`` sends SIGTERM only to a
node still running 10 s after SIGINT; in a fresh-clone run beside a busy core an
executor needed SIGKILL after six clean folds and left no clue.

Memory: glibc's malloc keeps what a fold frees for the next one, but two of its
defaults let that free space grow instead of being reused. Each thread that
allocates gets an arena of its own (up to 8 per core), and a fold runs in
whichever of the executor's threads takes it, so every arena grows to a fold's
peak in turn; and its mmap threshold rises to the size of any block it has
freed (up to 32 MiB), after which a fold's large buffers (a trajectory's CDR,
numpy arrays) come from the heaps too and leave holes. Measured (mallinfo2,
executor): with the defaults the space malloc kept free grew from 3.3 to 7.4 MiB
over 20 folds while its blocks in use grew 0.5 MiB; with two arenas shared by
all threads and a fixed threshold (:func:`configure_malloc`) its heap grew
1.3 MiB over 55 folds. What RSS still gains comes in steps of Python's own
allocator (1 MiB arenas that a fold's transient objects once needed), not from
objects kept: ``./folding-cell soak``.

The arena limit only holds for arenas made after it is set: a thread's first
malloc makes one, and numpy's and scipy's OpenBLAS start their threads when
imported. Set in ``run_node`` (after the node module's imports), it left the
executor with three arenas, not two (malloc_info: importing
``folding_executor.node`` starts four threads and makes two arenas). So this
module sets it when imported, and every node module imports it first.

Two arenas, not one: with the main arena alone the executor's RSS rose by 0.6,
6.3 and 8.0 MiB from fold 5 in three soaks of the same goals (``./folding-cell
soak``, 40, 40 and 100 folds), by 1.6 MiB with two (40 folds).
"""

import ctypes
import faulthandler
import os
import signal
import sys
import threading

from folding_common import lifeline
from folding_common.errors import FoldingCellError
from folding_common.params import (
    ParameterFileError, params_file_from_args, validate_overrides, validate_params_file)


# glibc malloc.h: mallopt's parameters.
M_MMAP_THRESHOLD = -3
M_ARENA_MAX = -8
MALLOC_ARENAS = 2
# [bytes] Blocks from this size on are mapped and unmapped on their own (setting it
# also stops glibc raising it); 64 KiB: what the measurement above used.
MMAP_THRESHOLD = 64 * 1024


def configure_malloc(arenas=MALLOC_ARENAS, mmap_threshold=MMAP_THRESHOLD):
    """``mallopt`` as the ``MALLOC_ARENA_MAX`` and ``MALLOC_MMAP_THRESHOLD_`` environment
    variables would set it; True when it could (glibc only)."""
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (AttributeError, OSError):
        return False
    return bool(mallopt(M_ARENA_MAX, arenas)) and bool(mallopt(M_MMAP_THRESHOLD, mmap_threshold))


# Before the node module's other imports start a thread (module docstring).
configure_malloc()


class StopSignals:
    """The Python handler of SIGINT and SIGTERM (module docstring): KeyboardInterrupt
    while the node is built, then only the first signal's name in :attr:`requested`.
    Installed before ``rclpy.init``, whose handlers call it."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested = None
        self.raising = True
        for signum in self.SIGNALS:
            signal.signal(signum, self)

    def __call__(self, signum, frame):
        if self.requested is None:
            self.requested = signal.Signals(signum).name
            # chained: rclpy's handler (and this one) still run after the stacks
            faulthandler.register(signal.SIGTERM, all_threads=True, chain=True)
        if self.raising:
            raise KeyboardInterrupt(self.requested)

    def spinning(self):
        """The executor is about to spin: signals raise nothing from now on."""
        self.raising = False


# [s] How long a stop signal waits at most for the main thread to act on it: the
# period of its check between the waits for the spin thread (a signal interrupts a
# wait only to run the handler, which then goes on waiting, PEP 475).
STOP_CHECK_PERIOD = 0.1


class Spin(threading.Thread):
    """``executor.spin_until_future_complete(stop)`` in a thread of its own, where
    ``stop`` completes with the node's own ``done`` future or on :meth:`stop`; what the
    spin raised, or the exception ``done`` ended with (a thread of the node's own that
    failed), is raised again by :meth:`result`."""

    def __init__(self, executor, done=None):
        from rclpy.task import Future

        super().__init__(name='spin')
        self.executor = executor
        self.stopped = Future()
        self.error = None
        if done is not None:
            done.add_done_callback(self._node_done)

    def _node_done(self, done):
        if done.exception() is not None:
            self.error = done.exception()
        self.stop()

    def run(self):
        try:
            self.executor.spin_until_future_complete(self.stopped)
        except BaseException as exc:
            self.error = exc

    def stop(self):
        if not self.stopped.done():
            self.stopped.set_result(True)

    def wait(self, signals):
        """Until the spin returns; after a stop signal, stop and wake it at each check
        (module docstring: a wake may come before the context's shutdown)."""
        while self.is_alive():
            if signals.requested is not None:
                self.stop()
                self.executor.wake()
            self.join(STOP_CHECK_PERIOD)

    def result(self):
        if self.error is not None:
            raise self.error


def run_node(node_factory, node_name, specs, argv=None, threads=None):
    """Validate the parameter files, start ``node_factory()`` and spin it.

    A node that ends by itself has a ``done`` future (rclpy.task.Future): the
    spin returns when it completes, and its exception, if it has one, is the
    node's failure. ``threads`` sizes the MultiThreadedExecutor
    (None: rclpy's default; a node may set ``executor_threads`` from its
    parameters), so callbacks in different callback groups, or of a reentrant
    group, run concurrently. One thread is a SingleThreadedExecutor: rclpy
    7.1's MultiThreadedExecutor held back a node's ready callbacks, a 100 Hz
    timer's too, for up to a second when a message came in (measured: the fake
    hardware's joint states stopped for 1.04 s and a trajectory arrived 1.03 s
    late; with the single-threaded executor 12 ms and 7 ms at most).
    """
    argv = list(sys.argv if argv is None else argv)
    try:
        for path in params_file_from_args(argv):
            validate_params_file(path, node_name, specs)
        validate_overrides(argv, node_name, specs)
    except ParameterFileError as exc:
        print(f'{node_name}: {exc}', file=sys.stderr)
        return 2

    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor

    signals = StopSignals()
    # The starter gone (a SIGKILL, a crash): stop as on Ctrl-C (folding_common.lifeline).
    lifeline.watch(lambda: os.kill(os.getpid(), signal.SIGINT))
    rclpy.init(args=argv)
    node = None
    try:
        node = node_factory()
        threads = getattr(node, 'executor_threads', None) or threads
        executor = SingleThreadedExecutor() if threads == 1 else MultiThreadedExecutor(num_threads=threads)
        executor.add_node(node)
        spin = Spin(executor, getattr(node, 'done', None))
        signals.spinning()
        spin.start()
        spin.wait(signals)
        spin.result()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's signal handler shuts the context down from another thread; an
        # executor building its wait set at that moment raises RCLError ("the
        # given context is not valid", ros2/rclpy#968, caught likewise by
        # ros2cli): a stop, not a failure. With the context still up it is one.
        if rclpy.ok():
            raise
    except (ParameterFileError, FoldingCellError) as exc:
        print(f'{node_name}: {exc}', file=sys.stderr)
        return 2
    finally:
        signals.spinning()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
