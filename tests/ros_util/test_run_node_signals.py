"""``run_node`` and signals, over real rclpy in a child process that signals itself.

A node process gets Ctrl-C from a terminal, SIGTERM from ``myrmex_launch``, SIGINT from the
test fixtures, SIGTERM when the launcher dies. None of them may cut a callback or the cleanup
in half (the recorder writes a chunk in a callback and the bag's footer in ``destroy_node``),
and the process must not crash after it (rclpy's signal thread joined before the node and its
executor are destroyed: the SIGSEGV that lost bags under load, see ``spinning``'s docstring).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from myrmex_bringup.env import node_env

pytestmark = pytest.mark.integration

PROBE = textwrap.dedent("""
    import os, signal, sys, time

    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions, get_current_signal_handlers_options

    from myrmex_ros_util.spinning import run_node

    SIGNAL = getattr(signal, sys.argv[1])


    class Probe(Node):
        def __init__(self, **kwargs):
            super().__init__('signal_probe', **kwargs)
            self.ticks = 0
            self.create_timer(0.02, self.tick)

        def tick(self):
            self.ticks += 1
            if self.ticks == 3:
                os.kill(os.getpid(), SIGNAL)
                for _ in range(100000):  # Python handlers run between these bytecodes
                    pass
                print('callback completed', flush=True)


    def cleanup(node):
        joined = get_current_signal_handlers_options() == SignalHandlerOptions.NO
        print(f'signal thread joined before destroy: {joined}', flush=True)
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(100000):
            pass
        print(f'cleanup completed after {node.ticks} ticks', flush=True)


    sys.exit(run_node('signal_probe', Probe, (), cleanup=cleanup))
""")


@pytest.mark.parametrize('name', ['SIGINT', 'SIGTERM'])
def test_a_signal_ends_the_spin_between_callbacks_and_never_cuts_the_cleanup(
        ros_domain: int, name: str) -> None:
    proc = subprocess.run([sys.executable, '-c', PROBE, name], env=node_env(ros_domain),
                          capture_output=True, text=True, timeout=60, check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    lines = proc.stdout.splitlines()
    assert lines[0] == 'callback completed', out
    assert lines[1] == 'signal thread joined before destroy: True', out
    # The spin ended at the signal: no tick after the one that sent it.
    assert lines[2] == 'cleanup completed after 3 ticks', out
    assert 'Traceback' not in out and 'KeyboardInterrupt' not in out


def test_sigint_while_the_node_is_built_ends_the_process_with_0(ros_domain: int) -> None:
    script = textwrap.dedent("""
        import os, signal, sys
        from myrmex_ros_util.spinning import run_node

        def make():
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(100000):
                pass
            print('built', flush=True)

        sys.exit(run_node('signal_probe', make, ()))
    """)
    proc = subprocess.run([sys.executable, '-c', script], env=node_env(ros_domain),
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'built' not in proc.stdout  # interrupted, as Ctrl-C interrupts a start-up
    assert 'Traceback' not in proc.stderr


def test_the_original_handlers_are_back_after_run_node(ros_domain: int) -> None:
    script = textwrap.dedent("""
        import signal, sys
        from rclpy.node import Node
        from myrmex_ros_util.spinning import run_node

        def make():
            node = Node('signal_probe')
            node.context.try_shutdown()  # shut down before it spins
            return node

        before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
        assert run_node('signal_probe', make, ()) == 0
        after = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
        print(after[0] is before[0], after[1] is before[1])
    """)
    proc = subprocess.run([sys.executable, '-c', script], env=node_env(ros_domain),
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.split() == ['True', 'True']
