"""EI laws of eq. 7: anchor values, the printed jumps, continuity of the smooth law, exact energy integrals."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.kernels.bending import X1, X2, ei_energy_integral, ei_value, hinge_energy, law_table
from sim.kernels.bending import hinge_moment_of as hinge_moment


def test_paper_law_verbatim_values():
    t = law_table("paper")
    assert ei_value(t, 0.05) == pytest.approx(0.0879)
    # eq. 7 as printed jumps at pi/30 (0.0879 -> 0.0218) and at pi/9 (3.48e-3 -> 3.8e-3)
    assert ei_value(t, X1 - 1e-9) == pytest.approx(0.0879)
    assert ei_value(t, X1 + 1e-9) == pytest.approx(0.307 * (X1 - X2) ** 2 + 3.48e-3, rel=1e-6)
    assert ei_value(t, X1 + 1e-9) == pytest.approx(0.0218, abs=1e-4)
    assert ei_value(t, X2 - 1e-9) == pytest.approx(3.48e-3, rel=1e-6)
    assert ei_value(t, X2 + 1e-9) == pytest.approx(3.8e-3, rel=1e-6)
    assert ei_value(t, 1.0) == pytest.approx((-1.68 * (1.0 - X2) + 3.8) * 1e-3)


def test_default_floor_is_flattened_section():
    from sim.config.scene import BoomParams

    b = BoomParams()
    assert b.flattened_ei == pytest.approx(b.youngs_modulus * 7.52e-6**3 / (48 * 0.016**2))
    assert b.flattened_ei == pytest.approx(1.415e-3, rel=1e-3)


def test_laws_are_floored_positive():
    for law in ("paper", "smooth"):
        t = law_table(law, floor=1e-4)
        assert ei_value(t, 3.0) == pytest.approx(1e-4)
        assert min(ei_value(t, x) for x in np.linspace(0, 6, 2001)) >= 1e-4 - 1e-15


def test_smooth_law_is_continuous_and_monotone():
    t = law_table("smooth")
    xs = np.linspace(0, 3.5, 20001)
    ei = np.array([ei_value(t, x) for x in xs])
    assert np.all(np.diff(ei) <= 1e-15)
    # no step larger than the steepest slope (0.69 N m^2/rad at pi/30) times the grid step: no jump
    assert np.max(np.abs(np.diff(ei))) < 0.8 * (xs[1] - xs[0])
    assert ei_value(t, X1) == pytest.approx(0.0879)
    assert ei_value(t, X2) == pytest.approx(3.8e-3)


@pytest.mark.parametrize("law", ["paper", "smooth", "constant"])
def test_energy_integral_matches_quadrature(law):
    t = law_table(law)
    for x in (0.03, X1, 0.2, X2, 0.9, 2.5, 3.0):
        s = np.linspace(0, x, 200001)
        f = np.array([ei_value(t, v) * v for v in s])
        quad = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(s)))
        assert ei_energy_integral(t, x) == pytest.approx(quad, rel=2e-4, abs=1e-12)


@given(phi=st.floats(-2.5, 2.5), hinge=st.floats(0.005, 0.05))
def test_moment_is_derivative_of_hinge_energy(phi, hinge):
    t = law_table("smooth")
    h = 1e-6
    fd = (hinge_energy(t, phi + h, hinge, 0.0266) - hinge_energy(t, phi - h, hinge, 0.0266)) / (2 * h)
    assert hinge_moment(t, phi, hinge, 0.0266) == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_curvature_scaling_keeps_the_material():
    """The same curvature on a hinge half as long gives the same EI (mesh refinement keeps the law)."""
    t = law_table("paper")
    kappa = 8.0  # 1/m
    m_long = hinge_moment(t, kappa * 0.0266, 0.0266, 0.0266)
    m_short = hinge_moment(t, kappa * 0.0133, 0.0133, 0.0266)
    assert m_short == pytest.approx(m_long)
    assert math.isfinite(m_short)
