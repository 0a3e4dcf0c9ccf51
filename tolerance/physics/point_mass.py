"""The point-mass equations and their step as compiled code, for the kernels that fly a block
of trajectories: the stored one (tolerance.physics.trajectory) and the fused ones of the
analytical program and the linear model (tolerance.physics.roll, linear_fused). Each makes its
samples with `start`, `sample` and `step` on the rows below, so a trajectory's samples are the
same to the bit whichever kernel flies it.

The scheme: classical RK4 with a step of two samples (the roll step), the sample between two
steps from the cubic Hermite interpolant of the state and its rates at both ends (the dense
output of a smooth solution: error O(step^4), against RK4's O(step^4) globally), so that a
step costs three evaluations of the rates and two samples' conditions where two steps of one
sample cost six and two. Chosen by the convergence study of docs/batched-kernels.md ("The
point-mass step"). A step whose end falls at or below the end altitude is not made: the
trajectory ends at its last step's end, both of that step's samples valid (`ALIVE`), and its
later samples repeat it (a step from a finished state, and the Hermite sample of two equal
ends, give that state to the bit).

Rows of a block's state (a flat argument, `flat_index` with the kernel's block size; a kernel
puts rows of its own after N_ROWS): the samples at the middle (MID) and end (END) of the last
step, N_SAMPLED rows each (h, V, gamma, rho, q, Mach, the coefficients: SAMPLED_AT + S_*), END
also the state; the rates at END and the state and rates at the step's start (OLD_*); C_A's Mach
interval kept from the last sample looked up (its nodes, each coefficient's value at the left
node and slope, COEFFICIENTS order); ALIVE (1.0 / 0.0), AGAIN (1.0: redo one at a time); then the
rows a step's stages pass through (STAGE_H .. OLD_ALIVE: `step`).

The kernels pass the block size, the sample's rows and its flag as np.int64 and np.bool_, not
as constants: numba types a constant argument as its literal value and compiles a helper once
for each, where these are compiled once for every kernel, block size and sample; LLVM, which
inlines them, sees the constants (so the rows are constant distances apart, and the branch on
the flag folds).
"""

from __future__ import annotations

import numpy as np

from tolerance.physics import elementary
from tolerance.physics.aero import TABLES, mach_interval
from tolerance.physics.block_kernels import inlined, ir_inlined

COEFFICIENTS = TABLES  # the coefficient histories, in the order of the kernels' tables
N_COEFFICIENTS = len(COEFFICIENTS)
# PointMasses.constants: Mach cells per unit Mach, the air table's first point in table steps
# from 0 ft (a whole number), its points per ft, earth radius ft (0: flat), surface gravity
# ft/s^2, the sample step s (half the RK4 step), end altitude ft, the highest speed a step may
# reach, ft/s (beyond it the step is unstable: trajectory.SPEED_MARGIN).
C_PER_CELL, C_AIR_FIRST, C_AIR_PER_FT, C_RADIUS, C_GRAVITY, C_SAMPLE_STEP, C_END, C_MAX_SPEED = range(8)
N_CONSTANTS = C_MAX_SPEED + 1
# Rows of a sample, from its first row: the state, then its conditions (trajectory.FlightConditions).
S_H, S_V, S_GAMMA, S_RHO, S_Q, S_MACH = range(6)
S_COEFFICIENTS = S_MACH + 1
N_SAMPLED = S_COEFFICIENTS + N_COEFFICIENTS
MID, END = 0, N_SAMPLED  # first rows of the two samples
H_DOT, V_DOT, GAMMA_DOT = range(2 * N_SAMPLED, 2 * N_SAMPLED + 3)
OLD_H, OLD_V, OLD_GAMMA, OLD_H_DOT, OLD_V_DOT, OLD_GAMMA_DOT, MACH_LO, MACH_HI = range(GAMMA_DOT + 1, GAMMA_DOT + 9)
VALUES, SLOPES = MACH_HI + 1, MACH_HI + 1 + N_COEFFICIENTS
ALIVE, AGAIN = SLOPES + N_COEFFICIENTS, SLOPES + N_COEFFICIENTS + 1
# A step's stages, made over the block one stage at a time (`step`): the stage's state, its cell
# of the air table and the fraction of it (`air_position`), the table's four values there (loaded
# in a loop of their own, `_load_air`), the rates of stages 2 and 3, and whether every stage so far
# stayed in the kept Mach interval (1.0 / 0.0), and ALIVE at the step's start.
STAGE_H, STAGE_V, STAGE_GAMMA, CELL, FRACTION = range(AGAIN + 1, AGAIN + 6)
AIR = FRACTION + 1  # AIR + column of the air table (rho, the slope of ln rho, the speed of sound, its slope)
N_AIR = 4
K2_H, K2_V, K2_GAMMA, K3_H, K3_V, K3_GAMMA, INSIDE, OLD_ALIVE = range(AIR + N_AIR, AIR + N_AIR + 8)
N_ROWS = OLD_ALIVE + 1


@ir_inlined
def flat_index(o, row, j, block):
    """Index in a flat work array of member j's `row`, for the block at offset o, rows of
    `block` members. Unsigned: numba wraps a negative signed index, and that test on every
    access keeps a loop that stores through it from vectorising; and the rows' distances are
    constants, so the compiler needs no test of their overlap."""
    return np.uint64(o + row * block + j)


def indexer(block: int):
    """flat_index bound to a kernel's row length `block` (a constant where it is compiled):
    each kernel module's `_ix(o, row, j)`."""

    def ix(o, row, j):
        return flat_index(o, row, j, block)

    return ir_inlined(ix)


@inlined
def redo(work, o, m, row, block, members):
    """How many of the block's m members (rows of `block`) have work row `row` > 0, their
    indices into members[:count]: the few steps a kernel makes again, one at a time."""
    count = 0
    for j in range(m):
        if work[flat_index(o, row, j, block)] > 0.0:
            members[count] = j
            count += 1
    return count


@inlined
def air_position(h, air, constants):
    """(cell, f) of altitude h in the air table: its interval of 10-ft points as a float (the end
    intervals extended; 0 for a NaN altitude) and the fraction f of it. A float, not an integer:
    AVX2 has no vector conversion of doubles to 64-bit integers, and a loop that makes one runs
    one lane at a time."""
    x = h * constants[C_AIR_PER_FT]  # in table steps from 0 ft: the same for a vehicle whatever its batch's table spans
    cell = np.floor(x) - constants[C_AIR_FIRST]
    cell = cell if cell > 0.0 else 0.0
    top = air.shape[0] - 2.0
    cell = cell if cell < top else top
    return cell, x - (cell + constants[C_AIR_FIRST])


@inlined
def air_of(h, f, row, j, density):
    """(rho, speed of sound) of trajectory j at altitude h, `row` the air table's row at its cell
    (rho, the slope of ln rho, the speed of sound, its slope) and f the fraction of the cell: the
    speed of sound linear between the 10-ft points, and ln(rho) too, or from the trajectory's
    exponential atmosphere (`density`)."""
    rho_at, log_rho_slope, sound_at, sound_slope = row
    if density is None:
        rho = rho_at * elementary.exp_small(f * log_rho_slope)
    else:  # exponential atmospheres, one per trajectory
        rho = elementary.exp(density[j, 0] - h * density[j, 1])
    return rho, sound_at + f * sound_slope


@inlined
def air_at(h, j, density, air, constants):
    """(rho, speed of sound) of trajectory j at altitude h (air_position, air_of): for the code
    that runs one vehicle at a time."""
    cell, f = air_position(h, air, constants)
    i = np.uint64(int(cell))
    return air_of(h, f, (air[i, 0], air[i, 1], air[i, 2], air[i, 3]), j, density)


@ir_inlined
def coefficient(tables, j, c, i, dx):
    """Coefficient c of trajectory j at interval i, dx past its left node."""
    return tables[j, c, i, 0] + tables[j, c, i, 1] * dx


@inlined
def rates_at(h, v, gamma, qbar, ca, drag, constants):
    """(dh/dt, dV/dt, dgamma/dt) of a ballistic point mass with dynamic pressure qbar and
    axial force coefficient ca (radius 0: the flat earth)."""
    radius, g0 = constants[C_RADIUS], constants[C_GRAVITY]
    per_r = 0.0 if radius == 0.0 else 1.0 / (radius + h)  # 1 / r of the flight-path equation
    g = g0 if radius == 0.0 else g0 * (radius * per_r) ** 2
    sin_g, cos_g = elementary.sincos(gamma)
    return v * sin_g, -qbar * drag * ca - g * sin_g, (v * per_r - g / v) * cos_g


@inlined
def conditions(h, v, j, density, tables, nodes, cells, air, constants):
    """(rho, q, Mach, C_A, C_N_alpha, C_m_alpha, C_mq, C_lp, C_l0, i) of trajectory j at (h, V), i
    the Mach interval."""
    rho, sound = air_at(h, j, density, air, constants)
    mach = v / sound
    i, dx = mach_interval(mach, nodes, cells, constants[C_PER_CELL])
    return (rho, 0.5 * rho * v * v, mach, coefficient(tables, j, 0, i, dx), coefficient(tables, j, 1, i, dx),
            coefficient(tables, j, 2, i, dx), coefficient(tables, j, 3, i, dx), coefficient(tables, j, 4, i, dx),
            coefficient(tables, j, 5, i, dx), i)  # fmt: skip


@inlined
def rates(h, v, gamma, drag, j, density, tables, nodes, cells, air, constants):
    """(dh/dt, dV/dt, dgamma/dt) of trajectory j at (h, V, gamma), C_A looked up by Mach."""
    rho, sound = air_at(h, j, density, air, constants)
    i, dx = mach_interval(v / sound, nodes, cells, constants[C_PER_CELL])
    return rates_at(h, v, gamma, 0.5 * rho * v * v, coefficient(tables, j, 0, i, dx), drag, constants)


@inlined
def _rates_in(h, v, gamma, rho, sound, drag, constants, nodes, interval):
    """`rates` with the air (rho, speed of sound) known and C_A from the interval (left node,
    right node, C_A at the left one, its slope), and whether Mach is inside it (the same C_A as
    `rates` then, to the bit)."""
    lo, hi, ca, slope = interval
    x = min(max(v / sound, nodes[0]), nodes[nodes.size - 1])
    a, b, c = rates_at(h, v, gamma, 0.5 * rho * v * v, ca + slope * (x - lo), drag, constants)
    return a, b, c, (x >= lo) & (x < hi)


@inlined
def _finish(h, v, gamma, alive, a1, b1, c1, a2, b2, c2, a3, b3, c3, a4, b4, c4, constants):
    """RK4's new state from (h, V, gamma) and the rates of its four stages, and whether it is
    still above the end altitude, 1.0 or 0.0 (a float, not a bool, for the kernels' stores). A
    finished trajectory (alive 0.0) keeps its state."""
    step, end = 2.0 * constants[C_SAMPLE_STEP], constants[C_END]
    new_h, new_v = h + step / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4), v + step / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    # a step faster than the energy allows (or not finite) is unstable (a vehicle of almost no
    # mass): its NaN carries on to the outcome rather than ending the trajectory where it began
    unstable = not (abs(new_v) <= constants[C_MAX_SPEED])
    if (alive > 0.0) & (unstable | (new_h > end)):
        return (np.nan if unstable else new_h), new_v, gamma + step / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4), 1.0
    return h, v, gamma, 0.0


@inlined
def advance(h, v, gamma, alive, a1, b1, c1, drag, j, density, tables, nodes, cells, air, constants):
    """One RK4 step (two samples) of trajectory j from (h, V, gamma), whose rates (a1, b1, c1)
    the caller has, C_A looked up by Mach at every stage (_finish's result): the step `step`
    makes again, one vehicle at a time, where its stages left the kept Mach interval."""
    step = 2.0 * constants[C_SAMPLE_STEP]
    shared = (drag, j, density, tables, nodes, cells, air, constants)
    a2, b2, c2 = rates(h + 0.5 * step * a1, v + 0.5 * step * b1, gamma + 0.5 * step * c1, *shared)
    a3, b3, c3 = rates(h + 0.5 * step * a2, v + 0.5 * step * b2, gamma + 0.5 * step * c2, *shared)
    a4, b4, c4 = rates(h + step * a3, v + step * b3, gamma + step * c3, *shared)
    return _finish(h, v, gamma, alive, a1, b1, c1, a2, b2, c2, a3, b3, c3, a4, b4, c4, constants)


@inlined
def hermite_middle(y0, f0, y1, f1, step):
    """The cubic Hermite interpolant of (y0, y0') and (y1, y1') at the middle of the step."""
    return 0.5 * (y0 + y1) + 0.125 * step * (f0 - f1)


_at = flat_index  # short, in the block functions below


@inlined
def start(tw, o, lo, m, block, h0, v0, gamma0):
    """The block's trajectories lo .. lo + m at their entry states (END), alive, no Mach interval
    kept yet (the first sample looks it up)."""
    for j in range(m):
        tw[_at(o, END + S_H, j, block)], tw[_at(o, END + S_V, j, block)] = h0[lo + j], v0[lo + j]
        tw[_at(o, END + S_GAMMA, j, block)], tw[_at(o, ALIVE, j, block)] = gamma0[lo + j], 1.0
        tw[_at(o, MACH_LO, j, block)], tw[_at(o, MACH_HI, j, block)] = np.inf, np.inf


@inlined
def _keep_interval(tw, o, j, block, i, vehicle, tables, nodes):
    """Mach interval i of the block's member j (vehicle `vehicle` of the tables) into its rows."""
    tw[_at(o, MACH_LO, j, block)] = nodes[i]
    tw[_at(o, MACH_HI, j, block)] = nodes[i + 1] if i < nodes.size - 2 else np.inf
    for c in range(N_COEFFICIENTS):
        tw[_at(o, VALUES + c, j, block)], tw[_at(o, SLOPES + c, j, block)] = tables[vehicle, c, i, 0], tables[vehicle, c, i, 1]


@inlined
def sample(tw, o, lo, m, block, at, with_rates, again, drag, density, tables, nodes, cells, air, constants):
    """The conditions of the block's sample `at` (MID or END, a literal: constant rows) at its
    state, and with_rates (END) the rates there; the coefficients from the kept Mach interval
    while Mach stays in it (the same value to the bit: the interval lookup is exact), the few
    that leave it looked up one at a time, their interval kept where with_rates."""
    n0, n_last = nodes[0], nodes[nodes.size - 1]
    _load_air(tw, o, m, block, at + S_H, air, constants)
    for j in range(m):
        h, v = tw[_at(o, at + S_H, j, block)], tw[_at(o, at + S_V, j, block)]
        rho, sound = air_of(h, tw[_at(o, FRACTION, j, block)], _air_row(tw, o, j, block), lo + j, density)
        mach = v / sound
        x = min(max(mach, n0), n_last)  # as aero.mach_interval has it
        dx = x - tw[_at(o, MACH_LO, j, block)]
        tw[_at(o, at + S_RHO, j, block)], tw[_at(o, at + S_Q, j, block)] = rho, 0.5 * rho * v * v
        tw[_at(o, at + S_MACH, j, block)] = mach
        for c in range(N_COEFFICIENTS):
            tw[_at(o, at + S_COEFFICIENTS + c, j, block)] = tw[_at(o, VALUES + c, j, block)] + tw[_at(o, SLOPES + c, j, block)] * dx
        tw[_at(o, AGAIN, j, block)] = 0.0 if (dx >= 0.0) & (x < tw[_at(o, MACH_HI, j, block)]) else 1.0
    for t in range(redo(tw, o, m, AGAIN, block, again)):
        j = again[t]
        rho, q, mach, ca, cna, cma, cmq, clp, cl0, i = conditions(tw[_at(o, at + S_H, j, block)], tw[_at(o, at + S_V, j, block)],
                                                                  lo + j, density, tables, nodes, cells, air, constants)  # fmt: skip
        tw[_at(o, at + S_RHO, j, block)], tw[_at(o, at + S_Q, j, block)], tw[_at(o, at + S_MACH, j, block)] = rho, q, mach
        for c, value in enumerate((ca, cna, cma, cmq, clp, cl0)):
            tw[_at(o, at + S_COEFFICIENTS + c, j, block)] = value
        if with_rates:
            _keep_interval(tw, o, j, block, i, lo + j, tables, nodes)
    if with_rates:
        for j in range(m):  # apart: loops of fewer rows vectorise
            a, b, c = rates_at(tw[_at(o, at + S_H, j, block)], tw[_at(o, at + S_V, j, block)], tw[_at(o, at + S_GAMMA, j, block)],
                               tw[_at(o, at + S_Q, j, block)], tw[_at(o, at + S_COEFFICIENTS, j, block)], drag[lo + j],
                               constants)  # fmt: skip
            tw[_at(o, H_DOT, j, block)], tw[_at(o, V_DOT, j, block)], tw[_at(o, GAMMA_DOT, j, block)] = a, b, c


@inlined
def _load_air(tw, o, m, block, row, air, constants):
    """The air table's row at the altitude `row` of each of the block's m members into AIR + its
    columns, their cells and fractions into CELL and FRACTION: the positions in one loop, which
    vectorises, and the loads in a loop of their own (gathers, which on AVX2 go one lane at a
    time, and which in a loop with the rest kept it from vectorising)."""
    for j in range(m):
        tw[_at(o, CELL, j, block)], tw[_at(o, FRACTION, j, block)] = air_position(tw[_at(o, row, j, block)], air, constants)
    for j in range(m):
        i = np.uint64(int(tw[_at(o, CELL, j, block)]))  # int: one instruction (a cell is >= 0)
        for c in range(N_AIR):
            tw[_at(o, AIR + c, j, block)] = air[i, c]


@inlined
def _air_row(tw, o, j, block):
    """Member j's row of the air table, as _load_air left it."""
    return tw[_at(o, AIR, j, block)], tw[_at(o, AIR + 1, j, block)], tw[_at(o, AIR + 2, j, block)], tw[_at(o, AIR + 3, j, block)]


@inlined
def _set_stage(tw, o, j, block, h, v, gamma):
    """Member j's state at the next stage of its step."""
    tw[_at(o, STAGE_H, j, block)], tw[_at(o, STAGE_V, j, block)], tw[_at(o, STAGE_GAMMA, j, block)] = h, v, gamma


@inlined
def _old(tw, o, j, block):
    """Member j's state and rates at its step's start (h, V, gamma, their rates)."""
    return (tw[_at(o, OLD_H, j, block)], tw[_at(o, OLD_V, j, block)], tw[_at(o, OLD_GAMMA, j, block)],
            tw[_at(o, OLD_H_DOT, j, block)], tw[_at(o, OLD_V_DOT, j, block)], tw[_at(o, OLD_GAMMA_DOT, j, block)])  # fmt: skip


@inlined
def _stage_rates(tw, o, lo, j, block, drag, density, nodes, constants):
    """The rates at member j's stage state (_set_stage, its air from _load_air), C_A from its kept
    Mach interval, and whether Mach stayed inside it (_rates_in)."""
    h, v, gamma = tw[_at(o, STAGE_H, j, block)], tw[_at(o, STAGE_V, j, block)], tw[_at(o, STAGE_GAMMA, j, block)]
    rho, sound = air_of(h, tw[_at(o, FRACTION, j, block)], _air_row(tw, o, j, block), lo + j, density)
    interval = (tw[_at(o, MACH_LO, j, block)], tw[_at(o, MACH_HI, j, block)], tw[_at(o, VALUES, j, block)],
                tw[_at(o, SLOPES, j, block)])  # fmt: skip
    return _rates_in(h, v, gamma, rho, sound, drag[lo + j], constants, nodes, interval)


@inlined
def step(tw, o, lo, m, block, again, drag, density, tables, nodes, cells, air, constants):
    """One RK4 step of the block's trajectories from END: the new END (state, conditions,
    rates) and the MID sample between (Hermite), ALIVE 0.0 for those that ended. The stages
    go over the block one at a time, each with the air at its states loaded first (_load_air),
    C_A from the kept Mach interval; a step whose stages leave it is made again, one vehicle
    at a time, with C_A looked up (advance)."""
    dt = 2.0 * constants[C_SAMPLE_STEP]
    for j in range(m):  # the step's start kept, and stage 2's state
        h, v, gamma = tw[_at(o, END + S_H, j, block)], tw[_at(o, END + S_V, j, block)], tw[_at(o, END + S_GAMMA, j, block)]
        a1, b1, c1 = tw[_at(o, H_DOT, j, block)], tw[_at(o, V_DOT, j, block)], tw[_at(o, GAMMA_DOT, j, block)]
        tw[_at(o, OLD_H, j, block)], tw[_at(o, OLD_V, j, block)], tw[_at(o, OLD_GAMMA, j, block)] = h, v, gamma
        tw[_at(o, OLD_H_DOT, j, block)], tw[_at(o, OLD_V_DOT, j, block)], tw[_at(o, OLD_GAMMA_DOT, j, block)] = a1, b1, c1
        tw[_at(o, OLD_ALIVE, j, block)] = tw[_at(o, ALIVE, j, block)]
        _set_stage(tw, o, j, block, h + 0.5 * dt * a1, v + 0.5 * dt * b1, gamma + 0.5 * dt * c1)
    _load_air(tw, o, m, block, STAGE_H, air, constants)
    for j in range(m):  # stage 2, and stage 3's state
        a2, b2, c2, inside = _stage_rates(tw, o, lo, j, block, drag, density, nodes, constants)
        tw[_at(o, K2_H, j, block)], tw[_at(o, K2_V, j, block)], tw[_at(o, K2_GAMMA, j, block)] = a2, b2, c2
        tw[_at(o, INSIDE, j, block)] = 1.0 if inside else 0.0
        h, v, gamma, _, _, _ = _old(tw, o, j, block)
        _set_stage(tw, o, j, block, h + 0.5 * dt * a2, v + 0.5 * dt * b2, gamma + 0.5 * dt * c2)
    _load_air(tw, o, m, block, STAGE_H, air, constants)
    for j in range(m):  # stage 3, and stage 4's state
        a3, b3, c3, inside = _stage_rates(tw, o, lo, j, block, drag, density, nodes, constants)
        tw[_at(o, K3_H, j, block)], tw[_at(o, K3_V, j, block)], tw[_at(o, K3_GAMMA, j, block)] = a3, b3, c3
        if not inside:
            tw[_at(o, INSIDE, j, block)] = 0.0
        h, v, gamma, _, _, _ = _old(tw, o, j, block)
        _set_stage(tw, o, j, block, h + dt * a3, v + dt * b3, gamma + dt * c3)
    _load_air(tw, o, m, block, STAGE_H, air, constants)
    for j in range(m):  # stage 4, and the step's end where every stage stayed in the Mach interval
        a4, b4, c4, inside = _stage_rates(tw, o, lo, j, block, drag, density, nodes, constants)
        inside &= tw[_at(o, INSIDE, j, block)] > 0.0
        h, v, gamma, a1, b1, c1 = _old(tw, o, j, block)
        new_h, new_v, new_gamma, alive = _finish(
            h, v, gamma, tw[_at(o, OLD_ALIVE, j, block)], a1, b1, c1,
            tw[_at(o, K2_H, j, block)], tw[_at(o, K2_V, j, block)], tw[_at(o, K2_GAMMA, j, block)],
            tw[_at(o, K3_H, j, block)], tw[_at(o, K3_V, j, block)], tw[_at(o, K3_GAMMA, j, block)], a4, b4, c4, constants,
        )  # fmt: skip
        # stored whether or not inside: a step made again (AGAIN, from the start's state and
        # ALIVE) stores its own over it, and a store under a condition is a masked one, slower
        tw[_at(o, END + S_H, j, block)], tw[_at(o, END + S_V, j, block)] = new_h, new_v
        tw[_at(o, END + S_GAMMA, j, block)], tw[_at(o, ALIVE, j, block)] = new_gamma, alive
        tw[_at(o, AGAIN, j, block)] = 0.0 if inside else 1.0
    for t in range(redo(tw, o, m, AGAIN, block, again)):  # steps whose stages left the Mach interval
        j = again[t]
        h, v, gamma, a1, b1, c1 = _old(tw, o, j, block)
        new_h, new_v, new_gamma, alive = advance(h, v, gamma, tw[_at(o, OLD_ALIVE, j, block)], a1, b1, c1, drag[lo + j], lo + j,
                                                 density, tables, nodes, cells, air, constants)  # fmt: skip
        tw[_at(o, END + S_H, j, block)], tw[_at(o, END + S_V, j, block)] = new_h, new_v
        tw[_at(o, END + S_GAMMA, j, block)], tw[_at(o, ALIVE, j, block)] = new_gamma, alive
    sample(tw, o, lo, m, block, np.int64(END), np.bool_(True), again, drag, density, tables, nodes, cells, air, constants)
    for j in range(m):
        tw[_at(o, MID + S_H, j, block)] = hermite_middle(tw[_at(o, OLD_H, j, block)], tw[_at(o, OLD_H_DOT, j, block)],
                                                         tw[_at(o, END + S_H, j, block)], tw[_at(o, H_DOT, j, block)], dt)
        tw[_at(o, MID + S_V, j, block)] = hermite_middle(tw[_at(o, OLD_V, j, block)], tw[_at(o, OLD_V_DOT, j, block)],
                                                         tw[_at(o, END + S_V, j, block)], tw[_at(o, V_DOT, j, block)], dt)
        tw[_at(o, MID + S_GAMMA, j, block)] = hermite_middle(tw[_at(o, OLD_GAMMA, j, block)], tw[_at(o, OLD_GAMMA_DOT, j, block)],
                                                             tw[_at(o, END + S_GAMMA, j, block)], tw[_at(o, GAMMA_DOT, j, block)], dt)
    sample(tw, o, lo, m, block, np.int64(MID), np.bool_(False), again, drag, density, tables, nodes, cells, air, constants)
