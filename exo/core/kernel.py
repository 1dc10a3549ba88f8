"""The ``kernel`` marker for per-step math that the native path compiles.

A kernel is a plain Python function of floats, tuples and preallocated numpy arrays.
Called from Python it runs as written (the readable reference); called from a
numba-compiled function it is compiled into it unchanged. Without numba the marker
does nothing and everything runs in Python.

Write powers as products (``x * x * x``, not ``x**3``): Python computes ``**`` with
``pow`` and numba with multiplications, and a last-bit difference can grow, near the
valve's limits, into visibly different traces.
"""

try:
    from numba.extending import register_jitable as _register_jitable
except ImportError:  # numba is optional: the Python path needs nothing of it
    _register_jitable = None


def kernel(function):
    """Mark ``function`` as compilable per-step math; returns it unchanged."""
    if _register_jitable is None:
        return function
    return _register_jitable(function)
