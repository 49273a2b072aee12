"""The axial term of a boom chord (eq. 1): a linear spring of stiffness EA / l0 and a dashpot on the chord's
elongation rate. Per chord: tension (N, positive in extension), stored energy (J) and dissipated power (W).
Every stepper's loop calls these (kernels/boom.py, kernels/lanes.py); the inextensible steppers replace the
spring by a constraint (kernels/constraints.py) and drop both.
"""

from __future__ import annotations

from .jit import kernel


@kernel(inline=True)
def axial_strain(length, l0):
    """Engineering strain of a chord of length ``length`` (m) with rest length l0 (m)."""
    return (length - l0) / l0


@kernel(inline=True)
def axial_tension(ea, strain, c_axial, rate):
    """Chord tension (N): spring EA strain plus dashpot c_axial (N s/m) times the elongation rate (m/s)."""
    return ea * strain + c_axial * rate


@kernel(inline=True)
def axial_energy(ea, l0, strain):
    """Spring energy of one chord, J."""
    return 0.5 * ea * l0 * strain * strain


@kernel(inline=True)
def axial_power(c_axial, rate):
    """Power the dashpot of one chord dissipates, W."""
    return c_axial * rate * rate
