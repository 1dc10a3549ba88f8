"""Hydraulics of the rotary servo: the paper's Table 1 parameters and the per-step flow math.

    Q_L  = Cd*w*x_v*sqrt(max(0, Ps - sgn(x_v)*P_L) / rho)
    P_L' = gamma*(Q_L - Omega1*R*omega - Ct*P_L),   gamma = 2*(1 + eta^2)*beta_e/Vt
    x_v  = Kv*u,  or  tau_v*x_v' = Kv*u - x_v  with spool dynamics

P_L lives in [-eta*Ps, Ps] (both chamber pressures within [0, Ps]).
"""

import math

from pydantic import BaseModel, ConfigDict, Field

from controllers.kernel import kernel
from controllers.servo_model import ServoModel, pressure_drop


class HydraulicParameters(BaseModel):
    """Physical parameters of valve and cylinder (SI units); defaults are the paper's Table 1."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    area_1: float = Field(2.4e-4, gt=0, description="effective area of chamber 1 (Omega1), m^2")
    area_2: float = Field(4.9e-4, gt=0, description="effective area of chamber 2 (Omega2), m^2")
    radius: float = Field(0.06, gt=0, description="radius of the curved cylinder (R), m")
    viscous_friction: float = Field(
        850.0, ge=0, description="viscous friction of the piston (b), N/(m/s)"
    )
    bulk_modulus: float = Field(7.45e8, gt=0, description="effective bulk modulus of oil, Pa")
    volume_1: float = Field(2.09e-5, gt=0, description="volume of chamber 1 (V1), m^3")
    volume_2: float = Field(6.96e-5, gt=0, description="volume of chamber 2 (V2), m^3")
    leakage: float = Field(8e-13, ge=0, description="leakage coefficient (Ct), m^3/(Pa s)")
    supply_pressure: float = Field(5e6, gt=0, description="supply pressure (Ps), Pa")
    density: float = Field(850.0, gt=0, description="oil density (rho), kg/m^3")
    discharge_coefficient: float = Field(
        0.8, gt=0, le=1, description="orifice discharge coefficient (Cd)"
    )
    area_gradient: float = Field(1.2e-2, gt=0, description="orifice area gradient (w), m")
    valve_gain: float = Field(1.26e-4, gt=0, description="spool stroke per input (Kv), m/V")
    max_valve_current: float = Field(10.0, gt=0, description="valve input limit, V")
    spool_time_constant: float = Field(
        0.0, ge=0, description="first-order spool lag (tau_v), s; 0 = none, as in the paper"
    )

    @property
    def eta(self):
        """Area ratio Omega2/Omega1."""
        return self.area_2 / self.area_1

    @property
    def gamma(self):
        """Pressure stiffness 2*(1 + eta^2)*beta_e/Vt, Pa/m^3."""
        return 2.0 * (1.0 + self.eta**2) * self.bulk_modulus / (self.volume_1 + self.volume_2)

    @property
    def displacement(self):
        """Omega1*R: torque per load pressure (N m/Pa), flow per hip speed (m^3/rad)."""
        return self.area_1 * self.radius

    @property
    def damping(self):
        """b*R^2, the piston friction as a hip damping, N m s/rad."""
        return self.viscous_friction * self.radius**2

    @property
    def orifice_coefficient(self):
        """Cd*w/sqrt(rho): flow per spool stroke and sqrt(pressure drop)."""
        return self.discharge_coefficient * self.area_gradient / math.sqrt(self.density)

    @property
    def psi1(self):
        """gamma*Omega1*R, Pa/rad."""
        return self.gamma * self.displacement

    @property
    def psi2(self):
        """gamma*Ct, 1/s."""
        return self.gamma * self.leakage

    @property
    def flow_gain(self):
        """H = gamma*Cd*w*Kv/sqrt(rho)."""
        return self.gamma * self.orifice_coefficient * self.valve_gain

    @property
    def min_pressure(self):
        """-eta*Ps, the lowest load pressure (chamber 1 empty, chamber 2 at supply), Pa."""
        return -self.eta * self.supply_pressure

    @property
    def peak_torque(self):
        """Ps*Omega1*R, N m."""
        return self.supply_pressure * self.displacement

    def phi1(self, inertia):
        """b*R^2/J, 1/s."""
        return self.damping / inertia

    def phi2(self, inertia):
        """Omega1*R/J."""
        return self.displacement / inertia

    def natural_frequency(self, inertia):
        """Hydraulic natural frequency sqrt(phi2*psi1) of the linearised servo, rad/s."""
        return math.sqrt(self.phi2(inertia) * self.psi1)

    def servo_model(self):
        """The servo coefficients a controller assumes for these hydraulics."""
        return ServoModel(
            damping=self.damping,
            displacement=self.displacement,
            psi1=self.psi1,
            psi2=self.psi2,
            flow_gain=self.flow_gain,
            supply_pressure=self.supply_pressure,
            min_pressure=self.min_pressure,
            max_valve_current=self.max_valve_current,
        )


@kernel
def valve_flow(spool_stroke, pressure, supply_pressure, orifice_coefficient):
    """Load flow Q_L (m^3/s) through the valve at spool stroke x_v (m), load pressure P_L (Pa)."""
    return (
        orifice_coefficient
        * spool_stroke
        * math.sqrt(pressure_drop(spool_stroke, pressure, supply_pressure))
    )


@kernel
def pressure_rate(flow, hip_velocity, pressure, gamma, displacement, leakage):
    """dP_L/dt (Pa/s) from the load flow (m^3/s) and the hip velocity (rad/s)."""
    return gamma * (flow - displacement * hip_velocity - leakage * pressure)


@kernel
def spool_rate(spool_stroke, valve_current, valve_gain, time_constant):
    """dx_v/dt (m/s) of the first-order spool."""
    return (valve_gain * valve_current - spool_stroke) / time_constant
