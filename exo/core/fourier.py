"""Fourier series over a period, with their first three time derivatives, for the
compiled loop: the gait's joint series and the stride learning's correction.

``coefficients`` is float64[series, 2, H+1]: per series the cosines and the sines of the
harmonics 0 to H. The harmonics' cosines and sines come from one cos/sin pair by the
angle-addition recurrence.
"""

import math

from exo.core.kernel import kernel


@kernel(inline=True)
def harmonic(coefficients, index, k, c, s, w, terms):
    """``terms`` (a value and its three time derivatives) plus harmonic k of series
    ``index``, whose cosine and sine are c and s now and whose angular frequency is w
    (rad/s)."""
    a = coefficients[index, 0, k]
    b = coefficients[index, 1, k]
    even = a * c + b * s
    odd = b * c - a * s
    value, first, second, third = terms
    return value + even, first + w * odd, second - w * w * even, third - w * w * w * odd


@kernel
def fourier(coefficients, index, omega, t):
    """Value and three time derivatives of series ``index`` at time t (s), of base angular
    frequency omega (rad/s)."""
    c1 = math.cos(omega * t)
    s1 = math.sin(omega * t)
    c = 1.0
    s = 0.0
    terms = (coefficients[index, 0, 0], 0.0, 0.0, 0.0)
    for k in range(1, coefficients.shape[2]):
        c, s = c * c1 - s * s1, s * c1 + c * s1
        terms = harmonic(coefficients, index, k, c, s, k * omega, terms)
    return terms


@kernel
def fourier_pair(coefficients, first, second, omega, t):
    """:func:`fourier` of series ``first`` and ``second`` at once, sharing the harmonics'
    cosines and sines: two (value, three time derivatives)."""
    c1 = math.cos(omega * t)
    s1 = math.sin(omega * t)
    c = 1.0
    s = 0.0
    one = (coefficients[first, 0, 0], 0.0, 0.0, 0.0)
    other = (coefficients[second, 0, 0], 0.0, 0.0, 0.0)
    for k in range(1, coefficients.shape[2]):
        c, s = c * c1 - s * s1, s * c1 + c * s1
        one = harmonic(coefficients, first, k, c, s, k * omega, one)
        other = harmonic(coefficients, second, k, c, s, k * omega, other)
    return one, other
