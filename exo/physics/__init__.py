"""The physics: the hydraulic servo, its MuJoCo actuator, the leg's segments and the gait."""
