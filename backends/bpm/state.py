"""The engine's state: structure-of-arrays particles, bonds and contacts, plus the rigid bodies.

Everything the compiled time loop touches is a NumPy array (SI units) held in
one of a few named tuples, so that a whole run is one call into Numba.
Particles are stored in a Morton (Z-curve) order for memory locality; the
permutations back to the specimen's particle and bond order are kept by
:class:`~shapematters.backends.bpm.simulation.Simulation`.  The Morton order is cut
into :func:`block_count` contiguous blocks: the force pass adds the
interactions inside a block straight into the particles' ``load`` and writes
the cross-block ones into per-particle entries (see
:func:`~shapematters.backends.bpm.forces.interaction_forces`).

Bonds are numbered by their *key*: their rank when sorted by (lower, upper)
internal particle index.  Intact bonds live in one segment per block (the bonds
whose two particles are in block t, in key order) and one segment for the
cross-block bonds; each segment holds its intact bonds packed at its start, so
that the bond kernel reads contiguous arrays.  A bond that breaks leaves its
segment (:func:`~shapematters.backends.bpm.breaks.apply_breaks`) and joins the
list of broken bonds, which act as the frictional contacts of their pairs.

Rigid bodies (platens, rod, ball) are scalars in the float array ``body``
(indices below); loop switches and constants are in the float array ``par``
and the int array ``flag``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

Particles = namedtuple("Particles", [
    "pos",          # (n, 3) m
    "vel",          # (n, 3) m/s, at the half step (leapfrog)
    "quat",         # (n, 4) orientation (w, x, y, z), body -> world
    "angvel",       # (n, 3) rad/s, world frame, half step
    "radius",       # (n,) m
    "inv_mass",     # (n,) 1/kg  (density scaling included)
    "inv_inertia",  # (n,) 1/(kg m^2), sphere I = 2/5 m r^2
    "pos_ref",      # (n, 3) positions at the last neighbour-list build
    "kinetic",      # (n,) J, kinetic energy at the last recorded step
    "load",         # (n, 6) N and N m, force and moment of the interactions summed in place
    "block_start",  # (nblk + 1,) int64, particles of block t are block_start[t]:block_start[t+1]
])

Bonds = namedtuple("Bonds", [
    # intact bonds: segment s (block s, or nblk for the cross-block bonds) holds its
    # count[s] intact bonds at seg[s]:seg[s] + count[s], in key order
    "i", "j",       # (m,) int32 particle indices (i is ESyS's particle 1)
    "d0",           # (3, m) m, branch vector x_j - x_i at bond creation (rows x, y, z)
    "length0",      # (m,) m, |d0| (sets the stiffnesses, the strengths and the rest length)
    "key",          # (m,) int32, the bond's key
    "broke",        # (m,) uint8, set by the force pass on the step the bond breaks
    "xslot",        # (mx, 2) int32, entries of cross bond seg[nblk] + q in the CSR of i and j
    "seg",          # (nblk + 2,) int64 segment starts (seg[nblk + 1] = m)
    "count",        # (nblk + 1,) int64 intact bonds per segment
    "nbreak",       # (2 nblk,) int64 breaks flagged this step by task t in its block / cross share
    # broken bonds, sorted by (segment, key): segment s holds brk_ptr[s]:brk_ptr[s + 1]
    "brk_ptr",      # (nblk + 2,) int64
    "brk_i", "brk_j", "brk_key",  # (cap,) int32
    "brk_lane",     # (cap,) int32: intact bonds of its block with a smaller key (see forces)
    "brk_xslot",    # (cap, 2) int32 cross entries (cross-block bonds)
    "brk_step",     # (cap,) int64 step at which it broke
    "brk_at",       # (cap, 3) m, contact point when it broke
    "brk_sigma", "brk_tau",  # (cap,) sigma*, tau* when it broke
    "brk_shear",    # (cap, 3) N, shear force of the pair's frictional contact (on i)
    "brk_touch",    # (cap,) uint8, the pair is in contact (TOUCH_STICK / TOUCH_SLIP)
    # every bond, by key
    "energy",       # (m,) J, elastic energy (recorded steps)
    "partner_ptr", "partner",  # CSR particle -> bonded partners (int32), for the neighbour search
    "xptr",         # (n + 1,) CSR particle -> its cross-bond entries
    "xentry",       # (2 mx, 6) force and moment of each cross entry on its particle (this step)
])

Contacts = namedtuple("Contacts", [
    "i", "j",       # (p,) int32 unbonded candidate pairs i < j from the Verlet list
    "shear",        # (p, 3) N, stored shear force (on i)
    "touching",     # (p,) uint8, TOUCH_STICK / TOUCH_SLIP when the contact acted this step
    "energy",       # (p,) J (recorded steps)
    "block_ptr",    # (nblk + 1,) pairs whose particle i is in block t (pairs are sorted by i)
    "cross",        # (px,) int32 cross-block pairs
    "xptr", "xslot", "xentry",  # as Bonds (entries are zero when not touching)
    "top", "bottom", "ball",  # candidate particles of the top wall, bottom wall, ball
    "wall",         # (k,) the union of the three candidate lists, sorted
    "top_slot", "bottom_slot", "ball_slot",  # row in wall of each candidate
    "wall_force",   # (k, 6) N and N m, force and moment of the walls and the ball (this step)
    "wall_shear",   # (k, 2) N, stored tangential (Coulomb) force of the wall a particle touches
])

Snapshots = namedtuple("Snapshots", [
    "pre_strain",   # (slots, m) float32 bond strains stored at every SNAP_STEP rise of the force
    "pre_meta",     # (slots, 2) force (N) and step of each
    "peak_strain",  # (m,) or (0,) float32, at the running peak
    "post_frac",    # (q,) post-peak force fractions asked for
    "post_strain",  # (q, m) float32
    "post_meta",    # (q, 3) force, step, taken (0/1)
])

#: ``touching`` of a frictional contact: 0 apart, else in contact and sticking or slipping
TOUCH_STICK = 1
TOUCH_SLIP = 2

# ---------------------------------------------------------------------------- body[]
TOP_Z = 0          # top wall (platen) height, m; its normal points down
TOP_V = 1          # top wall velocity along z, m/s
BOT_Z = 2          # bottom wall (platen or rod end) height, m; normal up
BOT_V = 3
BALL_X = 4         # ball centre, m
BALL_Y = 5
BALL_Z = 6
BALL_VX = 7        # ball velocity (half step), m/s
BALL_VY = 8
BALL_VZ = 9
F_TOP = 10         # force on the top body (wall or ball, z, compressive positive), N
F_BOT = 11         # force on the bottom body (compressive positive), N
F_BALL_X = 12      # force on the ball from particles and rod, N
F_BALL_Y = 13
F_BALL_Z = 14
WORK_IN = 15       # work done on the particles by moving walls, J (cumulative)
WORK_ROD = 16      # energy taken by the impedance rod, J (cumulative)
REF_TOP = 17       # body positions at the last neighbour-list build
REF_BOT = 18
REF_BALL_X = 19
REF_BALL_Y = 20
REF_BALL_Z = 21
E_WALLS = 22       # elastic energy in wall and ball springs (recorded steps), J
BALL_TOUCH = 23    # number of particles touching the ball (this step)
N_BODY = 24

# ---------------------------------------------------------------------------- par[]
DT = 0
DAMPING = 1        # local (Cundall) damping coefficient
SKIN = 2           # Verlet skin, m
E_BOND = 3         # bond Young's modulus, Pa
G_BOND = 4         # bond shear modulus, Pa
TENSILE = 5        # C / tan(phi), Pa
COHESION = 6       # C, Pa
KN_CONTACT = 7     # kn / (r1 + r2) of frictional contacts, N/m^2
KS_CONTACT = 8     # ks / (r1 + r2)
MU = 9             # contact friction coefficient
WALL_K = 10        # wall spring k / r (k_i = WALL_K r_i), N/m^2
WALL_HERTZ = 11    # Hertz E* of particle-wall contacts (verification), Pa
BALL_K = 12        # ball spring k / r, N/m^2
BALL_HERTZ = 13    # E* of ball-particle contacts (Hertz law), Pa
BALL_R = 14        # ball radius, m
BALL_INV_M = 15    # 1 / ball mass, 1/kg
ROD_INV_Z = 16     # 1 / rod impedance, m/(N s) (0: rigid)
BALL_ROD_HERTZ = 17  # c of the ball-rod Hertz contact F = c delta^1.5
PLATEN_SPEED = 18  # top platen speed after the ramp, m/s (moves down)
RAMP_TIME = 19     # s
STOP_FRACTION = 20
STOP_DISPLACEMENT = 21  # m: stop when the loading bodies closed by this much
H0 = 22            # m (strain = displacement / h0)
DURATION = 23      # s, maximum simulated time (dynamic) or inf
RUNAWAY = 24       # energy ratio that counts as a blow-up
SNAP_STEP = 25     # relative force increment between "pre" snapshots
SNAP_KEEP = 26     # snapshots below this fraction of the running peak are dropped
WALL_MU = 27       # friction coefficient of particle-wall contacts (platens, rod end)
STOP_MIN_BROKEN = 28  # bonds broken since the running peak for a drop to be failure
MU_STATIC = 29     # static friction coefficient of contacts (MU is the dynamic one)
N_PAR = 30

# ---------------------------------------------------------------------------- flag[]
MODE = 0           # 0 static, 1 dynamic
HAS_TOP = 1
HAS_BOT = 2
HAS_BALL = 3
WALL_LAW = 4       # contact.LINEAR or contact.HERTZ
BALL_LAW = 5
RECORD_EVERY = 6
REST_MODE = 7      # 0 rest length r1 + r2, 1 the initial distance
STOP_RULES = 8     # 1: apply the scene's stop rules, 0: run the requested steps
N_FLAG = 9

STATUS_RUNNING = 0
STATUS_DONE = 1
STATUS_NAN = 2
STATUS_RUNAWAY = 3
STATUS_BUFFER = 4


def block_count(n: int) -> int:
    """Number of particle blocks of the force pass: a power of two from 8 to 64, ~n / 1000.

    A function of n only (never of the thread count), so that the order in which
    forces are summed, hence every bit of the result, is the same on any number
    of threads.
    """
    if n <= 0:
        return 1
    return int(min(64, max(8, 2 ** round(np.log2(max(n, 1) / 1000.0)))))


def block_starts(n: int, nblk: int) -> np.ndarray:
    """First particle of each of nblk equal contiguous blocks of n particles, and n."""
    return (np.arange(nblk + 1, dtype=np.int64) * n) // nblk


def make_particles(pos, radius, inv_mass, inv_inertia) -> Particles:
    """Particles at rest with identity orientations, cut into :func:`block_count` blocks."""
    n = len(radius)
    quat = np.zeros((n, 4))
    quat[:, 0] = 1.0
    return Particles(pos=pos, vel=np.zeros((n, 3)), quat=quat, angvel=np.zeros((n, 3)),
                     radius=radius, inv_mass=inv_mass, inv_inertia=inv_inertia,
                     pos_ref=pos.copy(), kinetic=np.zeros(n), load=np.zeros((n, 6)),
                     block_start=block_starts(n, block_count(n)))


def make_bonds(P: Particles, first: np.ndarray, second: np.ndarray) -> Bonds:
    """Intact bonds (first[k], second[k]) in key order (sorted by lower, upper index).

    ``first`` is ESyS's particle 1 of each bond.  The branch vectors and lengths
    are taken from the current positions.
    """
    from shapematters.backends.bpm.neighbours import csr

    n = len(P.radius)
    m = len(first)
    nblk = len(P.block_start) - 1
    lower = np.minimum(first, second)
    upper = np.maximum(first, second)
    if m and np.any((np.diff(lower) < 0) | ((np.diff(lower) == 0) & (np.diff(upper) < 0))):
        raise ValueError("make_bonds: bonds must be sorted by (lower, upper) particle")
    block_lo = np.searchsorted(P.block_start, lower, side="right") - 1
    block_hi = np.searchsorted(P.block_start, upper, side="right") - 1
    segment = np.where(block_lo == block_hi, block_lo, nblk)
    keys = np.argsort(segment, kind="stable")  # storage slot -> key; key order within segments
    counts = np.bincount(segment, minlength=nblk + 1).astype(np.int64)
    seg = np.zeros(nblk + 2, dtype=np.int64)
    seg[1:] = np.cumsum(counts)
    bi = first[keys]
    bj = second[keys]
    d0 = np.ascontiguousarray((P.pos[bj] - P.pos[bi]).T)
    length = np.linalg.norm(P.pos[second] - P.pos[first], axis=1)[keys]
    cross = keys[seg[nblk]:]  # cross bonds in key order
    xptr, _, xslot = csr(n, first[cross], second[cross])
    partner_ptr, edge, _ = csr(n, first, second)
    owner = np.repeat(np.arange(n), np.diff(partner_ptr))
    partner = np.where(first[edge] == owner, second[edge], first[edge])
    cap = max(16, m // 64)
    return Bonds(
        i=bi.astype(np.int32), j=bj.astype(np.int32), d0=d0, length0=length,
        key=keys.astype(np.int32), broke=np.zeros(m, np.uint8), xslot=xslot.astype(np.int32),
        seg=seg, count=counts.copy(), nbreak=np.zeros(2 * nblk, np.int64),
        brk_ptr=np.zeros(nblk + 2, np.int64), brk_i=np.zeros(cap, np.int32),
        brk_j=np.zeros(cap, np.int32), brk_key=np.zeros(cap, np.int32),
        brk_lane=np.zeros(cap, np.int32), brk_xslot=np.zeros((cap, 2), np.int32),
        brk_step=np.zeros(cap, np.int64), brk_at=np.zeros((cap, 3)), brk_sigma=np.zeros(cap),
        brk_tau=np.zeros(cap), brk_shear=np.zeros((cap, 3)), brk_touch=np.zeros(cap, np.uint8),
        energy=np.zeros(m), partner_ptr=partner_ptr, partner=partner.astype(np.int32),
        xptr=xptr, xentry=np.zeros((2 * len(cross), 6)))


def empty_contacts(n: int, nblk: int) -> Contacts:
    """A contact set with no pairs for n particles in nblk blocks."""
    zi = np.zeros(0, dtype=np.int32)
    zl = np.zeros(0, dtype=np.int64)
    return Contacts(i=zi, j=zi.copy(), shear=np.zeros((0, 3)), touching=np.zeros(0, np.uint8),
                    energy=np.zeros(0), block_ptr=np.zeros(nblk + 1, dtype=np.int64),
                    cross=zi.copy(), xptr=np.zeros(n + 1, dtype=np.int64),
                    xslot=np.zeros((0, 2), dtype=np.int32), xentry=np.zeros((0, 6)),
                    top=zl, bottom=zl.copy(), ball=zl.copy(), wall=zl.copy(),
                    top_slot=zl.copy(), bottom_slot=zl.copy(), ball_slot=zl.copy(),
                    wall_force=np.zeros((0, 6)), wall_shear=np.zeros((0, 2)))


def n_broken(B: Bonds) -> int:
    """Number of broken bonds."""
    return int(B.brk_ptr[-1])


def nbytes(*tuples) -> int:
    """Bytes held by the arrays of the given state tuples."""
    return int(sum(a.nbytes for t in tuples for a in t if isinstance(a, np.ndarray)))
