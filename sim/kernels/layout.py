"""Index constants of the flat parameter, flag and diagnostic arrays passed to the numba kernels.

Kernels take one float64 parameter vector and one int64 flag vector instead of many scalars, so one
compiled signature serves every scene. Globals are compile-time constants in numba.
"""

# float parameters
P_EA = 0  # axial stiffness E*A, N
P_L0 = 1  # natural element length, m
P_C_AXIAL = 2  # axial dashpot coefficient, N s / m
P_ALPHA_LAT = 3  # lateral damping rate (mass proportional, relative to the hub frame), 1/s
P_K_CONTACT = 4  # radial penalty stiffness of hub contact, N/m
P_EI_REF = 5  # reference element length on which the EI law is evaluated, m
P_TAU_FRICTION = 6  # Coulomb bearing torque mu*W*r_eff, N m
P_I_HUB = 7  # inertia of the bare hub, kg m^2
P_GX = 8  # in-plane gravity, m/s^2
P_GY = 9
P_STRAIN_LIMIT = 10  # guard: largest |axial strain| before the run is declared diverged
P_ENERGY_LIMIT = 11  # guard: largest ratio of mechanical energy to its budget
P_CONTACT_DELTA = 12  # penetration over which the contact force ramps up quadratically, m
P_GZ = 13  # gravity along the hub axis, m/s^2 (acts on membrane particles; booms stay in their plane)
P_K_BOOMS = 14  # boom-boom contact penalty stiffness, N/m
P_C_BOOMS = 15  # boom-boom contact dashpot at full engagement, N s / m
P_BOOM_GAP = 16  # boom-boom contact distance between chord centrelines (the boom thickness), m
P_SKIN = 17  # margin of the boom-boom candidate pairs, m
P_K_MEMBRANE_HUB = 18  # membrane-hub contact penalty stiffness, N/m
P_ZETA_CONTACT = 19  # damping ratio of a membrane node's hub contact
P_HUB_RADIUS = 20  # m
P_K_MEMBRANE_BOOMS = 21  # membrane-boom contact penalty stiffness per node mass, N/m/kg = 1/s^2
P_MB_RADIUS = 22  # in-plane half thickness of a boom ribbon seen by a membrane node, m
P_MB_HALF_WIDTH = 23  # half width of a boom ribbon along the hub axis, m
P_C_BENDING = 24  # hinge dashpot beta EI0 (beta: stiffness-proportional damping time, zeta = beta omega / 2), N m^2 s
P_SUB_DT = 25  # explicit sub-step with the axial springs (run.cfl of their bound), s: implicit chords meeting the hub
N_PARAMS = 26

# integer flags (0/1): a term whose flag is 0 is never evaluated
F_HUB_FREE = 0
F_FRICTION = 1
F_CONTACT = 2
F_AXIAL_DAMPING = 3
F_LATERAL_DAMPING = 4
F_GRAVITY = 5
F_TIP_FORCE = 6
F_CONSTRAINED = 7  # chords by the constraint solver (kernels/constraints.py), not by the force loop
F_MEMBRANE = 8  # membrane springs, dampers and ties
F_BOOM_CONTACT = 9  # boom against boom (kernels/contact.py)
F_MEMBRANE_HUB = 10  # membrane nodes against the hub cylinder
F_MEMBRANE_BOOMS = 11  # membrane nodes against the boom ribbons
F_BENDING_DAMPING = 12  # hinge dashpots (material damping of bending)
F_CONTACT_CONSTRAINT = 13  # rigid hub contact (constrained steppers): particles held outside r_stow
F_AXIAL_IMPLICIT = 14  # with F_CONSTRAINED: the chords are springs and dashpots solved implicitly, not rigid
N_FLAGS = 15

# energy/diagnostic columns recorded at every sample
E_KINETIC = 0  # kinetic energy of free particles and of the hub with its riding particles, J
E_AXIAL = 1  # axial strain energy, J
E_BENDING = 2  # bending energy including root half-hinges and the constant stowed part, J
E_CONTACT = 3  # penalty energy of hub contact, J
E_DISSIPATED = 4  # cumulative work of dampers and friction, J
E_EXTERNAL = 5  # cumulative work of gravity and tip forces, J
E_ANGULAR_MOMENTUM = 6  # total angular momentum about the hub axis, kg m^2/s
E_MAX_STRAIN = 7  # largest |axial strain| over the free part
E_MEMBRANE = 8  # strain energy of membrane springs and ties, J
N_ENERGY = 9
ENERGY_NAMES = ("kinetic_J", "axial_J", "bending_J", "contact_J", "dissipated_J", "external_work_J",
                "angular_momentum_kg_m2_s", "max_axial_strain", "membrane_J")  # in E_* column order

MECHANICAL = (E_KINETIC, E_AXIAL, E_BENDING, E_CONTACT, E_MEMBRANE)


def mechanical(e):
    """Kinetic + stored energy of diagnostics rows e (..., N_ENERGY), J: the MECHANICAL columns, as
    kernels/ledger.mechanical_sum adds them inside the kernels."""
    return sum(e[..., j] for j in MECHANICAL)


def balance(e, jumps=0.0):
    """Energy ledger E + W_dissipated - W_external - release jumps (constant for an exact integration), J."""
    return mechanical(e) + e[..., E_DISSIPATED] - e[..., E_EXTERNAL] - jumps


# hub state vector (Simulator.hub), read and written in place by the stepping kernel
H_ANGLE = 0  # rad
H_RATE = 1  # rad/s
H_INERTIA = 2  # hub plus riding particles and nodes, kg m^2
H_DISSIPATED = 3  # cumulative work of dampers and friction, J
H_EXTERNAL = 4  # cumulative work of external loads, J
H_ACCEL = 5  # over the last step, rad/s^2
H_TORQUE = 6  # torque on the hub, carried to the next call (Verlet's second kick needs it), N m
N_HUB = 7

# diagnostics of the boom force kernel, and where the stepping kernel reports a failure
D_MAX_STRAIN = 0  # largest |axial strain| of the last force evaluation
D_BAD_BOOM = 1  # boom of a strain beyond the limit (-1: none)
D_BAD_PARTICLE = 2  # its particle (-1: none)
D_POWER = 3  # power of the boom dampers, W
D_FAIL_BOOM = 4  # boom of a failure the stepping kernel stopped at (-1: the membrane)
D_FAIL_ITEM = 5  # particle, or membrane node / spring
D_SUB_STEPPED = 6  # steps taken again as explicit sub-steps (implicit chords meeting the hub), a running count
N_DIAG = 8

# diagnostics of the membrane force kernel
MD_WORST = 0  # largest tensile strain
MD_BAD = 1  # spring beyond the strain limit (-1: none)
MD_POWER = 2  # damper power, W
MD_EXTERNAL_POWER = 3  # gravity power, W
N_MDIAG = 4

# slots of the membrane tuple the kernels take (model.membrane.MembraneModel.kernel_tuple)
M_X, M_V, M_F, M_STOWED, M_MASS, M_FREE, M_EDGES, M_K, M_REST, M_LCR, M_C, M_TIES, M_TIE_K, M_TIE_REST = range(14)

# contact state tuple (kernels/contact.py): candidate pairs (boom a, particle i, boom b, segment j), counters,
# positions at the last rebuild, boom contacts per particle index (summed over steps); membrane-boom candidate pairs
# (node, boom, chord), node and boom positions at their last rebuild, armed flag per node
C_PAIRS, C_META, C_REF, C_WHERE, C_MPAIRS, C_MREF, C_MBREF, C_ARMED = range(8)
# C_META (float64) slots: boom pairs listed, list rebuilds, largest boom-boom penetration m, boom contacts summed
# over steps, boom contact damper power W; largest membrane-hub penetration m, membrane-hub contacts over steps
# membrane-boom: pairs listed, rebuilds, largest penetration m, contacts summed over steps, damper power W
CM_N, CM_REBUILDS, CM_MAX_PEN, CM_CONTACTS, CM_POWER, CM_MEM_PEN, CM_MEM_CONTACTS = range(7)
CM_MB_N, CM_MB_REBUILDS, CM_MB_PEN, CM_MB_CONTACTS, CM_MB_POWER = range(7, 12)
N_CMETA = 12

# guard status codes
OK = 0
DIVERGED_STRAIN = 1
DIVERGED_NONFINITE = 2
DIVERGED_ENERGY = 3
DIVERGED_CONSTRAINT = 4
DIVERGED_MEMBRANE = 5

TERM_NAMES = {DIVERGED_STRAIN: "boom_axial", DIVERGED_NONFINITE: "state", DIVERGED_ENERGY: "energy",
              DIVERGED_CONSTRAINT: "boom_axial_constraint", DIVERGED_MEMBRANE: "membrane_springs"}
CONSTRAINT_TOL = 1e-9  # |chord^2 - l0^2| / l0^2 after projection: length error < 1e-9 l0
CONSTRAINT_MAX_ITER = 30
