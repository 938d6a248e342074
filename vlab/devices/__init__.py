"""Structural control devices of the physical half and their control laws.

* :mod:`vlab.devices.mr_damper` — a large-scale magnetorheological damper:
  the Spencer phenomenological Bouc–Wen model with current-dependent
  parameters, the PWM current driver and the coil (seed 002);
* :mod:`vlab.devices.damper_control` — the damper command laws: passive-on,
  passive-off, clipped-optimal and overdriven clipped-optimal, with the LQG
  regulator they are built on.
"""
