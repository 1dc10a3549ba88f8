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
