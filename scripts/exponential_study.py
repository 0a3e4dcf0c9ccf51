"""A study, not the model: the linear model's untilted equations stepped by a fourth-order Magnus
(exponential) scheme in place of RK4, for its accuracy and its cost (docs/linear-model.md, "An
exponential scheme, studied"; docs/batched-kernels.md, "The linear kernel on AVX2").

    python scripts/exponential_study.py critical [--steps 0.0125,0.025,0.05,0.1]
    NUMBA_NUM_THREADS=1 python scripts/exponential_study.py cost [--rounds 5]

`critical`: the critical in- and out-of-plane values (bisection to 1e-6 of the value, as
`tolerance critical` finds them) of the reference vehicle at p_i = 12.56 and 5 rad/s, then p at max
q and the peak load factor at three trim moments, by the model (RK4) at 12.5 ms and by the scheme
at each step, as changes from the model at 1.5625 ms.
`cost`: CPU time a vehicle of the model (RK4 at 12.5 and 20 ms, tolerance.physics.linear) and
of the scheme at 12.5 and 50 ms, 4,096 vehicles on one shared trajectory, each observed every step;
interleaved rounds, best of each.

Over a step the scheme freezes nothing but the roll rate's prediction: the coefficients at the
step's two Gauss points t_k + (1/2 -+ 3^(1/2)/6) h give A_1, A_2 and the forcing b_1, b_2 of
z' = A z + b, z = (delta, Omega), A = [[-a - i (p - s), 1], [C_m_alpha / I', C_mq (d/2V) / I' - i p k]],
b = (0, trim), with s Eq. L12's turn rate; the Magnus exponent M = h (A_1 + A_2) / 2 +
(3^(1/2) / 12) h^2 [A_2, A_1] (and its forcing) gives z(t + h) = z* + e^M (z - z*), z* = -M^-1 c,
e^M of a 2 x 2 matrix by its trace and determinant. p' = roll Im(delta) + ... rides along as a
row of the same exponent (the integral of delta over the step), and p and s at the Gauss points
are extrapolated from the last three steps (quadratic; fewer at the first two).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from tolerance.critical import critical_asymmetry
from tolerance.models import evaluator
from tolerance.models.batch import flight_conditions, make_batch, roll_vehicles
from tolerance.models.linear import entry_state
from tolerance.models.outcome import outcome_table
from tolerance.physics import linear
from tolerance.physics.incidence import turn_rate
from tolerance.physics.linear import BLOCK, N_WORK, ROW, W_CONST, _at, _coefficients
from tolerance.physics.linear_constants import F_NORMAL, F_PCR, K_LOAD, K_PCR, K_SPIN, X_DELTA_IM, X_DELTA_RE, X_OMEGA_IM, X_OMEGA_RE, X_P, entry_rows, vehicle_constants  # fmt: skip
from tolerance.physics.observe import RollResult, new_observations, observe_step
from tolerance.specs import VehicleConfig, load

fast = njit(cache=True, forceinline=True, no_cpython_wrapper=True, error_model="numpy", fastmath={"contract"})
GAUSS_A, GAUSS_B = 0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0
COMMUTATOR = np.sqrt(3.0) / 12.0
PIO2_HI, PIO2_LO, TWO_OVER_PI = 1.5707963267341256, 6.077100506506192e-11, 2.0 / np.pi  # pi / 2 in two parts
# Taylor coefficients of sin and cos, r^3 .. r^15 and r^2 .. r^16: on [-pi/4, pi/4] the terms
# left out are below 1e-16
SIN = tuple((-1.0) ** n / float(np.prod(np.arange(1, 2 * n + 2))) for n in range(1, 8))
COS = tuple((-1.0) ** n / float(np.prod(np.arange(1, 2 * n + 1))) for n in range(1, 9))
CASES = {"p_i = 12.56 rad/s": [], "p_i = 5 rad/s": ["entry.roll_rate_rad_s=5"]}


@fast
def _mul(ar, ai, br, bi):
    return ar * br - ai * bi, ar * bi + ai * br


@fast
def _sincos(t):
    """(sin t, cos t) by reduction to [-pi/4, pi/4] and polynomials, without branches."""
    n = np.floor(t * TWO_OVER_PI + 0.5)
    r = (t - n * PIO2_HI) - n * PIO2_LO
    r2 = r * r
    s = r + r * r2 * (SIN[0] + r2 * (SIN[1] + r2 * (SIN[2] + r2 * (SIN[3] + r2 * (SIN[4] + r2 * (SIN[5] + r2 * SIN[6]))))))
    c = 1.0 + r2 * (COS[0] + r2 * (COS[1] + r2 * (COS[2] + r2 * (COS[3] + r2 * (COS[4] + r2 * (COS[5] + r2 * (COS[6] + r2 * COS[7])))))))  # fmt: skip
    half = np.floor(0.5 * n)
    odd = n - 2.0 * half  # the quadrant n mod 4 = 2 (half mod 2) + odd
    upper = half - 2.0 * np.floor(0.5 * half)
    return (1.0 - 2.0 * upper) * (s + odd * (c - s)), (1.0 - 2.0 * abs(upper - odd)) * (c + odd * (s - c))


@fast
def _exp(x):
    """e^x for the small |x| of a step's decay (relative error below 1e-11 for |x| <= 4)."""
    y = x * 0.0625
    e = 1.0 + y * (1.0 + y * (0.5 + y * (1.0 / 6.0 + y * (1.0 / 24.0 + y * (1.0 / 120.0 + y * (1.0 / 720.0 + y * (1.0 / 5040.0 + y * (1.0 / 40320.0 + y / 362880.0))))))))  # fmt: skip
    e = e * e
    e = e * e
    e = e * e
    return e * e


@fast
def _cexp(xr, xi):
    er = _exp(xr)
    s, c = _sincos(xi)
    return er * c, er * s


@fast
def _gauss(coefficients, p, s, k):
    """(alpha, beta) of A = [[alpha, 1], [stiff, beta]] at one Gauss point, as (re, im) pairs."""
    a, stiff, damp = coefficients[0], coefficients[1], coefficients[2]
    return -a, s - p, damp, -p * k


@fast
def _solve(m, x0r, x0i, x1r, x1i):
    """M^-1 (x0, x1) = [[m22, -m12], [-m21, m11]] (x0, x1) / det, m = (M's entries, det) as (re, im)."""
    m11r, m11i, m12r, m12i, m21r, m21i, m22r, m22i, det_r, det_i = m
    norm = 1.0 / (det_r * det_r + det_i * det_i)
    inv_r, inv_i = det_r * norm, -det_i * norm
    ar, ai = _mul(m22r, m22i, x0r, x0i)
    br, bi = _mul(m12r, m12i, x1r, x1i)
    cr, ci = _mul(m11r, m11i, x1r, x1i)
    dr, di = _mul(m21r, m21i, x0r, x0i)
    er, ei = _mul(ar - br, ai - bi, inv_r, inv_i)
    fr, fi = _mul(cr - dr, ci - di, inv_r, inv_i)
    return er, ei, fr, fi


@fast
def _expm(m, qr, qi, u0r, u0i, u1r, u1i):
    """e^M (u0, u1) = e^mu [cosh(d) u + sinh(d) / d (M - mu) u], mu = tr M / 2, d^2 = ((m11 -
    m22) / 2)^2 + m12 m21 (q = m12 m21 given)."""
    m11r, m11i, m12r, m12i, m21r, m21i, m22r, m22i = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7]
    hdr, hdi = 0.5 * (m11r - m22r), 0.5 * (m11i - m22i)
    d2r, d2i = _mul(hdr, hdi, hdr, hdi)
    d2r, d2i = d2r + qr, d2i + qi
    big = np.sqrt(0.5 * (np.sqrt(d2r * d2r + d2i * d2i) + abs(d2r)))  # either root: cosh, sinh(d)/d are even
    half = d2i / (2.0 * big)
    dr, di = (big, half) if d2r >= 0.0 else (abs(half), np.copysign(big, d2i))
    up = _exp(dr)
    down = 1.0 / up
    sd, cd = _sincos(di)
    chr_, chi = 0.5 * (up + down) * cd, 0.5 * (up - down) * sd
    snr, sni = 0.5 * (up - down) * cd, 0.5 * (up + down) * sd
    dn = 1.0 / (dr * dr + di * di)
    shr, shi = (snr * dr + sni * di) * dn, (sni * dr - snr * di) * dn
    ar, ai = _mul(hdr, hdi, u0r, u0i)
    br, bi = _mul(m12r, m12i, u1r, u1i)
    cr, ci = _mul(m21r, m21i, u0r, u0i)
    er_, ei_ = _mul(hdr, hdi, u1r, u1i)
    g0r, g0i, g1r, g1i = ar + br, ai + bi, cr - er_, ci - ei_
    xr, xi = _mul(chr_, chi, u0r, u0i)
    yr, yi = _mul(shr, shi, g0r, g0i)
    zr, zi = _mul(chr_, chi, u1r, u1i)
    wr, wi = _mul(shr, shi, g1r, g1i)
    er, ei = _cexp(0.5 * (m11r + m22r), 0.5 * (m11i + m22i))
    n0r, n0i = _mul(er, ei, xr + yr, xi + yi)
    n1r, n1i = _mul(er, ei, zr + wr, zi + wi)
    return n0r, n0i, n1r, n1i


@fast
def _step(y, c1, c2, pa, pb, sa, sb, k, h):
    """One Magnus-4 step of (Re delta, Im delta, Re Omega, Im Omega, p) = y; c1, c2 the
    coefficients (linear._coefficients) at the Gauss points, pa, pb and sa, sb p and s there."""
    h2, hh = 0.5 * h, COMMUTATOR * h * h
    a1r, a1i, b1r, b1i = _gauss(c1, pa, sa, k)
    a2r, a2i, b2r, b2i = _gauss(c2, pb, sb, k)
    s1, s2, t1r, t1i, t2r, t2i, r1, r2 = c1[1], c2[1], c1[3], c1[4], c2[3], c2[4], c1[5], c2[5]
    m11r, m11i = h2 * (a1r + a2r) + hh * (s1 - s2), h2 * (a1i + a2i)
    m22r, m22i = h2 * (b1r + b2r) + hh * (s2 - s1), h2 * (b1i + b2i)
    m12r, m12i = h + hh * ((a2r - a1r) - (b2r - b1r)), hh * ((a2i - a1i) - (b2i - b1i))
    m21r = h2 * (s1 + s2) + hh * (s2 * a1r - s1 * a2r + b2r * s1 - b1r * s2)
    m21i = hh * (s2 * a1i - s1 * a2i + b2i * s1 - b1i * s2)
    bt1r, bt1i = _mul(b2r, b2i, t1r, t1i)
    bt2r, bt2i = _mul(b1r, b1i, t2r, t2i)
    f0r, f0i = hh * (t1r - t2r), hh * (t1i - t2i)
    f1r, f1i = h2 * (t1r + t2r) + hh * (bt1r - bt2r), h2 * (t1i + t2i) + hh * (bt1i - bt2i)
    rho_r, rho_i, rho_1 = h2 * (r1 + r2) + hh * (r2 * a1r - r1 * a2r), hh * (r2 * a1i - r1 * a2i), hh * (r2 - r1)
    pr, pi = _mul(m11r, m11i, m22r, m22i)
    qr, qi = _mul(m12r, m12i, m21r, m21i)
    m = (m11r, m11i, m12r, m12i, m21r, m21i, m22r, m22i, pr - qr, pi - qi)
    dsr, dsi, wsr, wsi = _solve(m, -f0r, -f0i, -f1r, -f1i)  # z* = -M^-1 c
    u0r, u0i, u1r, u1i = y[0] - dsr, y[1] - dsi, y[2] - wsr, y[3] - wsi
    n0r, n0i, n1r, n1i = _expm(m, qr, qi, u0r, u0i, u1r, u1i)
    mean_r, mean_i, _, mean_1i = _solve(m, n0r - u0r, n0i - u0i, n1r - u1r, n1i - u1i)  # the step's mean of z - z*
    roll = rho_r * (dsi + mean_i) + rho_i * (dsr + mean_r) + rho_1 * (wsi + mean_1i)
    p = y[4] + roll + h2 * (c1[6] * pa + c2[6] * pb + c1[7] + c2[7])
    return dsr + n0r, dsi + n0i, wsr + n1r, wsi + n1i, p


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _kernel(table, sample_dt, h, n_steps, max_q_step, const, state, lock_floor, obs):
    """The scheme for vehicles on trajectory 0 of table, observed every step, blocks of BLOCK."""
    n = state.shape[1]
    for lo in range(0, n, BLOCK):
        m = min(BLOCK, n - lo)
        x = np.empty((5, BLOCK))
        past = np.zeros((4, BLOCK))  # p one and two steps back, s one and two steps back (weight 0 at first)
        ob = np.empty((obs.shape[0], BLOCK))
        w = np.empty(N_WORK * ROW)  # the block's constants where linear._coefficients reads them
        for j in range(m):
            for r in range(const.shape[0]):
                w[(W_CONST + r) * ROW + j] = const[r, lo + j]
            for r in range(5):
                x[r, j] = state[r, lo + j]
            for r in range(obs.shape[0]):
                ob[r, j] = obs[r, lo + j]
        for k in range(n_steps + 1):
            f0 = _at(table, 0, k * h, sample_dt)
            for j in range(m):
                gn = f0[F_NORMAL] * const[K_LOAD, lo + j] * np.sqrt(x[X_DELTA_RE, j] ** 2 + x[X_DELTA_IM, j] ** 2)
                observe_step(ob, j, k, k <= max_q_step, x[X_P, j], state[X_P, lo + j], f0[F_PCR] * const[K_PCR, lo + j], gn, lock_floor)
            if k == n_steps:
                break
            fa, fb = _at(table, 0, (k + GAUSS_A) * h, sample_dt), _at(table, 0, (k + GAUSS_B) * h, sample_dt)
            back = min(k, 2)  # points of the extrapolation: 1, 2 or 3
            wa1, wb1 = (GAUSS_A, GAUSS_B) if back > 0 else (0.0, 0.0)
            wa2, wb2 = (0.5 * GAUSS_A * (GAUSS_A + 1.0), 0.5 * GAUSS_B * (GAUSS_B + 1.0)) if back > 1 else (0.0, 0.0)
            for j in range(m):
                y = (x[X_DELTA_RE, j], x[X_DELTA_IM, j], x[X_OMEGA_RE, j], x[X_OMEGA_IM, j], x[X_P, j])
                s = turn_rate(y[0], y[1], y[2], y[3])
                p1, p2, s1, s2 = past[0, j], past[1, j], past[2, j], past[3, j]
                pa = y[4] + wa1 * (y[4] - p1) + wa2 * (y[4] - 2.0 * p1 + p2)
                pb = y[4] + wb1 * (y[4] - p1) + wb2 * (y[4] - 2.0 * p1 + p2)
                sa = s + wa1 * (s - s1) + wa2 * (s - 2.0 * s1 + s2)
                sb = s + wb1 * (s - s1) + wb2 * (s - 2.0 * s1 + s2)
                new = _step(y, _coefficients(fa, w, 0, j), _coefficients(fb, w, 0, j), pa, pb, sa, sb,
                            const[K_SPIN, lo + j], h)  # fmt: skip
                past[0, j], past[1, j], past[2, j], past[3, j] = y[4], p1, s, s1
                x[X_DELTA_RE, j], x[X_DELTA_IM, j], x[X_OMEGA_RE, j], x[X_OMEGA_IM, j], x[X_P, j] = new
        for j in range(m):
            for r in range(obs.shape[0]):
                obs[r, lo + j] = ob[r, j]


def evaluate_at(step: float):
    """An evaluator (a batch on one trajectory -> its outcome table) by the scheme at `step`."""

    def evaluate(batch):
        flight = flight_conditions(batch)
        if flight.q_psf.shape[0] != 1:
            raise ValueError("the study flies one shared trajectory")
        vehicles = roll_vehicles(batch)
        state = entry_rows(entry_state(batch), vehicles)
        last = int(np.floor(flight.last[0] * flight.step_s / step + 1e-9))
        max_q = last if flight.max_q_index()[0] == flight.last[0] else min(int(np.rint(flight.max_q_time_s()[0] / step)), last)
        obs = new_observations(batch.n)
        _kernel(linear.flight_table(flight), flight.step_s, step, last, max_q, vehicle_constants(vehicles),
                np.ascontiguousarray(state), batch.config.classifier.lock_floor, obs)  # fmt: skip
        return outcome_table(batch, RollResult.from_observations(obs, step, np.full(batch.n, max_q)))

    return evaluate


def _config(sets: list[str], step: float) -> VehicleConfig:
    base = load(VehicleConfig, "configs/reference-1969.yaml", [*sets, "asymmetry.cn0=0", "asymmetry.cm0=0"])
    return base.model_copy(update={"numerics": base.numerics.model_copy(update={"linear_step_s": step})})


def critical(steps: list[float]) -> None:
    print("| case | plane | RK4 at 1.5625 ms | RK4, 12.5 ms | " + " | ".join(f"Magnus-4, {1e3 * s:g} ms" for s in steps) + " |")
    print("|---|---|---|---|" + "---|" * len(steps))
    for case, sets in CASES.items():
        for plane in ("in", "out"):
            ref, rk4 = (critical_asymmetry(_config(sets, s), plane, evaluator("linear", _config(sets, s)), rel_tol=1e-6).simulated
                        for s in (0.0015625, 0.0125))  # fmt: skip
            ours = [critical_asymmetry(_config(sets, s), plane, evaluate_at(s), rel_tol=1e-6).simulated for s in steps]
            changes = " | ".join(f"{100 * (v / ref - 1):+.4f} %" for v in [rk4, *ours])
            print(f"| {case} | {plane} | {ref:.6e} | {changes} |", flush=True)


def figures(steps: list[float]) -> None:
    """p at max q and the peak load factor at the trim moments of scripts/step_convergence.py."""
    moments = {"C_n0 = 1e-4": (0.0, 1e-4), "C_n0 = 6e-4": (0.0, 6e-4), "C_m0 = -1e-3": (-1e-3, 0.0)}
    cm0, cn0 = (np.array([m[i] for m in moments.values()]) for i in (0, 1))
    print("| case | figure | RK4 at 1.5625 ms | RK4, 12.5 ms | " + " | ".join(f"Magnus-4, {1e3 * s:g} ms" for s in steps) + " |")
    print("|---|---|---|---|" + "---|" * len(steps))
    for case, sets in CASES.items():
        tables = [evaluator("linear", _config(sets, s))(make_batch(_config(sets, s), {"asymmetry.cm0": cm0, "asymmetry.cn0": cn0}))
                  for s in (0.0015625, 0.0125)]  # fmt: skip
        tables += [evaluate_at(s)(make_batch(_config(sets, s), {"asymmetry.cm0": cm0, "asymmetry.cn0": cn0})) for s in steps]
        for column, label in (("p_max_q_rad_s", "p at max q"), ("max_load_factor_g", "peak g_N")):
            for i, name in enumerate(moments):
                ref = tables[0][column].iloc[i]
                changes = " | ".join(f"{100 * (t[column].iloc[i] / ref - 1):+.4f} %" for t in tables[1:])
                print(f"| {case} | {label}, {name} | {ref:.6g} | {changes} |", flush=True)


def cost(rounds: int) -> None:
    rng = np.random.default_rng(1)
    moments = {"asymmetry.cn0": rng.normal(0.0, 3e-4, 4096), "asymmetry.cm0": rng.normal(0.0, 3e-4, 4096)}
    runs = {}
    for label, step, evaluate in (("model (RK4)", 0.0125, None), ("model (RK4)", 0.02, None), ("Magnus-4", 0.0125, evaluate_at(0.0125)),
                                  ("Magnus-4", 0.05, evaluate_at(0.05))):  # fmt: skip
        batch = make_batch(_config([], step), moments)  # the model takes its step from the batch's config
        runs[f"{label}, {1e3 * step:g} ms"] = (evaluate or evaluator("linear", batch.config), batch)
    best = dict.fromkeys(runs, np.inf)
    for evaluate, batch in runs.values():
        evaluate(batch)  # compiled
    for _ in range(rounds):
        for name, (evaluate, batch) in runs.items():
            start = time.process_time()
            evaluate(batch)
            best[name] = min(best[name], time.process_time() - start)
    for name, seconds in best.items():
        print(f"{name}: {1e6 * seconds / 4096:.1f} us a vehicle (CPU time, best of {rounds})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", choices=("critical", "cost"))
    parser.add_argument("--steps", default="0.0125,0.025,0.05,0.1")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    steps = [float(s) for s in args.steps.split(",")]
    if args.study == "critical":
        critical(steps)
        print()
        figures(steps)
    else:
        cost(args.rounds)


if __name__ == "__main__":
    main()
