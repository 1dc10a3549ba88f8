"""The controller's belief in the two-chamber servo and in seal friction (docs/physics.md §12):
its observer against the plant's own ODE, its flow-map inversion against the chamber
equations written out here, the chamber transducers against the true pressures, and the
tracking figures on the gait."""

import math

import numpy as np
import pytest

from exo.controllers import chambers, observer, observer_smc
from exo.controllers.observer import ObserverGains
from exo.controllers.smc import chamber_sliding_mode_current, sliding_mode_flow
from exo.core.servo_model import FRICTION_VELOCITY, seal_friction
from exo.physics.hydraulics import HydraulicParameters
from exo.sim import metrics, plant, scenario, simulation
from exo.sim.domains import parts

TWO_CHAMBER = "plant.hydraulics.servo_model=two-chamber"
HYDRAULICS = HydraulicParameters(servo_model="two-chamber")
SERVO = HYDRAULICS.servo_coefficients()


def bench_run(*more):
    """The bench on the two-chamber servo driven open loop by a chirp, logged every step."""
    return scenario.load(
        "paper-bench",
        [
            TWO_CHAMBER, "controller.kind=open-loop", "controller.current.kind=chirp",
            "controller.current.amplitude=1.5", "controller.current.offset=0.2",
            "controller.current.frequency=2", "controller.current.frequency_end=12",
            "duration=0.3", "log_rate=10000", *more,
        ],
    )  # fmt: skip


def test_the_observer_predicts_the_plants_chamber_pressures_and_angle_open_loop():
    # the exact model and no correction (L = 0): the prediction is the plant's own update
    the_scenario = bench_run("sensor.delay=0")
    rollout = simulation.simulate(the_scenario)
    assert not rollout.diverged
    (nominal,) = plant.nominal(the_scenario)
    settings = the_scenario.controller.model_copy(deep=True)
    settings.observer.gain = [0.0, 0.0, 0.0]
    settings.observer.delays = [0.0, 0.0]  # the sensors' (an open-loop run derives none)
    gains = observer_smc.gains(settings, nominal)
    assert gains.servo.chambers.two_chamber
    state = observer_smc.new_state(gains, 0.0, 0.0)
    p1, p2 = rollout.column("pressure_1"), rollout.column("pressure_2")
    assert tuple(state.chambers.pressures) == pytest.approx((p1[0], p2[0]), rel=1e-12)
    predicted = []
    for current in rollout.column("valve_current")[:-1]:
        measured = (0.0, 0.0, 0.0, p1[0], p2[0])  # not looked at with L = 0
        chambers.chamber_observer_step(
            state.estimate, state.history, state.cursor, state.chambers, state.load, measured,
            current,
            the_scenario.controller.nominal.inertia, 0.0, gains.servo, gains.observer,
        )  # fmt: skip
        predicted.append([state.estimate[0], state.estimate[1], *state.chambers.pressures])
    predicted = np.array(predicted)
    theta = rollout.column("theta")[1:]
    assert np.ptp(theta) > 0.1 and np.ptp(p1) > 1e6 and np.ptp(p2) > 1e6  # it moved
    np.testing.assert_allclose(predicted[:, 0], theta, rtol=0, atol=1e-9)
    np.testing.assert_allclose(predicted[:, 1], rollout.column("omega")[1:], rtol=0, atol=1e-7)
    np.testing.assert_allclose(predicted[:, 2], p1[1:], rtol=0, atol=1e-3)
    np.testing.assert_allclose(predicted[:, 3], p2[1:], rtol=0, atol=1e-3)


def chamber_rates(hydraulics, current, angle, velocity, chamber_1, chamber_2):
    """(P1', P2') in Pa/s of docs/physics.md §7, written out."""
    h = hydraulics
    p_cr = h.laminar_pressure

    def g(dp):
        return math.sqrt(2.0 / h.density) * dp / (dp * dp + p_cr * p_cr) ** 0.25

    x_v = h.valve_gain * current
    edge = h.discharge_coefficient * h.area_gradient * x_v
    if x_v >= 0:
        q1, q2 = edge * g(h.supply_pressure - chamber_1), edge * g(chamber_2 - h.tank_pressure)
    else:
        q1, q2 = edge * g(chamber_1 - h.tank_pressure), edge * g(h.supply_pressure - chamber_2)
    v1 = h.volume_1 + h.area_1 * h.radius * angle
    v2 = h.volume_2 - h.area_2 * h.radius * angle
    leak = h.leakage * (chamber_1 - chamber_2)
    rate_1 = h.bulk_modulus / v1 * (q1 - h.area_1 * h.radius * velocity - leak)
    rate_2 = h.bulk_modulus / v2 * (-q2 + h.area_2 * h.radius * velocity + leak)
    return rate_1, rate_2


@pytest.mark.parametrize("rate", [-4e7, -3e6, 2e5, 5e6, 6e7])
@pytest.mark.parametrize(
    "angle, velocity, chamber_1, chamber_2",
    [(0.0, 0.0, 3.4e6, 1.6e6), (0.4, 1.5, 4.2e6, 0.4e6), (-0.3, -2.0, 0.8e6, 3.9e6)],
)
def test_the_flow_map_inversion_gives_the_load_pressure_rate_asked_for(
    rate, angle, velocity, chamber_1, chamber_2
):
    current = chambers.chamber_valve_current(
        rate, angle, velocity, chamber_1, chamber_2, SERVO, 1e-6 * SERVO.supply_pressure
    )
    assert abs(current) < SERVO.max_valve_current  # within the valve: the map is inverted
    rate_1, rate_2 = chamber_rates(HYDRAULICS, current, angle, velocity, chamber_1, chamber_2)
    assert rate_1 - HYDRAULICS.eta * rate_2 == pytest.approx(rate, rel=1e-9, abs=1e-3)


def test_the_flow_map_depends_on_the_direction():
    # equal chamber pressures (no leakage flow) at rest: the same rate of P_L either way
    # needs different currents, filling chamber 1 from the supply (a drop of Ps - P1) is
    # not emptying it to the tank (a drop of P1 - Pt)
    up, down = (
        chambers.chamber_valve_current(rate, 0.0, 0.0, 1.5e6, 1.5e6, SERVO, 5.0)
        for rate in (1e7, -1e7)
    )
    assert up > 0 > down
    k1, k2 = (
        HYDRAULICS.bulk_modulus / HYDRAULICS.volume_1,
        HYDRAULICS.bulk_modulus / HYDRAULICS.volume_2,
    )
    low, high = math.sqrt(1.5e6), math.sqrt(3.5e6)  # turbulent: p_cr << the drops
    eta = HYDRAULICS.eta
    expected = (k1 * high + eta * k2 * low) / (k1 * low + eta * k2 * high)
    assert -down / up == pytest.approx(expected, rel=1e-3)
    assert expected > 1.05


def test_the_believed_rest_is_the_plants():
    assert chambers.null_pressures(SERVO, 4e5) == pytest.approx(
        HYDRAULICS.null_pressures(4e5), rel=1e-12
    )


def test_the_smc_asks_the_chambers_for_the_rate_the_load_pressure_model_would():
    # the surface's rate of P_L does not depend on the flow map it is inverted through
    the_scenario = scenario.load("hip-gait-two-chamber-matched")
    (nominal,) = plant.nominal(the_scenario)
    gains = observer_smc.gains(the_scenario.controller, nominal)
    model, sliding = gains.servo, gains.sliding_mode
    chamber_1, chamber_2 = 3.0e6, 1.2e6
    pressure = chamber_1 - HYDRAULICS.eta * chamber_2
    args = (0.1, 0.5, 0.12, 0.3, -2.0, 10.0, 1.2, 4.0, 30.0)
    current = chamber_sliding_mode_current(
        args[0], args[1], chamber_1, chamber_2, *args[2:], model, sliding
    )
    flow = sliding_mode_flow(args[0], args[1], pressure, *args[2:], model, sliding)
    wanted = model.flow_gain * flow - model.psi1 * args[1] - model.psi2 * pressure
    rate_1, rate_2 = chamber_rates(HYDRAULICS, current, args[0], args[1], chamber_1, chamber_2)
    assert rate_1 - HYDRAULICS.eta * rate_2 == pytest.approx(wanted, rel=1e-9)


def test_the_chamber_transducers_report_the_chamber_pressures_late():
    delay = 0.01
    rollout = simulation.simulate(bench_run(f"sensor.delay={delay}"))
    lag = round(delay / 1e-4) + 1  # one step older than the load pressure's reading
    for k in (1, 2):
        true, late = rollout.column(f"pressure_{k}"), rollout.column(f"pressure_measured_{k}")
        assert np.ptp(true) > 1e6
        np.testing.assert_allclose(late[lag:], true[:-lag], rtol=1e-9, atol=1e-3)
        # at rest before (the first row reads 0, as the load pressure's: the acceleration
        # stage's sensors are computed after the loop's first control)
        np.testing.assert_allclose(late[1:lag], true[0], rtol=1e-9)


def test_the_observer_corrects_its_pressure_sum_from_the_transducers():
    # a wrong sum eta*P1 + P2, invisible to the angle, decays to the measured one; P_L and
    # the motion are left alone (no leakage: the null is then a rest)
    the_scenario = scenario.load(
        "paper-bench", [TWO_CHAMBER, "sensor.delay=0.05", "plant.hydraulics.leakage=0"]
    )
    (nominal,) = plant.nominal(the_scenario)
    gains = observer_smc.gains(the_scenario.controller, nominal)
    state = observer_smc.new_state(gains, 0.0, 0.0)
    true_1, true_2 = state.chambers.pressures
    eta = HYDRAULICS.eta
    state.chambers.pressures[:] = true_1 + eta * 2e5, true_2 + 2e5  # P_L unchanged
    state.chambers.history[:] = chambers.pressure_sum(SERVO.chambers, *state.chambers.pressures)
    measured = (0.0, 0.0, 0.0, true_1, true_2)
    steps = round(20 * gains.observer.delay_1 / gains.observer.timestep)
    for _ in range(steps):
        chambers.chamber_observer_step(
            state.estimate, state.history, state.cursor, state.chambers, state.load, measured,
            0.0,
            the_scenario.controller.nominal.inertia, 0.0, gains.servo, gains.observer,
        )  # fmt: skip
    error = state.chambers.pressures - (true_1, true_2)
    assert np.all(np.abs(error) < 0.02 * np.array([eta * 2e5, 2e5]))
    assert state.estimate[2] == pytest.approx(true_1 - eta * true_2, abs=1.0)
    assert abs(state.estimate[0]) < 1e-12


def test_the_believed_seal_friction_is_a_smooth_sign():
    servo = HydraulicParameters(coulomb_friction=100.0).servo_coefficients()
    torque = 100.0 * HYDRAULICS.radius
    assert servo.coulomb_torque == pytest.approx(torque)
    assert seal_friction(servo, FRICTION_VELOCITY) == pytest.approx(torque * math.tanh(1.0))
    assert seal_friction(servo, -1.0) == pytest.approx(-torque, rel=1e-12)
    assert seal_friction(HYDRAULICS.servo_coefficients(), 1.0) == 0.0


@pytest.mark.parametrize("servo_model", ["load-pressure", "two-chamber"])
def test_believing_the_seal_friction_helps_the_light_bench_rotor(servo_model):
    """On the paper's bench (J = 0.06 kg m^2) at 60 N, the believed friction halves the
    error of the controller that does not know it, at most 0.2 deg RMS (fed forward, the
    smooth sign's rate spike at each reversal made it 4.3 deg)."""
    settings = [f"plant.hydraulics.servo_model={servo_model}", "duration=2",
                "plant.hydraulics.coulomb_friction=60"]  # fmt: skip
    believed = rms(settings, "paper-bench")
    unknown = rms([*settings, "controller.nominal.hydraulics.coulomb_friction=0"], "paper-bench")
    print(f"{servo_model}: believed {believed:.3f} deg, unknown {unknown:.3f} deg")
    assert believed <= min(0.2, 0.5 * unknown)


def rms(assignments, name="hip-gait"):
    the_scenario = scenario.load(name, assignments)
    rollout = simulation.simulate(the_scenario)
    assert not rollout.diverged
    return metrics.compute(rollout, the_scenario)["rms_error_deg"]


@pytest.mark.parametrize("delay", [0.5, 1.5])
def test_hip_gait_on_the_two_chamber_servo_tracks_within_a_tenth_of_a_degree(delay):
    assert rms([TWO_CHAMBER, f"sensor.delay={delay}"]) <= 0.1


def test_hip_gait_with_seal_friction_tracks_within_015_deg():
    assert rms(["plant.hydraulics.coulomb_friction=100"]) <= 0.15


@pytest.mark.parametrize(
    "assignments",
    [
        [TWO_CHAMBER, "plant.hydraulics.coulomb_friction=100"],
        [TWO_CHAMBER, "plant.leg_mass_scale=1.1"],
        [TWO_CHAMBER, "plant.hydraulics.coulomb_friction=100", "plant.leg_mass_scale=1.1"],
        [TWO_CHAMBER, "plant.hydraulics.coulomb_friction=100", "plant.leg_mass_scale=1.1",
         "sensor.delay=1.5"],
    ],
)  # fmt: skip
def test_two_chamber_friction_and_an_unknown_leg_mass_stay_within_a_few_tenths(assignments):
    assert rms(assignments) <= 0.3


def test_each_chamber_transducer_carries_its_own_pressure_noise():
    """pressure_measured_1 and _2 are P1 and P2 one delay (0.5 s, 500 rows at 1 kHz) late
    plus independent Gaussian noise of sensor.noise.pressure: the residual's spread is the
    noise's added to the quiet run's (within 10 %), the two uncorrelated; without noise it is
    the gauges' one step older and the logging's."""
    settings = ["duration=2", "seed=3"]
    spreads = {}
    for noise in (0.0, 2e4):
        the_scenario = scenario.load(
            "hip-gait-two-chamber-matched", [*settings, f"sensor.noise.pressure={noise}"]
        )
        rollout = simulation.simulate(the_scenario)
        residuals = [
            rollout.column(f"pressure_measured_{i}")[500:] - rollout.column(f"pressure_{i}")[:-500]
            for i in (1, 2)
        ]
        spreads[noise] = [float(np.std(r)) for r in residuals]
        if noise:
            assert abs(np.corrcoef(*residuals)[0, 1]) < 0.1
    assert max(spreads[0.0]) < 5e3
    for quiet, noisy in zip(spreads[0.0], spreads[2e4], strict=True):
        assert noisy == pytest.approx(np.hypot(quiet, 2e4), rel=0.1)


def test_the_matched_scenarios_controller_follows_its_plant_to_the_load_pressure_servo():
    matched = scenario.load("hip-gait-two-chamber-matched")
    assert matched.controller.nominal.hydraulics.servo_model == "two-chamber"
    switched = scenario.load(
        "hip-gait-two-chamber-matched", ["plant.hydraulics.servo_model=load-pressure"]
    )
    assert switched.plant.hydraulics.servo_model == "load-pressure"
    assert switched.controller.nominal.hydraulics.servo_model == "load-pressure"


def test_the_mismatch_scenario_keeps_the_papers_model_and_the_matched_one_tracks():
    mismatch = scenario.load("hip-gait-two-chamber")
    assert mismatch.controller.nominal.hydraulics.servo_model == "load-pressure"
    assert rms([], "hip-gait-two-chamber") > 5.0
    assert rms([], "hip-gait-two-chamber-matched") <= 0.1


@pytest.mark.parametrize(
    "assignments, message",
    [
        (["controller.nominal.hydraulics.servo_model=two-chamber"], "no chamber pressures"),
        (["controller.nominal.hydraulics.coulomb_friction=50"], "needs a plant with seal"),
    ],
)
def test_a_belief_the_plant_cannot_have_is_refused_in_one_line(assignments, message):
    with pytest.raises(scenario.ScenarioError, match=message) as error:
        scenario.load("hip-gait", assignments)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("name", ["hip-gait", "treadmill-walk"])
def test_the_trace_declares_each_servos_chamber_columns_where_the_loop_writes_them(name):
    # the load observer works on a load-pressure belief only (treadmill-walk runs one)
    the_scenario = scenario.load(
        name, [TWO_CHAMBER, "duration=0.05", "controller.observer.load_bandwidth=0"]
    )
    domain = plant.domain(the_scenario)
    layout = domain.trace(the_scenario)
    compiled = parts.layout(plant.plant_model(the_scenario), domain.parts(the_scenario))
    assert len(layout.columns) == compiled.columns
    assert len(layout.chambers) == len(layout.servos) == compiled.chambers
    rollout = simulation.simulate(the_scenario)
    eta = the_scenario.plant.hydraulics.eta
    for servo, chamber in zip(layout.servos, layout.chambers, strict=True):
        for column in chamber:
            assert layout.units[layout.columns.index(column)] == "Pa"
        p1, p2 = rollout.column(chamber.pressure_1), rollout.column(chamber.pressure_2)
        np.testing.assert_allclose(p1 - eta * p2, rollout.column(servo.pressure), atol=1e-3)
        if the_scenario.sensor.pressure_delay > 0:  # late transducers read the null it starts
            # from (from row 1: row 0, as pressure_measured's, precedes the first reading)
            late = rollout.column(chamber.measured_1), rollout.column(chamber.measured_2)
            assert late[0][1] == pytest.approx(p1[0]) and late[1][1] == pytest.approx(p2[0])
    plain = scenario.load(name, ["duration=0.05"])
    assert plant.domain(plain).trace(plain).chambers == ()


def run_chamber_load_observer(torque, bandwidth, duration=2.0, delay=0.3, dt=1e-4):
    """The chamber observer's estimate of a torque ``torque(t)`` (N m) it is not told of,
    against the two-chamber servo (the chamber equations written out here) on an inertia
    integrated by scipy under a 0.7 Hz valve sine, its angle ``delay`` s late and its
    chamber transducers prompt. Returns (t, the estimate, the angle's estimate error)."""
    from scipy.integrate import solve_ivp

    h, inertia = HYDRAULICS, 1.0

    def current(t):
        return 0.3 * math.sin(2 * math.pi * 0.7 * t)

    def rates(t, x):
        rate_1, rate_2 = chamber_rates(h, current(t), x[0], x[1], x[2], x[3])
        drive = h.area_1 * h.radius * (x[2] - h.eta * x[3]) - h.damping * x[1] - torque(t)
        return [x[1], drive / inertia, rate_1, rate_2]

    start = chambers.null_pressures(SERVO, 0.0)
    truth = solve_ivp(rates, (0.0, duration), [0.0, 0.0, *start], method="LSODA",
                      dense_output=True, rtol=1e-10, atol=[1e-12, 1e-10, 1e-2, 1e-2],
                      max_step=2e-4)  # fmt: skip
    gains = ObserverGains(observer.default_gain(delay), 0.0, 0.0, delay, delay, dt, bandwidth,
                          0.0)  # fmt: skip
    estimate, history, cursor, load = observer.new_state(gains)
    state = chambers.new_state(gains, SERVO, 0.0)
    t = np.arange(round(duration / dt)) * dt
    found, errors = np.empty(t.size), np.empty(t.size)
    for k, now in enumerate(t):
        late = truth.sol(now - delay)[0] if now >= delay else 0.0
        _, _, p1, p2 = truth.sol(now)
        chambers.chamber_observer_step(estimate, history, cursor, state, load,
                                       (late, 0.0, 0.0, p1, p2), current(now), inertia, 0.0,
                                       SERVO, gains)  # fmt: skip
        found[k] = load[0]
        errors[k] = estimate[0] - truth.sol(now + dt)[0]
    return t, found, errors


@pytest.mark.slow
def test_the_chamber_load_observer_finds_a_torque_the_model_lacks():
    """A 5 N m step at 1 s that the observer is not told of (small enough that no chamber
    of the written-out equations, which know no tank floor, falls below the tank's
    pressure): from the prompt chamber transducers' P_L the load observer at 100 rad/s,
    with the load-pressure observer's closed-form gains on the two-chamber servo's
    equivalents, finds it within 1 % 0.2 s after the step, and the late angle keeps the
    estimate on the plant's."""
    t, found, errors = run_chamber_load_observer(lambda t: 5.0 * (t >= 1.0), 100.0, duration=3.0)
    assert np.abs(found[(t > 1.0) & (t < 1.02)] - 5.0).max() > 2.5  # it is not told
    assert np.abs(found[t > 1.2] - 5.0).max() < 0.05
    assert np.abs(errors[t > 2.8]).max() < 1e-3
