"""Forces are minus the gradient of the stored energy (finite differences on random configurations), and the
hub torque is minus the derivative of the energy with respect to the hub angle."""

import math

import numpy as np
import pytest

import sim
from sim.kernels import layout as L
from sim.kernels.boom import boom_energy, boom_forces


def _energy(s: sim.Simulator, pos: np.ndarray, theta: float = 0.0) -> float:
    m = s.model
    out = np.zeros(L.N_ENERGY)
    boom_energy(m.arrays, pos, np.zeros_like(pos), s.free_start, math.cos(theta), math.sin(theta), 0.0,
                m.params[L.P_I_HUB], out)
    return out[L.E_AXIAL] + out[L.E_BENDING] + out[L.E_CONTACT]


def _forces(s: sim.Simulator, pos: np.ndarray, theta: float = 0.0):
    m = s.model
    F = np.zeros_like(pos)
    diag = np.zeros(8)
    tau = boom_forces(m.arrays, pos, np.zeros_like(pos), s.free_start, math.cos(theta), math.sin(theta), 0.0, F,
                      np.zeros_like(pos), np.ones(pos.shape[:2]), diag)
    return F, tau


def _random_state(law: str, seed: int, free: int):
    # EA lowered to 30 N so axial, bending and contact forces are of one size and all are checked. The scene's
    # per-boom EI and stowage imperfections stay on (they enter the forces); releases are immediate.
    s = sim.Simulator("booms_rotatable_hub", **{"booms.ei_law": law, "booms.youngs_modulus": 30.0 / 7.52e-6,
                                                "booms.damping_ratio": 0.0, "booms.axial_damping_ratio": 0.0,
                                                "hub.contact_stiffness": 50.0, "imperfections.release_jitter": 0.0})
    assert np.ptp(s.model.ei_boom) > 0.0
    s.release_particles(free)
    rng = np.random.default_rng(seed)
    n = s.model.n_particles
    fs = n - free
    s.pos[:, fs:] += rng.normal(scale=0.15 * s.model.element_length, size=s.pos[:, fs:].shape)
    s.pos[:, fs:] *= rng.uniform(0.97, 1.0)  # pull some particles inside their stowed radius: contact
    return s


@pytest.mark.parametrize("law,seed,free", [("constant", 0, 31), ("smooth", 1, 12), ("smooth", 2, 31),
                                           ("constant", 3, 1), ("smooth", 4, 2)])
def test_force_is_minus_energy_gradient(law, seed, free):
    s = _random_state(law, seed, free)
    n = s.model.n_particles
    F, _ = _forces(s, s.pos)
    h = 1e-7
    worst = 0.0
    for b in range(s.model.n_booms):
        for i in range(n - free, n):
            for k in range(2):
                p = s.pos.copy()
                p[b, i, k] += h
                ep = _energy(s, p)
                p[b, i, k] -= 2 * h
                em = _energy(s, p)
                fd = -(ep - em) / (2 * h)
                worst = max(worst, abs(F[b, i, k] - fd))
    assert worst < 1e-5 * max(1.0, np.abs(F).max())


@pytest.mark.parametrize("seed", [5, 6])
def test_hub_torque_is_minus_energy_derivative(seed):
    s = _random_state("smooth", seed, 10)
    _, tau = _forces(s, s.pos)
    h = 1e-7

    def energy_at(theta):
        p = s.pos.copy()
        c, sn = math.cos(theta), math.sin(theta)
        fs = s.free_start[0]
        riding = s.model.stowed[:, :fs]
        p[:, :fs, 0] = c * riding[..., 0] - sn * riding[..., 1]
        p[:, :fs, 1] = sn * riding[..., 0] + c * riding[..., 1]
        return _energy(s, p, theta)

    fd = -(energy_at(h) - energy_at(-h)) / (2 * h)
    assert tau == pytest.approx(fd, rel=1e-5, abs=1e-8)


def test_internal_forces_exert_no_net_torque():
    """Springs, hinges and radial contact are internal: free-particle torques plus the hub torque vanish."""
    s = _random_state("smooth", 7, 15)
    F, tau = _forces(s, s.pos)
    fs = s.free_start[0]
    free_torque = np.sum(s.pos[:, fs:, 0] * F[:, fs:, 1] - s.pos[:, fs:, 1] * F[:, fs:, 0])
    scale = np.sum(np.abs(F[:, fs:]) * np.abs(s.pos[:, fs:]))
    assert abs(tau + free_torque) < 1e-12 * scale


@pytest.mark.parametrize("seed", range(3))
def test_hinge_dashpot_power_is_minus_its_forces_work(seed):
    """The hinge dashpots (booms.bending_damping_time) alone, at random velocities and hub rate: the power the
    kernel books equals minus the rate of work of the forces and hub torque they add (a generalized force
    -c phi' grad(phi)), and it is positive."""
    s = _random_state("smooth", seed, 20)
    on = sim.Simulator(s.scene.replace(**{"booms.bending_damping_time": 5e-5}))
    on.release_particles(20)
    m = on.model
    rng = np.random.default_rng(seed)
    vel = rng.normal(scale=0.5, size=s.pos.shape)
    omega = rng.normal()
    fs = s.free_start[0]
    vel[:, :fs, 0], vel[:, :fs, 1] = -omega * s.pos[:, :fs, 1], omega * s.pos[:, :fs, 0]  # riding: with the hub
    flags = m.flags.copy()
    flags[:] = 0
    flags[L.F_HUB_FREE] = 1
    out = {}
    for bend in (0, 1):
        flags[L.F_BENDING_DAMPING] = bend
        F = np.zeros_like(s.pos)
        diag = np.zeros(L.N_DIAG)
        params = m.params.copy()
        params[L.P_EA] = 0.0
        tau = boom_forces(m.arrays._replace(flags=flags.copy(), params=params), s.pos, vel, s.free_start, 1.0, 0.0,
                          omega, F, np.zeros_like(s.pos), np.ones(s.pos.shape[:2]), diag)
        out[bend] = (F, tau, diag[L.D_POWER])
    dF, dtau = out[1][0] - out[0][0], out[1][1] - out[0][1]
    work = float(np.sum(dF[:, fs:] * vel[:, fs:])) + dtau * omega
    assert out[1][2] > 0.0 and out[0][2] == 0.0
    assert work == pytest.approx(-out[1][2], rel=1e-9)
