"""Fourier series over a period, with their first three time derivatives, for the
compiled loop: the gait's joint series and the stride learning's correction.

``coefficients`` is float64[series, 2, H+1]: per series the cosines and the sines of the
harmonics 0 to H.
"""

import math

from exo.core.kernel import kernel


@kernel
def fourier(coefficients, index, omega, t):
    """Value and three time derivatives of series ``index`` at time t (s), of base angular
    frequency omega (rad/s).

    The harmonics' cosines and sines come from one cos/sin pair by the angle-addition
    recurrence.
    """
    c1 = math.cos(omega * t)
    s1 = math.sin(omega * t)
    c = 1.0
    s = 0.0
    value = coefficients[index, 0, 0]
    first = 0.0
    second = 0.0
    third = 0.0
    for k in range(1, coefficients.shape[2]):
        c, s = c * c1 - s * s1, s * c1 + c * s1
        w = k * omega
        a = coefficients[index, 0, k]
        b = coefficients[index, 1, k]
        even = a * c + b * s
        odd = b * c - a * s
        value += even
        first += w * odd
        second -= w * w * even
        third -= w * w * w * odd
    return value, first, second, third


@kernel
def fourier_pair(coefficients, first, second, omega, t):
    """:func:`fourier` of series ``first`` and ``second`` at once, sharing the harmonics'
    cosines and sines: two (value, three time derivatives)."""
    c1 = math.cos(omega * t)
    s1 = math.sin(omega * t)
    c = 1.0
    s = 0.0
    a0 = coefficients[first, 0, 0]
    b0 = coefficients[second, 0, 0]
    a1 = a2 = a3 = b1 = b2 = b3 = 0.0
    for k in range(1, coefficients.shape[2]):
        c, s = c * c1 - s * s1, s * c1 + c * s1
        w = k * omega
        w2 = w * w
        even = coefficients[first, 0, k] * c + coefficients[first, 1, k] * s
        odd = coefficients[first, 1, k] * c - coefficients[first, 0, k] * s
        a0 += even
        a1 += w * odd
        a2 -= w2 * even
        a3 -= w2 * w * odd
        even = coefficients[second, 0, k] * c + coefficients[second, 1, k] * s
        odd = coefficients[second, 1, k] * c - coefficients[second, 0, k] * s
        b0 += even
        b1 += w * odd
        b2 -= w2 * even
        b3 -= w2 * w * odd
    return (a0, a1, a2, a3), (b0, b1, b2, b3)
