"""A rig's log from the paper's load-pressure ODE, or from the two-chamber servo's with seal
friction, integrated with scipy (not the project's plant): the examples of the README's
identification section and of tests/test_identify.py.

The load-pressure rig has its own bulk modulus, piston friction, valve gain and delay
(``RIG``); the two-chamber rig (docs/physics.md section 7) its own bulk modulus, valve
gain, Coulomb seal friction and delay (``TWO_CHAMBER_RIG``), and logs both chambers'
transducers. A 2 to 100 Hz chirp of 0.1 V is logged at 1 kHz with Gaussian noise.

Usage: python scripts/rig_log.py LOG.csv [--two-chamber]   (e.g. runs/rig.csv)
"""

import math
import pathlib
import sys

import numpy as np
from scipy.integrate import solve_ivp

RIG = {"bulk_modulus": 7.45e8 * 1.3, "viscous_friction": 850.0 * 0.7,
       "valve_gain": 1.26e-4 * 1.25, "delay": 0.0237}  # fmt: skip  # s: not a whole sample
# the rest of Table 1 (SI): areas, radius, volumes, leakage, supply, density, Cd, w, and J
A1, A2, R, V1, V2, CT, PS, RHO, CD, W, J = (2.4e-4, 4.9e-4, 0.06, 2.09e-5, 6.96e-5, 8e-13,
                                            5e6, 850.0, 0.8, 1.2e-2, 0.06)  # fmt: skip
RATE = 1000.0  # Hz
NOISE = (2e-5, 2e4)  # rad, Pa
TWO_CHAMBER_RIG = {"bulk_modulus": 7.45e8 * 1.3, "valve_gain": 1.26e-4 * 1.25,
                   "coulomb_friction": 60.0, "delay": 0.0237}  # fmt: skip  # N at the piston
B = 850.0  # Table 1's piston friction, N s/m
P_CR = 1e5  # Pa: the orifice's laminar-turbulent transition (the plant's default)
FRICTION_SPEED = 1e-2  # rad/s: the rig's Coulomb friction is tanh(omega / this) of full


def rig_log(path, seconds=3.0, amplitude=0.1, f0=2.0, f1=100.0):
    """A chirp of the valve current (V, held for each 1 ms sample) through the ODE
    J theta'' = Omega1 R P_L - b R^2 theta',  P_L' = gamma (Cd w Kv u sqrt((Ps - sgn(u) P_L)/rho)
    - Omega1 R theta' - Ct P_L), logged delay seconds late with Gaussian noise."""
    eta = A2 / A1
    gamma = 2 * (1 + eta**2) * RIG["bulk_modulus"] / (V1 + V2)
    displacement = A1 * R
    t = np.arange(int(seconds * RATE)) / RATE
    u = amplitude * np.sin(2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / seconds * t**2))

    def rhs(_, y, current):
        _, omega, pressure = y
        drop = PS - pressure if current >= 0 else PS + pressure
        flow = CD * W * RIG["valve_gain"] * current * math.sqrt(max(drop, 0.0) / RHO)
        return [omega,
                (displacement * pressure - RIG["viscous_friction"] * R * R * omega) / J,
                gamma * (flow - displacement * omega - CT * pressure)]  # fmt: skip

    y, pieces = [0.0, 0.0, 0.0], []
    for i in range(t.size):
        piece = solve_ivp(rhs, (t[i], t[i] + 1 / RATE), y, args=(u[i],), method="DOP853",
                          rtol=1e-10, atol=[1e-12, 1e-10, 1e-3], dense_output=True)  # fmt: skip
        pieces.append(piece.sol)
        y = piece.y[:, -1]
    late = np.zeros((t.size, 2))
    for k, when in enumerate(t - RIG["delay"]):
        if when > 0:
            late[k] = pieces[min(int(when * RATE + 1e-12), t.size - 1)](when)[[0, 2]]
    late += np.random.default_rng(1).normal(0, NOISE, late.shape)
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as handle:
        handle.write("# a rig's log: a 2-100 Hz chirp of 0.1 V, 1 kHz\n")
        handle.write("t,valve_current,theta_measured,pressure_measured\n")
        for row in zip(t, u, late[:, 0], late[:, 1], strict=True):
            handle.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


def orifice(drop):
    """g(dp) of docs/physics.md section 7: flow per unit orifice area, m/s."""
    return math.sqrt(2 / RHO) * drop / (drop * drop + P_CR * P_CR) ** 0.25


def two_chamber_rig_log(path, seconds=3.0, amplitude=0.1, f0=2.0, f1=100.0):
    """The chirp through the two-chamber ODE of docs/physics.md section 7 with Coulomb seal
    friction F_c R tanh(omega/FRICTION_SPEED), tank at 0 Pa, starting at the closed valve's
    null (P1 = eta Ps/(1 + eta), P2 = Ps/(1 + eta)); logs the late angle, load pressure
    P1 - eta P2 and both chamber pressures."""
    rig, eta = TWO_CHAMBER_RIG, A2 / A1
    t = np.arange(int(seconds * RATE)) / RATE
    u = amplitude * np.sin(2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / seconds * t**2))

    def rhs(_, y, current):
        theta, omega, p1, p2 = y
        opening = CD * W * rig["valve_gain"] * current
        if current >= 0:
            q1, q2 = opening * orifice(PS - p1), opening * orifice(p2)
        else:
            q1, q2 = opening * orifice(p1), opening * orifice(PS - p2)
        v1 = max(V1 + A1 * R * theta, 0.05 * V1)
        v2 = max(V2 - A2 * R * theta, 0.05 * V2)
        leak = CT * (p1 - p2)
        torque = (R * (A1 * p1 - A2 * p2) - B * R * R * omega
                  - rig["coulomb_friction"] * R * math.tanh(omega / FRICTION_SPEED))  # fmt: skip
        return [omega, torque / J,
                rig["bulk_modulus"] / v1 * (q1 - A1 * R * omega - leak),
                rig["bulk_modulus"] / v2 * (-q2 + A2 * R * omega + leak)]  # fmt: skip

    y, pieces = [0.0, 0.0, eta * PS / (1 + eta), PS / (1 + eta)], []
    for i in range(t.size):
        piece = solve_ivp(rhs, (t[i], t[i] + 1 / RATE), y, args=(u[i],), method="LSODA",
                          rtol=1e-9, atol=[1e-12, 1e-10, 1e-3, 1e-3],
                          dense_output=True)  # fmt: skip  # stiff: the friction's tanh
        pieces.append(piece.sol)
        y = piece.y[:, -1]
    late = np.zeros((t.size, 4))  # angle, P_L, P1, P2
    late[:, 1:] = [0.0, eta * PS / (1 + eta), PS / (1 + eta)]
    for k, when in enumerate(t - rig["delay"]):
        if when > 0:
            theta, _, p1, p2 = pieces[min(int(when * RATE + 1e-12), t.size - 1)](when)
            late[k] = theta, p1 - eta * p2, p1, p2
    late += np.random.default_rng(1).normal(0, [NOISE[0], *[NOISE[1]] * 3], late.shape)
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as handle:
        handle.write("# a two-chamber rig's log: a 2-100 Hz chirp of 0.1 V, 1 kHz\n")
        handle.write("t,valve_current,theta_measured,pressure_measured,pressure_measured_1,"
                     "pressure_measured_2\n")  # fmt: skip
        for row in zip(t, u, *late.T, strict=True):
            handle.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


if __name__ == "__main__":
    write = two_chamber_rig_log if "--two-chamber" in sys.argv[2:] else rig_log
    print(f"wrote {write(sys.argv[1])}")
