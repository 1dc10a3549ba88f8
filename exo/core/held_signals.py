"""SIGINT and SIGTERM held back while a block runs, then delivered: where an exception
raised at an arbitrary point would do harm (files half renamed into place; numba and
llvmlite half way through compiling or loading, which then crash at exit)."""

import contextlib
import signal
import threading

HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def held():
    """Hold SIGINT and SIGTERM back until the block is done, then deliver them (in the
    main thread; elsewhere signals do not arrive anyway)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    previous = {number: signal.getsignal(number) for number in HELD}
    for number in HELD:
        signal.signal(number, lambda number, frame: pending.append(number))
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        for number in pending:
            handler = previous[number]
            if callable(handler):
                handler(number, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(number)
