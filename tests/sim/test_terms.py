"""The per-element laws every stepper's loop calls (kernels/axial.py, hub_contact.py, damping.py, loads.py):
each conservative force is minus the derivative of its energy (central differences, error O(h^2)), each damper
dissipates (power = -force . velocity >= 0) and damps nothing it must not (rigid rotation with the hub, sliding
along the boom), and each load's power is its force times the velocity."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.kernels.axial import axial_energy, axial_power, axial_strain, axial_tension
from sim.kernels.damping import lateral_damping, tangent_inverse
from sim.kernels.hub_contact import contact_energy, contact_force, hub_contact
from sim.kernels.loads import gravity_force, load_power

EA, L0 = 7.0e4, 0.0266  # N, m: the paper boom's axial stiffness and element


def _d(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


@given(st.floats(-0.02, 0.02))
def test_axial_tension_is_the_energy_derivative(strain):
    length = L0 * (1.0 + strain)
    fd = _d(lambda l: axial_energy(EA, L0, axial_strain(l, L0)), length, 1e-9)
    assert axial_tension(EA, axial_strain(length, L0), 0.0, 0.0) == pytest.approx(fd, rel=1e-6, abs=1e-6)


@given(st.floats(0.0, 10.0), st.floats(-5.0, 5.0))
def test_axial_dashpot_dissipates(c, rate):
    assert axial_tension(0.0, 0.0, c, rate) * rate == pytest.approx(axial_power(c, rate))
    assert axial_power(c, rate) >= 0.0


@given(st.floats(0.0, 3e-4))
def test_contact_force_is_the_energy_derivative_and_c1(pen):
    k, delta = 1e8, 1e-5
    h = 1e-10
    fd = (contact_energy(k, delta, pen + h) - contact_energy(k, delta, max(pen - h, 0.0))) / (pen + h - max(pen - h, 0))
    assert contact_force(k, delta, pen) == pytest.approx(fd, rel=1e-4, abs=k * h)
    below, above = contact_force(k, delta, delta * (1 - 1e-12)), contact_force(k, delta, delta * (1 + 1e-12))
    assert below == pytest.approx(above, rel=1e-9)  # continuous force at the ramp's end


def test_hub_contact_is_radial_and_minus_the_gradient():
    k, delta, rs = 5e4, 2e-5, 0.05
    rng = np.random.default_rng(0)
    for _ in range(50):
        r = rng.uniform(0.97, 1.02) * rs
        a = rng.uniform(-math.pi, math.pi)
        x, y = r * math.cos(a), r * math.sin(a)
        fx, fy = hub_contact(x, y, rs, k, delta)

        def e(px, py):
            return contact_energy(k, delta, max(rs - math.hypot(px, py), 0.0))

        h = 1e-9
        gx = (e(x + h, y) - e(x - h, y)) / (2 * h)
        gy = (e(x, y + h) - e(x, y - h)) / (2 * h)
        assert fx == pytest.approx(-gx, rel=1e-5, abs=1e-6 * k * delta)
        assert fy == pytest.approx(-gy, rel=1e-5, abs=1e-6 * k * delta)
        if r >= rs:
            assert fx == fy == 0.0
        else:
            assert fx * x + fy * y > 0.0 and abs(fx * y - fy * x) <= 1e-12 * math.hypot(fx, fy) * r


@settings(max_examples=200)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-1, 1), st.floats(-1, 1), st.floats(-20, 20),
       st.floats(-math.pi, math.pi))
def test_lateral_damping_dissipates_and_spares_rigid_rotation_and_sliding(vx, vy, x, y, omega, a):
    tx, ty = 2.0 * math.cos(a), 2.0 * math.sin(a)  # the sum of two unit chords
    t_inv = tangent_inverse(tx * tx + ty * ty)
    c = 0.3
    fx, fy, power, torque = lateral_damping(vx, vy, x, y, omega, tx, ty, t_inv, c)
    rx, ry = vx + omega * y, vy - omega * x  # velocity relative to the hub frame
    assert power >= 0.0 and power == pytest.approx(-(fx * rx + fy * ry), rel=1e-9, abs=1e-12)
    assert abs(fx * tx + fy * ty) <= 1e-9 * (abs(fx) + abs(fy) + 1e-12) * 2.0  # no force along the boom
    assert torque == pytest.approx(-(x * fy - y * fx), rel=1e-12, abs=1e-15)
    # a particle riding with the hub (v = omega z x r) plus any sliding along the tangent: nothing
    s = 0.7
    rigid = lateral_damping(-omega * y + s * tx, omega * x + s * ty, x, y, omega, tx, ty, t_inv, c)
    assert max(abs(rigid[0]), abs(rigid[1])) <= 1e-9 * c * (abs(omega) + abs(s) + 1.0) * 2.0


def test_degenerate_tangent_damps_the_whole_relative_velocity():
    assert tangent_inverse(0.0) == 0.0
    fx, fy, power, _ = lateral_damping(1.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5)
    assert (fx, fy) == (-0.5, 1.0) and power == pytest.approx(2.5)


@given(st.floats(0.0, 1.0), st.floats(-10, 10), st.floats(-10, 10), st.floats(-5, 5), st.floats(-5, 5))
def test_load_power_is_force_times_velocity(m, gx, gy, vx, vy):
    fx, fy = gravity_force(m, gx, gy)
    assert (fx, fy) == (m * gx, m * gy)
    assert load_power(fx, fy, vx, vy) == pytest.approx(fx * vx + fy * vy)
