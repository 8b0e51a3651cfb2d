"""Ctrl-C ends a command at once: temporaries removed, one line said, exit code 130.

The CLI runs every command inside :func:`interrupts_end_the_process`.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

EXIT_INTERRUPTED = 130


def _interrupted() -> None:
    """End the process at once on Ctrl-C: remove temporaries, say so, exit 130.

    ``os._exit`` skips the interpreter's teardown, where XLA's threads were torn down under
    running work (exit 139); nothing is left to flush but the two streams.
    """
    from uavuq_bayes import io

    io.discard_pending()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    start = b"\n" if os.isatty(2) else b""  # end a progress line on a terminal
    os.write(2, start + b"uavuq: interrupted; no partial output was left\n")
    os._exit(EXIT_INTERRUPTED)


@contextlib.contextmanager
def interrupts_end_the_process():
    """While a command runs, SIGINT ends the process within moments (:func:`_interrupted`).

    Python runs signal handlers only between bytecodes of the main thread, so a handler would
    wait for a compiled JAX computation to return (minutes in a fit). The C-level handler also
    writes the signal's number to a wake-up pipe, which a watcher thread reads: it acts while
    the main thread is still inside XLA.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    done = threading.Event()

    def watch():
        while not done.is_set():
            data = os.read(read_fd, 64)
            if done.is_set() or not data:
                return
            if signal.SIGINT in data:
                _interrupted()

    previous_handler = signal.signal(signal.SIGINT, lambda signum, frame: None)
    previous_fd = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    watcher = threading.Thread(target=watch, name="uavuq-interrupt", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        done.set()
        signal.set_wakeup_fd(previous_fd)
        signal.signal(signal.SIGINT, previous_handler)
        os.write(write_fd, b"\0")
        watcher.join()
        os.close(read_fd)
        os.close(write_fd)
