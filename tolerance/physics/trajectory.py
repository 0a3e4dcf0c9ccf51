"""Point-mass (3-DOF) ballistic re-entry, the trajectory of the analytical roll program.

Drag is the axial force C_A q S (small incidence); no lift. Flat earth with constant g, or a
non-rotating spherical earth with inverse-square gravity. Trajectories are sampled on one time
grid, integrated by RK4 with a step of two samples and each stopping at the end altitude
(tolerance.physics.point_mass: the equations, the step and the sample between). This module
holds the entries as the kernels take them (`point_masses`), the stored kernel, which walks
blocks of trajectories with the time loop outside and the trajectories inside, so the inner
loop runs across the block in SIMD and blocks spread over the cores, and the samples it
stores (`FlightConditions`). The fused kernels of the analytical program and the linear model
make the same samples with the same functions: a trajectory is the same to the bit in either.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from tolerance.physics import point_mass
from tolerance.physics.aero import AeroTables, MachGrid, mach_interval
from tolerance.physics.atmosphere import Atmosphere, StandardAtmosphere, tabulate_atmosphere
from tolerance.physics.block_kernels import block_kernel, inlined, run_blocks
from tolerance.physics.point_mass import ALIVE, COEFFICIENTS, END, MID, N_ROWS, N_SAMPLED, coefficient, indexer


@dataclass(frozen=True)
class Earth:
    """gravity_ft_s2 at the surface; radius_ft None for the flat earth (constant g), else
    inverse-square gravity g0 (R / (R + h))^2 of a non-rotating sphere."""

    gravity_ft_s2: float
    radius_ft: float | None = None


@dataclass(frozen=True)
class FlightConditions:
    """Trajectories of n_traj groups sampled every `step_s` from t = 0.

    Arrays are (n_traj, n_samples); `last` (n_traj,) is each one's last valid sample index
    (a finished trajectory repeats its last sample). Coefficients are the tables evaluated
    along each trajectory's Mach history."""

    step_s: float
    h_ft: np.ndarray
    v_ft_s: np.ndarray
    gamma_rad: np.ndarray
    rho_slug_ft3: np.ndarray
    q_psf: np.ndarray
    mach: np.ndarray
    ca: np.ndarray
    cna: np.ndarray
    cma: np.ndarray
    cmq: np.ndarray
    clp: np.ndarray
    cl0: np.ndarray
    last: np.ndarray

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.h_ft.shape[1]) * self.step_s

    def regroup(self, index: np.ndarray, aero: AeroTables) -> FlightConditions:
        """Rows `index` of these trajectories, with the coefficient histories of `aero` (one
        table per new row) along them, by the lookup the kernels use."""
        taken = {name: getattr(self, name)[index] for name in ("h_ft", "v_ft_s", "gamma_rad", "rho_slug_ft3", "q_psf", "mach", "last")}
        grid = MachGrid.of(aero.mach)
        out = np.empty((len(COEFFICIENTS),) + taken["mach"].shape)
        run_blocks(_along, taken["mach"].shape[0], taken["mach"], _interval_tables(grid, aero), grid.nodes, grid.cells,
                   grid.per_cell, out)  # fmt: skip
        return replace(self, **taken, **dict(zip(COEFFICIENTS, out)))

    def max_q_index(self) -> np.ndarray:
        """Index of maximum dynamic pressure within each valid span, shape (n_traj,)."""
        valid = np.arange(self.q_psf.shape[1]) <= self.last[:, None]
        return np.argmax(np.where(valid, self.q_psf, -np.inf), axis=1)

    def max_q_time_s(self) -> np.ndarray:
        """Time of maximum dynamic pressure of each trajectory (n_traj,), s: the parabola through
        the highest sample and its neighbours."""
        i = self.max_q_index()
        rows = np.arange(i.size)
        lo, hi = np.maximum(i - 1, 0), np.minimum(i + 1, self.last)
        q0, q1, q2 = self.q_psf[rows, lo], self.q_psf[rows, i], self.q_psf[rows, hi]
        curvature = q0 - 2.0 * q1 + q2
        interior = (lo < i) & (i < hi) & (curvature < 0)
        shift = np.where(interior, 0.5 * (q0 - q2) / np.where(interior, curvature, 1.0), 0.0)
        return (i + shift) * self.step_s


# The stored kernel's work rows: point_mass's, then each trajectory's last valid sample.
LAST = N_ROWS
N_WORK = LAST + 1
TABLE_MARGIN_FT = 20000.0  # the atmosphere is tabulated this far below the ground and above the entry
TABLE_STEP_FT = 10.0  # tolerance.physics.atmosphere.tabulate_atmosphere's step
BLOCK = 64  # trajectories per block of the stored kernel
SPEED_MARGIN = 1.01  # a step to more than this times the speed bound is unstable (point_mass._finish)


_ix = indexer(BLOCK)


@dataclass(frozen=True)
class PointMasses:
    """n point-mass entries as the compiled kernels take them.

    altitude_ft, velocity_ft_s, gamma_rad : (n,) entry states; drag_ft2_slug : (n,) S / m;
    density : (n, 2) ln(rho_sl) and 1 / H of each entry's exponential atmosphere, or None
    when they share one atmosphere and take its density from `air`; tables : (n, 6,
    n_nodes - 1, 2) the coefficient tables (COEFFICIENTS order) as MachGrid.intervals.
    `shared` holds the arrays every trajectory reads: the Mach grid's nodes and cells, and
    `air` (n_grid, 4): per 10-ft altitude cell rho, the step of ln(rho) to the next cell (the
    1976 standard), the speed of sound and its step. `constants` the
    scalars (point_mass.C_*). Arrays and scalars are kept apart because numba vectorises the
    kernels only when no array comes inside a tuple. n_samples : length of the time grid."""

    altitude_ft: np.ndarray
    velocity_ft_s: np.ndarray
    gamma_rad: np.ndarray
    drag_ft2_slug: np.ndarray
    density: np.ndarray | None
    tables: np.ndarray
    shared: tuple
    constants: tuple
    step_s: float
    n_samples: int

    @property
    def n(self) -> int:
        return self.altitude_ft.size

    @property
    def arguments(self) -> tuple:
        """The kernels' leading arguments: the per-trajectory arrays, `shared`, `constants`."""
        per = (self.altitude_ft, self.velocity_ft_s, self.gamma_rad, self.drag_ft2_slug, self.density, self.tables)
        return (*per, *self.shared, self.constants)


def _speed_bound(h0: np.ndarray, v0: np.ndarray, earth: Earth) -> float:
    """The highest speed these entries can reach: drag takes energy, gravity gives at most
    g0 h0 a unit mass (inverse-square gravity above the ground gives less)."""
    return float(np.sqrt(np.max(v0 * v0 + 2.0 * earth.gravity_ft_s2 * h0)))


def _altitude_span(h0: np.ndarray, v0: np.ndarray, earth: Earth, step_s: float, max_time_s: float, end_ft: float):
    """Altitudes the RK4 stages of these entries can reach (step_s the RK4 step): a step falls at
    most the bound on the speed times the step below the end altitude; a ballistic entry never
    climbs, but on the spherical earth one faster than circular speed can, at most at that speed
    for max_time_s."""
    speed = _speed_bound(h0, v0, earth)
    # the table's points stay on the 10-ft grid from -TABLE_MARGIN_FT: how it samples the atmosphere
    low = -TABLE_MARGIN_FT - TABLE_STEP_FT * np.ceil(speed * step_s / TABLE_STEP_FT)
    high = float(h0.max()) + TABLE_MARGIN_FT + speed * step_s
    if earth.radius_ft is not None and np.any(v0 * v0 * (earth.radius_ft + h0) >= earth.gravity_ft_s2 * earth.radius_ft**2):
        high += speed * max_time_s
    return low, high


def point_masses(
    altitude_ft: np.ndarray,
    velocity_ft_s: np.ndarray,
    flight_path_angle_rad: np.ndarray,
    mass_slug: np.ndarray,
    area_ft2: np.ndarray,
    aero: AeroTables,
    atmosphere: Atmosphere,
    earth: Earth,
    step_s: float,
    max_time_s: float,
    end_altitude_ft: float,
) -> PointMasses:
    """The kernels' inputs for n entries (arrays shape (n,) or scalars; the atmosphere's
    parameters scalars or (n,); `aero` one table per entry). Density and speed of sound come
    from a table of the atmosphere every 10 ft (ln(rho) and the speed of sound linear between
    the points); exponential atmospheres that differ from entry to entry take their density
    from the formula (what their tables would give up to rounding) and the speed of sound
    from the table of the 1976 standard, which they share."""
    h0 = np.ascontiguousarray(altitude_ft, dtype=float).reshape(-1)
    n = h0.size
    v0, gamma0, mass, area = (np.ascontiguousarray(np.broadcast_to(x, (n,)), dtype=float)
                              for x in (velocity_ft_s, flight_path_angle_rad, mass_slug, area_ft2))  # fmt: skip
    params = [np.broadcast_to(np.asarray(getattr(atmosphere, f.name), dtype=float), (n,)) for f in fields(atmosphere)]
    # one atmosphere: its table; exponential atmospheres that differ: their formula
    formula = any(np.ptp(p) > 0 for p in params)
    tabulated = replace(atmosphere, **{f.name: p[0] for f, p in zip(fields(atmosphere), params)}) if not formula else atmosphere
    table = tabulate_atmosphere(StandardAtmosphere() if formula else tabulated, 1,
                                *_altitude_span(h0, v0, earth, 2.0 * step_s, max_time_s, end_altitude_ft))  # fmt: skip
    air = np.zeros((table.sound_speed.shape[1], 4))
    air[:, 0], air[:, 2] = np.exp(table.log_density[0]), table.sound_speed[0]
    air[:-1, 1], air[:-1, 3] = np.diff(table.log_density[0]), np.diff(table.sound_speed[0])
    # None: a type, so the compiled kernels leave out the formula (a branch on a value would
    # be computed beside the table in every vectorised stage)
    density = np.stack([np.log(params[0]), 1.0 / params[1]], axis=1) if formula else None
    grid = MachGrid.of(aero.mach)
    constants = [0.0] * point_mass.N_CONSTANTS
    constants[point_mass.C_PER_CELL], constants[point_mass.C_AIR_PER_FT] = grid.per_cell, 1.0 / table.step_ft
    constants[point_mass.C_AIR_FIRST] = float(round(table.h0_ft / table.step_ft))
    constants[point_mass.C_RADIUS], constants[point_mass.C_GRAVITY] = float(earth.radius_ft or 0.0), float(earth.gravity_ft_s2)
    constants[point_mass.C_SAMPLE_STEP], constants[point_mass.C_END] = float(step_s), float(end_altitude_ft)
    constants[point_mass.C_MAX_SPEED] = SPEED_MARGIN * _speed_bound(h0, v0, earth)
    return PointMasses(h0, v0, gamma0, area / mass, density, _interval_tables(grid, aero), (grid.nodes, grid.cells, air), tuple(constants),
                       float(step_s), int(np.floor(max_time_s / step_s + 1e-9)) + 1)  # fmt: skip


def _interval_tables(grid: MachGrid, aero: AeroTables) -> np.ndarray:
    """The tables of `aero` (n rows) as the kernels take them, (n, 6, n_nodes - 1, 2)."""
    n = max(getattr(aero, name).shape[0] for name in COEFFICIENTS)
    return np.ascontiguousarray(grid.intervals(np.stack([np.broadcast_to(getattr(aero, name), (n, aero.mach.size))
                                                         for name in COEFFICIENTS], axis=1)))  # fmt: skip


@block_kernel
def _along(first, stop, mach, tables, nodes, cells, per_cell, out):
    """out[c, j, k]: coefficient c of table j at Mach mach[j, k] (the kernels' lookup), j in
    [first, stop)."""
    for j in range(first, stop):
        for k in range(mach.shape[1]):
            i, dx = mach_interval(mach[j, k], nodes, cells, per_cell)
            for c in range(out.shape[0]):
                out[c, j, k] = coefficient(tables, j, c, i, dx)


@block_kernel
def _kernel(first, stop, h0, v0, gamma0, drag, density, tables, nodes, cells, air, constants, n_samples, work, last, out):
    """The trajectories of blocks [first, stop) of BLOCK over n_samples (point_mass.step):
    last[j], each one's last valid sample, and, when `out` has n_samples, out[:, j, k] the rows
    of the sampled conditions (a finished trajectory repeats its last sample).

    work : (n_blocks * N_WORK * BLOCK,) the blocks' state, block b from b * N_WORK * BLOCK
    (point_mass.flat_index, rows point_mass.N_ROWS and LAST). The loops over trajectories
    vectorise, table lookups and all, by the rules in tolerance.physics.roll's docstring."""
    store = out.shape[2] > 0
    arrays = (drag, density, tables, nodes, cells, air, constants)
    for b in range(first, stop):
        o, lo = b * N_WORK * BLOCK, b * BLOCK
        again = np.empty(BLOCK, dtype=np.int64)
        m = min(BLOCK, h0.size - lo)
        point_mass.start(work, o, lo, m, np.int64(BLOCK), h0, v0, gamma0)
        point_mass.sample(work, o, lo, m, np.int64(BLOCK), np.int64(END), np.bool_(True), again, *arrays)
        for j in range(m):
            work[_ix(o, LAST, j)] = 0.0
        running = m  # trajectories still above the end altitude
        for k in range(n_samples):
            if k % 2 == 1 and running > 0:
                point_mass.step(work, o, lo, m, np.int64(BLOCK), again, *arrays)
            if k > 0 and running > 0:
                running = 0
                for j in range(m):  # apart: these in the loop above keep it from vectorising
                    work[_ix(o, LAST, j)] += work[_ix(o, ALIVE, j)]  # alive after sample k: its last valid sample is k
                    running += work[_ix(o, ALIVE, j)] > 0.0
            if store:
                # a step's middle, or its end; when none runs, every state is the last END
                if k % 2 == 1 and running > 0:
                    _store(work, o, lo, m, k, np.int64(MID), out)
                else:
                    _store(work, o, lo, m, k, np.int64(END), out)
            elif running == 0:
                break
        for j in range(m):
            last[lo + j] = work[_ix(o, LAST, j)]


@inlined
def _store(work, o, lo, m, k, at, out):
    """The sample of rows `at` (a literal) of the block's trajectories into out[:, lo + j, k]."""
    for r in range(N_SAMPLED):
        for j in range(m):
            out[r, lo + j, k] = work[_ix(o, at + r, j)]


def integrate(entries: PointMasses) -> FlightConditions:
    """The trajectories of `entries` on their time grid, cut after the longest one's last
    valid sample. Integrated twice, first for their lengths, so that the stored arrays are
    no longer than needed."""
    last = np.zeros(entries.n, dtype=np.int64)
    n_blocks = -(-entries.n // BLOCK)
    work = np.empty(n_blocks * N_WORK * BLOCK)
    run_blocks(_kernel, n_blocks, *entries.arguments, entries.n_samples, work, last, np.empty((N_SAMPLED, 0, 0)))
    out = np.empty((N_SAMPLED, entries.n, int(last.max()) + 1))
    run_blocks(_kernel, n_blocks, *entries.arguments, out.shape[2], work, last, out)
    rows = dict(zip(("h_ft", "v_ft_s", "gamma_rad", "rho_slug_ft3", "q_psf", "mach", *COEFFICIENTS), out))
    return FlightConditions(step_s=entries.step_s, **rows, last=last)


def point_mass_trajectory(
    altitude_ft: np.ndarray,
    velocity_ft_s: np.ndarray,
    flight_path_angle_rad: np.ndarray,
    mass_slug: np.ndarray,
    area_ft2: np.ndarray,
    aero: AeroTables,
    atmosphere: Atmosphere,
    earth: Earth,
    step_s: float,
    max_time_s: float,
    end_altitude_ft: float,
) -> FlightConditions:
    """Integrate n_traj point-mass entries (all inputs shape (n_traj,); the atmosphere's
    parameters scalars or (n_traj,); `aero` one table per entry) by RK4 with `step_s`."""
    return integrate(point_masses(altitude_ft, velocity_ft_s, flight_path_angle_rad, mass_slug, area_ft2, aero,
                                  atmosphere, earth, step_s, max_time_s, end_altitude_ft))  # fmt: skip
