"""The hydraulic parameter set and the flow math against the numbers of docs/physics.md §1."""

import math

import pytest
from pydantic import ValidationError

from exo.physics.hydraulics import HydraulicParameters, pressure_rate, spool_stroke, valve_flow

BENCH_INERTIA = 0.06  # kg m^2


@pytest.fixture
def table1():
    return HydraulicParameters()


def test_derived_coefficients_match_the_documented_values(table1):
    assert table1.eta == pytest.approx(2.042, rel=1e-3)
    assert table1.gamma == pytest.approx(8.51e13, rel=1e-3)
    assert table1.phi1(BENCH_INERTIA) == pytest.approx(51.0, rel=1e-3)
    assert table1.phi2(BENCH_INERTIA) == pytest.approx(2.4e-4, rel=1e-3)
    assert table1.psi1 == pytest.approx(1.225e9, rel=1e-3)
    assert table1.psi2 == pytest.approx(68.1, rel=1e-3)
    assert table1.flow_gain == pytest.approx(3.53e6, rel=1e-3)
    assert table1.phi2(BENCH_INERTIA) * table1.flow_gain == pytest.approx(847, rel=1e-3)
    assert table1.peak_torque == pytest.approx(72.0, rel=1e-6)


def test_hydraulic_natural_frequency_is_86_hz(table1):
    frequency_hz = table1.natural_frequency(BENCH_INERTIA) / (2 * math.pi)
    assert frequency_hz == pytest.approx(86.0, rel=0.01)


def test_no_load_velocity_gain_is_6_4_rad_per_s_per_volt(table1):
    flow = valve_flow(
        table1.valve_gain * 1.0, 0.0, table1.supply_pressure, table1.orifice_coefficient
    )
    assert flow / table1.displacement == pytest.approx(6.4, rel=0.01)


@pytest.mark.parametrize(
    "field", ["area_1", "volume_2", "supply_pressure", "density", "bulk_modulus"]
)
def test_non_positive_physical_values_are_refused_by_name(field):
    with pytest.raises(ValidationError, match=field):
        HydraulicParameters(**{field: -1.0})


def test_orifice_argument_never_goes_negative(table1):
    ps = table1.supply_pressure
    # opening towards a chamber already above supply: no flow, no NaN
    assert valve_flow(1e-4, 1.2 * ps, ps, table1.orifice_coefficient) == 0.0
    assert valve_flow(-1e-4, -1.2 * ps, ps, table1.orifice_coefficient) == 0.0
    # the drop is Ps - sgn(x_v) P_L
    expected = table1.orifice_coefficient * 1e-4 * math.sqrt(ps - 1e6)
    assert valve_flow(1e-4, 1e6, ps, table1.orifice_coefficient) == pytest.approx(expected)
    expected = table1.orifice_coefficient * -1e-4 * math.sqrt(ps + 1e6)
    assert valve_flow(-1e-4, 1e6, ps, table1.orifice_coefficient) == pytest.approx(expected)


def test_pressure_rate_balances_flow_motion_and_leakage(table1):
    # a flow exactly matching the displacement and the leakage holds the pressure
    pressure = 2e6
    velocity = 0.5
    flow = table1.displacement * velocity + table1.leakage * pressure
    assert pressure_rate(
        flow, velocity, pressure, table1.gamma, table1.displacement, table1.leakage
    ) == pytest.approx(0.0, abs=1e-3)


def test_spool_lag_approaches_the_commanded_stroke(table1):
    # first-order lag tau x_v' = Kv u - x_v, stepped exactly: Kv u (1 - exp(-t/tau)) from rest
    tau, dt = 0.01, 1e-4
    decay = math.exp(-dt / tau)
    stroke = 0.0
    for _ in range(100):
        stroke = spool_stroke(stroke, 1.0, table1.valve_gain, decay)
    assert stroke == pytest.approx(table1.valve_gain * (1 - math.exp(-100 * dt / tau)), rel=1e-12)
    assert spool_stroke(table1.valve_gain, 1.0, table1.valve_gain, decay) == table1.valve_gain
