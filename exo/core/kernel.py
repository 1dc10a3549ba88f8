"""The ``kernel`` marker for per-step math that the native path compiles.

A kernel is a plain Python function of floats, tuples and preallocated numpy arrays.
Called from Python it runs as written (the readable reference); called from a
numba-compiled function it is compiled into it unchanged. Marking costs nothing: numba is
imported only when the native path starts (:func:`compile_with`), so a short run on the
Python path never pays numba's start-up.

``@kernel(inline=True)`` marks one that numba inlines where it is called: a call passes
its tuples by value, and a controller's gains are hundreds of bytes copied per step.

Write powers as products (``x * x * x``, not ``x**3``): Python computes ``**`` with
``pow`` and numba with multiplications, and a last-bit difference can grow, near the
valve's limits, into visibly different traces.
"""

_marked = []
_register = None


def kernel(function=None, *, inline=False):
    """Mark ``function`` as compilable per-step math (inlined where called when
    ``inline``); returns it unchanged."""
    if function is None:
        return lambda function: kernel(function, inline=inline)
    if _register is None:
        _marked.append((function, inline))
    else:
        _register(function, inline)
    return function


def compile_with(register_jitable):
    """Hand every kernel marked so far, and each one marked later, to numba's
    ``register_jitable`` (called once, by :mod:`exo.sim.native`)."""
    global _register
    if _register is None:

        def register(function, inline):
            register_jitable(inline="always" if inline else "never")(function)

        _register = register
        for function, inline in _marked:
            _register(function, inline)
        _marked.clear()
