"""The node runner's malloc settings hold in a node's process: every node module imports
``folding_common.node_runner`` before the libraries that start threads (numpy's and
scipy's OpenBLAS), so no thread makes a malloc arena before the limit is set. Its stop
signals reach the node whatever it inherited, and a node spun in its own thread fails,
ends or stops as it would in the main thread."""

import platform
import signal
import subprocess
import sys

import pytest

from folding_common.node_runner import MALLOC_ARENAS

NODE_MODULES = ('folding_executor.node', 'folding_executor.fake_hardware_node',
                'folding_planner.node', 'material_estimator.node', 'folding_recorder.node')

# Counts the heaps (one per arena) in glibc's malloc_info and the threads of the process
# after importing a node module the way its console script does.
ARENAS_AFTER_IMPORT = '''
import ctypes, importlib, os, re, sys, tempfile
importlib.import_module(sys.argv[1])
libc = ctypes.CDLL('libc.so.6')
libc.fopen.restype = ctypes.c_void_p
libc.fopen.argtypes = [ctypes.c_char_p, ctypes.c_char_p]
libc.fclose.argtypes = [ctypes.c_void_p]
libc.malloc_info.argtypes = [ctypes.c_int, ctypes.c_void_p]
handle, path = tempfile.mkstemp()
os.close(handle)
stream = libc.fopen(path.encode(), b'w')
libc.malloc_info(0, stream)
libc.fclose(stream)
with open(path) as xml:
    heaps = len(re.findall('<heap nr=', xml.read()))
os.remove(path)
print(heaps, len(os.listdir('/proc/self/task')))
'''


@pytest.mark.skipif(platform.libc_ver()[0] != 'glibc', reason='mallopt and malloc_info are glibc\'s')
@pytest.mark.parametrize('module', NODE_MODULES)
def test_node_module_import_keeps_the_arena_limit(module):
    done = subprocess.run([sys.executable, '-c', ARENAS_AFTER_IMPORT, module], capture_output=True,
                          text=True, timeout=120, check=True)
    heaps, threads = (int(value) for value in done.stdout.split())
    # Measured before the fix: importing folding_executor.node started 4 threads and made
    # 3 arenas (the limit came after them); the limit counts the main arena.
    assert heaps <= MALLOC_ARENAS, f'{module}: {heaps} malloc arenas after import ({threads} threads)'


# Raises each stop signal in a process whose SIGINT was ignored when it started, while the
# node is built and once it spins, and prints what each raised and the stop it noted.
SIGNALS_RAISED = '''
import signal
from folding_common.node_runner import StopSignals
signals = StopSignals()
for spinning in (False, True):
    if spinning:
        signals.spinning()
    for signum in (signal.SIGTERM, signal.SIGINT):
        try:
            signal.raise_signal(signum)
            print(signum.name, spinning, 'nothing', signals.requested)
        except KeyboardInterrupt:
            print(signum.name, spinning, 'KeyboardInterrupt', signals.requested)
'''


def test_stop_signals_interrupt_the_node_being_built_and_only_note_the_stop_once_it_spins():
    # A non-interactive shell starts its background jobs with SIGINT ignored (POSIX), and
    # Python then leaves SIGINT ignored: rclpy's handler had nothing to call. Once the
    # executor spins, an exception from a handler would land inside its locks (the
    # node_runner docstring): the first signal's name is the stop.
    done = subprocess.run([sys.executable, '-c', SIGNALS_RAISED], capture_output=True, text=True,
                          timeout=120, check=True,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert done.stdout.splitlines() == [
        'SIGTERM False KeyboardInterrupt SIGTERM', 'SIGINT False KeyboardInterrupt SIGTERM',
        'SIGTERM True nothing SIGTERM', 'SIGINT True nothing SIGTERM'], done.stdout + done.stderr


# A node whose spin raises RuntimeError of its own, or whose thread of its own fails
# (its done future's exception), or that ends by itself (its done future), or that
# spins until SIGTERM.
NODE_THAT = '''
import os, signal, sys
from folding_common.node_runner import run_node
from rclpy.node import Node
from rclpy.task import Future

class Ending(Node):
    def __init__(self):
        super().__init__('ending')
        self.executor_threads = int(sys.argv[2])
        self.done = Future()
        self.create_timer(0.01, self.tick)

    def tick(self):
        if sys.argv[1] == 'fails':
            raise RuntimeError('a failure of its own')
        elif sys.argv[1] == 'thread_fails':
            self.done.set_exception(RuntimeError('a failure of its own'))
        elif sys.argv[1] == 'ends':
            self.done.set_result(True)
        else:
            os.kill(os.getpid(), signal.SIGTERM)

    def destroy_node(self):
        print('destroyed')
        super().destroy_node()

sys.exit(run_node(Ending, 'ending', (), argv=['ending']))
'''


@pytest.mark.parametrize('threads', [1, 2])
@pytest.mark.parametrize('how, code', [('fails', 1), ('thread_fails', 1), ('ends', 0), ('is_stopped', 0)])
def test_a_node_spun_in_its_thread_fails_ends_or_stops_as_the_main_thread_would(how, code, threads):
    done = subprocess.run([sys.executable, '-c', NODE_THAT, how, str(threads)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == code, done.stderr
    assert done.stdout.splitlines() == ['destroyed'], done.stdout + done.stderr
    if code:
        assert 'a failure of its own' in done.stderr, done.stderr
    else:
        assert 'Traceback' not in done.stderr, done.stderr


# A node whose stop never ends (its destroy_node waits for nothing that comes).
NODE_STUCK_IN_ITS_STOP = '''
import sys, threading
from folding_common.node_runner import run_node
from rclpy.node import Node

class Stuck(Node):
    def __init__(self):
        super().__init__('stuck')
        self.create_timer(0.01, self.tick)

    def tick(self):
        print('spinning', flush=True)

    def destroy_node(self):
        print('stopping', flush=True)
        threading.Event().wait()

sys.exit(run_node(Stuck, 'stuck', (), argv=['stuck']))
'''


def _line(process, wanted):
    """Read ``process``'s stdout up to the line ``wanted``; False at its end."""
    return any(line.strip() == wanted for line in process.stdout)


def test_a_node_stuck_in_its_stop_shows_its_threads_stacks_on_the_sigterm_after_sigint():
    # CellProcesses.stop sends SIGTERM only to a node that SIGINT did not end; such a
    # node once needed SIGKILL and said nothing of where it hung (node_runner docstring).
    process = subprocess.Popen([sys.executable, '-c', NODE_STUCK_IN_ITS_STOP], text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert _line(process, 'spinning'), process.stderr.read()
        process.send_signal(signal.SIGINT)
        assert _line(process, 'stopping'), process.stderr.read()
        process.send_signal(signal.SIGTERM)
        with pytest.raises(subprocess.TimeoutExpired):
            process.wait(2.0)  # the stacks are shown; what SIGTERM did before is unchanged
    finally:
        process.kill()
        stderr = process.communicate(timeout=60)[1]
    assert 'most recent call first' in stderr and 'in destroy_node' in stderr, stderr
