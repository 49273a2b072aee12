"""Assemble a Scene into the arrays the kernels use, the list of active terms and the stable-step bound.

Leave out what a scene does not need: a term whose coefficient is zero or whose part is absent gets flag 0 and
is never evaluated; ``Model.active_terms`` names exactly what the stepper runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..config.scene import Scene
from ..errors import SceneError
from ..kernels import layout as L
from ..kernels.bending import ei_max, ei_value, law_table
from ..kernels.structs import BoomArrays
from .geometry import clamp_directions, root_geometry, stowed_spiral, straight_booms
from .imperfections import draw_booms
from .membrane import MembraneModel, build_membrane
from .symmetry import cyclic_obstacle

BETA1 = 1.8751040687119611  # first root of cos(b) cosh(b) = -1 (clamped-free beam)
CONTACT_BENDING_FACTOR = 24.0  # contact penalty = 24 EI_max / l0^3, the bending stiffness scale of a particle:
# it never limits the step of any stepper, and the ~3 N radial loads of the stowed booms sink ~25 um.
BOOM_CONTACT_FRACTION = 8.0  # boom-boom penalty = EA / (8 l0): the stable step shrinks by ~5 %, and a 10 m/s
# impact of two boom particles penetrates ~4 % of the boom thickness (v sqrt(m / 2k))
MEMBRANE_BOOM_FRACTION = 10.0  # membrane-boom penalty per node mass = omega_max^2 / 10 of the membrane's rows:
# the film's tension on a boom presses nodes in by < 10 % of the boom thickness
CONTACT_RAMP = 0.1  # contact force ramps up quadratically over 10 % of the stowed thickness (C1 onset)


@dataclass(frozen=True)
class Model:
    """Arrays of one scene (hub frame, hub angle 0). Shapes: (n_booms, n_particles, 2) unless noted."""

    scene: Scene
    n_booms: int
    n_particles: int
    element_length: float  # m
    stowed: np.ndarray  # initial positions (spiral or straight), m
    clamp_dir: np.ndarray  # direction imposed by each particle when it is the clamp
    r_stow: np.ndarray  # (n_booms, n_particles) radius below which hub contact pushes out, m
    mass: np.ndarray  # (n_particles,) lumped masses, kg
    params: np.ndarray  # (layout.N_PARAMS,)
    flags: np.ndarray  # (layout.N_FLAGS,) int64
    ei_table: np.ndarray
    ei_boom: np.ndarray  # (n_booms,) scale of each boom's EI law (imperfections; 1 = nominal)
    tip_force: np.ndarray  # (n_booms, 2) inertial frame, N
    initial_free_start: np.ndarray  # (n_booms,) int64
    active_terms: tuple[str, ...]
    copies: int  # 1, or n_booms when one boom stands for all by cyclic symmetry
    omega_max: float  # upper bound of the highest natural frequency, rad/s
    damping_rate_max: float  # upper bound of the damping rate of any mode, 1/s
    first_mode: float  # analytic first bending frequency of the deployed cantilever, rad/s
    membrane: MembraneModel | None = None  # None: no membrane arrays, terms or kernel work

    @cached_property
    def arrays(self) -> BoomArrays:
        """The constant arrays the kernels take (kernels/structs.BoomArrays), the model's own (C-contiguous)."""
        return BoomArrays(*(np.ascontiguousarray(a) for a in (
            self.stowed, self.clamp_dir, self.r_stow, self.mass, self.params, self.flags, self.ei_table,
            self.ei_boom, self.tip_force)))

    @property
    def conserves_angular_momentum(self) -> bool:
        """Whether the physics conserves the total angular momentum about the hub axis (no EXTERNAL_TORQUE term
        active)."""
        return not EXTERNAL_TORQUE.intersection(self.active_terms)

    @property
    def stable_dt(self) -> float:
        """Largest stable explicit step (s): 2/omega_max reduced for damping, (sqrt(1+z^2)-z)."""
        return stable_step(self.omega_max, self.damping_rate_max)


def stable_step(omega_max: float, damping_rate: float) -> float:
    """Largest stable explicit step (s) of a system with top frequency omega_max (rad/s) damped at damping_rate
    (1/s): 2/omega_max reduced for damping, (sqrt(1+z^2)-z) with z = damping_rate / (2 omega_max)."""
    z = damping_rate / (2.0 * omega_max)
    return 2.0 / omega_max * (math.sqrt(1.0 + z * z) - z)



def first_bending_frequency(ei: float, rho_a: float, length: float) -> float:
    """Euler-Bernoulli clamped-free first mode, rad/s: beta1^2 sqrt(EI / (rho A L^4))."""
    return BETA1**2 * math.sqrt(ei / (rho_a * length**4))


def boom_contact_gap(thickness: float, t_stow: float, l0: float, hub_radius: float, radius_sd: float) -> float:
    """Centre-line distance (m) at which boom-boom contact starts: the boom thickness less the sagitta of a chord
    on the innermost coil layer, l0^2 / (8 r), and the largest difference of two booms' stowage radius offsets
    (6 sd: each clipped at 3 sd). The coil's layers lie t_stow apart on arcs, but the chain's chords cut inside
    the arcs, so without this the discretized stowage would start in contact; it tends to the thickness as l0
    goes to zero."""
    sagitta = l0 * l0 / (8.0 * (hub_radius + 0.5 * t_stow))
    return max(min(thickness, t_stow) - sagitta - 6.0 * radius_sd, 0.1 * thickness)


# what turns each term on (the scene field a user changes to leave it out), in the order Model.active_terms lists
TERMS = {
    "boom_axial": "always (booms.youngs_modulus)",
    "boom_axial_constraint": "an inextensible stepper (run.stepper = 'rattle')",
    "boom_bending": "always (booms.ei_law)",
    "boom_root_clamp": "always",
    "boom_axial_damping": "booms.axial_damping_ratio > 0",
    "boom_lateral_damping": "booms.damping_ratio > 0",
    "boom_bending_damping": "booms.bending_damping_time > 0",
    "hub_contact": "hub.contact",
    "hub_contact_constraint": "hub.contact_model = 'rigid'",
    "hub_rotation": "hub.rotatable",
    "bearing_friction": "hub.friction_coefficient, hub.friction_radius and the normal load > 0",
    "gravity": "in-plane loads.gravity",
    "tip_force": "loads.tip_force",
    "membrane_springs": "a [membrane] section",
    "membrane_buckling": "a [membrane] section",
    "membrane_damping": "membrane.damping_ratio > 0",
    "membrane_ties": "a [membrane] section",
    "boom_contact": "contact.booms",
    "membrane_hub_contact": "contact.membrane_hub",
    "membrane_boom_contact": "contact.membrane_booms",
}
# terms that put a torque about the hub axis on the system from outside: with any of them active, the total angular
# momentum is not conserved by the physics (the conservation checks and Results say so)
EXTERNAL_TORQUE = frozenset({"bearing_friction", "gravity", "tip_force"})
TERM_FLAGS = {"boom_axial_damping": L.F_AXIAL_DAMPING, "boom_lateral_damping": L.F_LATERAL_DAMPING,
              "boom_bending_damping": L.F_BENDING_DAMPING,
              "hub_contact": L.F_CONTACT, "hub_contact_constraint": L.F_CONTACT_CONSTRAINT,
              "hub_rotation": L.F_HUB_FREE, "bearing_friction": L.F_FRICTION,
              "gravity": L.F_GRAVITY, "tip_force": L.F_TIP_FORCE, "boom_contact": L.F_BOOM_CONTACT,
              "membrane_hub_contact": L.F_MEMBRANE_HUB, "membrane_boom_contact": L.F_MEMBRANE_BOOMS,
              "boom_axial_constraint": L.F_CONSTRAINED, "membrane_springs": L.F_MEMBRANE}


def scene_terms(scene: Scene, inextensible: bool = False) -> tuple[str, ...]:
    """The terms a scene needs (TERMS order): a term whose coefficient is zero or whose part is absent is left
    out, and its kernel flag is 0. inextensible: the chords are constraints (no axial spring or dashpot)."""
    rigid_contact = scene.hub.contact_model == "rigid"
    hub, bm, g, mem, con = scene.hub, scene.booms, scene.loads.gravity, scene.membrane, scene.contact
    load = hub.normal_load if hub.normal_load is not None else abs(g[2])
    on = {
        "boom_axial": not inextensible,
        "boom_axial_constraint": inextensible,
        "boom_bending": True,
        "boom_root_clamp": True,
        "boom_axial_damping": bm.axial_damping_ratio > 0.0 and not inextensible,
        "boom_lateral_damping": bm.damping_ratio > 0.0,
        "boom_bending_damping": bm.bending_damping_time > 0.0,
        "hub_contact": hub.contact and not rigid_contact,
        "hub_contact_constraint": hub.contact and rigid_contact,
        "hub_rotation": hub.rotatable,
        "bearing_friction": (hub.rotatable and hub.friction_coefficient > 0.0 and hub.friction_radius > 0.0
                             and load > 0.0),
        "gravity": g[0] != 0.0 or g[1] != 0.0,
        "tip_force": any(f != 0.0 for f in scene.loads.tip_force),
        "membrane_springs": mem is not None,
        "membrane_buckling": mem is not None,
        "membrane_damping": mem is not None and mem.damping_ratio > 0.0,
        "membrane_ties": mem is not None,
        "boom_contact": con.booms,
        "membrane_hub_contact": mem is not None and con.membrane_hub,
        "membrane_boom_contact": mem is not None and con.membrane_booms,
    }
    return tuple(name for name in TERMS if on[name])


def build_model(scene: Scene, cyclic: bool = False, inextensible: bool = False,
                implicit_axial: bool = False) -> Model:
    """Arrays, coefficients and active terms of the boom-hub system of a scene.

    cyclic: simulate boom 0 only, with the hub's inertia and friction divided by the boom count. Exact for a
    cyclically symmetric scene because booms interact only through the hub (raise SceneError otherwise).
    inextensible: chords keep length l0 by constraints (RATTLE); the axial spring and dashpot drop out.
    implicit_axial: the axial springs and dashpots are solved implicitly per boom by the constraint solver. With
    either, the axial rows leave the step's bound."""
    hub, bm, loads = scene.hub, scene.booms, scene.loads
    if cyclic and (why := cyclic_obstacle(scene)):
        raise SceneError("run.stepper", scene.run.stepper, f"a stepper without cyclic reduction: {why}")
    terms = scene_terms(scene, inextensible)
    copies = bm.count if cyclic else 1
    nb, n = bm.count // copies, bm.particles
    l0 = bm.element_length
    ea = bm.youngs_modulus * bm.area * bm.axial_stiffening
    rho_a = bm.density * bm.area
    m_e = rho_a * l0
    mass = np.full(n, m_e)
    mass[0] = mass[-1] = 0.5 * m_e
    floor = bm.flattened_ei if bm.ei_floor is None else bm.ei_floor
    if bm.ei_law != "constant" and not 0.0 < floor < 3.48e-3:
        raise SceneError("booms.ei_floor (flattened section E A^3 / 48 w^2)", floor,
                         "(0, 3.48e-3) N m^2, below the measured law; set booms.ei_floor")
    table = law_table(bm.ei_law, bm.ei_constant, floor)
    table[:, 1:] *= bm.ei_scale
    ei0 = float(ei_value(table, 0.0))
    k_ax = ea / l0
    draws = draw_booms(scene.imperfections, bm.count)
    if bm.layout == "spiral":
        t_stow = bm.thickness if bm.stowed_thickness is None else bm.stowed_thickness
        stowed = stowed_spiral(bm.count, n, l0, hub.radius, t_stow, draws.phase, draws.radius)[:nb]
        free0 = np.full(nb, n, dtype=np.int64)
    else:
        t_stow = bm.thickness
        stowed = straight_booms(bm.count, n, l0, hub.radius)[:nb]
        free0 = np.ones(nb, dtype=np.int64)
    clamp = clamp_directions(stowed, hub.radius, draws.phase[:nb])
    ei_boom = draws.ei_scale[:nb].copy()
    r_stow = np.linalg.norm(stowed, axis=2)

    omega1 = first_bending_frequency(ei0, rho_a, bm.length)
    c_ax = bm.axial_damping_ratio * math.sqrt(k_ax * m_e)  # zeta at the chain's top axial mode 2 sqrt(k/m)
    alpha = 2.0 * bm.damping_ratio * omega1  # mass-proportional: zeta_1 = alpha / (2 omega_1)
    beta_b = bm.bending_damping_time  # stiffness proportional: zeta = beta omega / 2
    k_c = (hub.contact_stiffness or CONTACT_BENDING_FACTOR * ei_max(table) / l0**3) if "hub_contact" in terms else 0.0

    # the fold is laid on the nominal stowage: the ties are slack cords, so sub-millimetre stowage offsets of the
    # booms leave the film's state unchanged, and one membrane serves every replica
    nominal = stowed if draws.ideal else stowed_spiral(bm.count, n, l0, hub.radius, t_stow)[:nb]
    membrane = (build_membrane(scene, nominal, l0, m_e, t_stow) if scene.membrane is not None else None)
    g = loads.gravity
    if hub.normal_load is not None:
        w = hub.normal_load
    else:
        m_membrane = float(membrane.mass.sum()) if membrane is not None else 0.0
        w = abs(g[2]) * (hub.mass + bm.count * float(mass.sum()) + m_membrane)
    tau_f = hub.friction_coefficient * w * hub.friction_radius / copies if "bearing_friction" in terms else 0.0

    _, tangents = root_geometry(bm.count, hub.radius)
    tangents = tangents[:nb]
    normals = np.stack([-tangents[:, 1], tangents[:, 0]], axis=1)
    tip = loads.tip_force[0] * tangents + loads.tip_force[1] * normals

    params = np.zeros(L.N_PARAMS)
    params[L.P_EA] = 0.0 if inextensible else ea
    params[L.P_L0] = l0
    params[L.P_C_AXIAL] = c_ax
    params[L.P_ALPHA_LAT] = alpha
    params[L.P_C_BENDING] = beta_b * ei0  # a hinge of length h: dashpot beta EI0 / h
    params[L.P_K_CONTACT] = k_c
    params[L.P_EI_REF] = bm.ei_reference_length
    params[L.P_TAU_FRICTION] = tau_f
    params[L.P_I_HUB] = hub.inertia / copies
    params[L.P_GX], params[L.P_GY] = g[0], g[1]
    params[L.P_STRAIN_LIMIT] = scene.run.strain_limit
    params[L.P_ENERGY_LIMIT] = scene.run.energy_limit
    params[L.P_CONTACT_DELTA] = CONTACT_RAMP * t_stow
    params[L.P_GZ] = g[2] if membrane is not None else 0.0
    con = scene.contact
    k_booms = con.boom_stiffness or k_ax / bm.axial_stiffening / BOOM_CONTACT_FRACTION
    k_booms = k_booms if "boom_contact" in terms else 0.0
    params[L.P_K_BOOMS] = k_booms
    params[L.P_C_BOOMS] = 2.0 * con.damping_ratio * math.sqrt(k_booms * 0.5 * m_e)  # reduced mass m/2
    params[L.P_BOOM_GAP] = boom_contact_gap(bm.thickness, t_stow, l0, hub.radius, scene.imperfections.radius_sd)
    params[L.P_SKIN] = con.skin
    params[L.P_HUB_RADIUS] = hub.radius
    params[L.P_ZETA_CONTACT] = con.damping_ratio
    if membrane is not None:  # 1/16 of the stiffest membrane row each: the step is nearly unchanged
        k_node = float(membrane.mass.min()) * membrane.omega_max**2 / 16.0
        params[L.P_K_MEMBRANE_HUB] = k_node if "membrane_hub_contact" in terms else 0.0
        k_mb = membrane.omega_max**2 / MEMBRANE_BOOM_FRACTION
        params[L.P_K_MEMBRANE_BOOMS] = k_mb if "membrane_boom_contact" in terms else 0.0
    params[L.P_MB_RADIUS] = 0.5 * bm.thickness
    params[L.P_MB_HALF_WIDTH] = 0.5 * bm.width

    flags = np.zeros(L.N_FLAGS, dtype=np.int64)
    for name, flag in TERM_FLAGS.items():
        flags[flag] = name in terms
    if implicit_axial:
        flags[L.F_CONSTRAINED] = flags[L.F_AXIAL_IMPLICIT] = 1

    # Gershgorin bound on omega^2 (rows of M^-1 K): axial 4k/m, bending stencil 16 (+8 at the root half-hinge)
    # EI/l0^3, contact; the tip has half mass but fewer neighbours. Boom-boom contact: one contact puts 2 k_booms
    # on the row of each particle it involves (k g g^T with |g| sums of 2); the bound takes one contact per
    # particle (measured: under 2 contacts per 100 steps in the whole system), and the cfl margin of 0.9 keeps two
    # simultaneous contacts on one particle stable (omega grows by < 6 %).
    # With the chords in the constraint solver (rigid or implicit) the axial rows drop out and so does the dashpot.
    k_b = ei_max(table) * float(ei_boom.max()) / l0**3
    solved = inextensible or implicit_axial
    k_axial = 0.0 if solved else k_ax
    interior = (4.0 * k_axial + 24.0 * k_b + k_c + 2.0 * k_booms) / m_e
    tip_row = (4.0 * k_axial + 8.0 * k_b + 2.0 * k_c + 4.0 * k_booms) / m_e
    omega_max = math.sqrt(max(interior, tip_row))
    # the hinge dashpots damp the top bending mode at rate beta omega^2 (bounded with the stencil's EI_max)
    damping_rate = (0.0 if solved else 4.0 * c_ax / m_e) + alpha + beta_b * 24.0 * k_b / m_e
    if implicit_axial:  # a long step that meets the hub runs as explicit sub-steps, the axial rows back in
        w_sub = math.sqrt(max(interior, tip_row) + 4.0 * k_ax / m_e)  # the axial rows back on both
        params[L.P_SUB_DT] = scene.run.cfl * stable_step(w_sub, damping_rate + 4.0 * c_ax / m_e)
    if membrane is not None:  # the ties add to the rows of the tied boom particles (the tip has half mass)
        m_omega = membrane.omega_max * math.sqrt(1.0 + flags[L.F_MEMBRANE_HUB] / 16.0
                                                 + flags[L.F_MEMBRANE_BOOMS] / MEMBRANE_BOOM_FRACTION)
        omega_max = max(omega_max, m_omega, math.sqrt(max(interior, tip_row) + 2.0 * membrane.tie_row))
        damping_rate = max(damping_rate, membrane.damping_rate_max)
    return Model(scene, nb, n, l0, stowed, clamp, r_stow, mass, params, flags, table, ei_boom, tip, free0, terms,
                 copies, omega_max, damping_rate, omega1, membrane)
