"""The simulation: scenarios, domains, compiled plants, the closed loop (Python and native),
batches of rollouts, metrics and the dm_control environment."""
