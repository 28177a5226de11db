"""The node runner's malloc settings hold in a node's process: every node module imports
``folding_common.node_runner`` before the libraries that start threads (numpy's and
scipy's OpenBLAS), so no thread makes a malloc arena before the limit is set. Its stop
signals raise KeyboardInterrupt whatever the node inherited, until the stop begins."""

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


# Raises each stop signal in a process whose SIGINT was ignored when it started, before and
# after the stop has begun, and prints what each raised.
SIGNALS_RAISED = '''
import signal
from folding_common.node_runner import StopSignals
signals = StopSignals()
for stopping in (False, True):
    if stopping:
        signals.stop()
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.raise_signal(signum)
            print(signum.name, stopping, 'nothing')
        except KeyboardInterrupt:
            print(signum.name, stopping, 'KeyboardInterrupt')
'''


def test_sigint_and_sigterm_interrupt_the_node_until_its_stop_even_with_sigint_ignored_at_start():
    # A non-interactive shell starts its background jobs with SIGINT ignored (POSIX), and
    # Python then leaves SIGINT ignored: rclpy's handler had no KeyboardInterrupt to call.
    done = subprocess.run([sys.executable, '-c', SIGNALS_RAISED], capture_output=True, text=True,
                          timeout=120, check=True,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert done.stdout.splitlines() == [
        'SIGINT False KeyboardInterrupt', 'SIGTERM False KeyboardInterrupt',
        'SIGINT True nothing', 'SIGTERM True nothing'], done.stdout + done.stderr


# A node whose spin raises RuntimeError: as the stop's KeyboardInterrupt leaves it when
# raised inside threading's lock code ("release unlocked lock", the recorder's SIGINT in a
# fresh-clone make test), or by itself.
RUNTIME_ERROR_IN_SPIN = '''
import sys
from folding_common.node_runner import run_node
from rclpy.node import Node

class Failing(Node):
    def __init__(self):
        super().__init__('failing_in_spin')
        self.executor_threads = 1
        self.create_timer(0.01, self.tick)

    def tick(self):
        if sys.argv[1] == 'interrupted':
            try:
                raise KeyboardInterrupt('SIGINT')
            except KeyboardInterrupt:
                raise RuntimeError('release unlocked lock')
        raise RuntimeError('a failure of its own')

sys.exit(run_node(Failing, 'failing_in_spin', (), argv=['failing_in_spin']))
'''


@pytest.mark.parametrize('how, stopped', [('interrupted', True), ('failing', False)])
def test_a_runtime_error_of_the_stops_keyboard_interrupt_is_a_stop_and_any_other_a_failure(how, stopped):
    done = subprocess.run([sys.executable, '-c', RUNTIME_ERROR_IN_SPIN, how], capture_output=True,
                          text=True, timeout=120)
    if stopped:
        assert done.returncode == 0 and 'Traceback' not in done.stderr, done.stderr
    else:
        assert done.returncode != 0 and 'a failure of its own' in done.stderr, done.stderr
