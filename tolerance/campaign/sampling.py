"""Sampling designs: from (campaign, sample range) to per-vehicle columns.

Reproducibility rule. Samples are drawn in seed blocks of SEED_BLOCK = 4096 consecutive
samples; block b (samples [4096 b, 4096 (b + 1))) draws from
``Generator(PCG64(SeedSequence(seed, spawn_key=(b,))))``, which is child b of
``SeedSequence(seed).spawn``. A range is generated from the whole blocks that cover it and
then cut, so any chunking, in any order, on any number of workers, gives bit-identical
samples; chunks that are multiples of SEED_BLOCK waste nothing.

Designs (one uniform dimension per scalar tolerance, two per polar one: radius then angle,
in tolerance order):

- random: iid uniforms. Row-major draws, so a campaign with more samples extends, rather than
  replaces, the samples of a smaller one.
- lhs: a Latin hypercube per block (scipy.stats.qmc.LatinHypercube seeded from the block's
  generator): in each block of m samples, each dimension hits each of its m strata once.
  The last block of a campaign whose size is not a multiple of SEED_BLOCK is a smaller
  hypercube, so changing `samples` changes that block.
- sobol: one scrambled Sobol' sequence (scipy.stats.qmc.Sobol, 30 bits, scrambled from
  ``SeedSequence(seed)``), point i for sample i (``fast_forward`` to a range's start). Its
  balance holds for aligned runs of 2^m points: every seed block (2^12 points) puts one point
  in each of the 4096 strata of every dimension (and in each 64 x 64 cell of the first two);
  a final partial block and the campaign as a whole, unless its size is a power of two, are
  not balanced. scipy's warning about powers of two is silenced for that reason.

Uniforms are kept in [2^-53, 1 - 2^-53] (Sobol' points are cell midpoints) so that every
inverse CDF is finite. Correlated scalars go through a Gaussian copula, z = L Phi^-1(u),
u' = Phi(z); this keeps the marginals but, for lhs and sobol, keeps the stratification only
of the first correlated dimension.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import special
from scipy.stats import qmc

from tolerance.specs.campaign import SAMPLE_ID, SEED_BLOCK, CampaignSpec
from tolerance.specs.distributions import U_MAX, U_MIN

__all__ = ["SEED_BLOCK", "U_MAX", "U_MIN", "block_generator", "chunk_ranges", "columns_from_uniforms", "correlate",
           "normal_dimensions", "sample_columns", "uniform_dimensions", "uniforms", "uniforms_of_normal"]  # fmt: skip


def block_generator(seed: int, block: int) -> np.random.Generator:
    """The generator of seed block `block`: child `block` of SeedSequence(seed).spawn."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(block,))))


def chunk_ranges(spec: CampaignSpec) -> list[tuple[int, int]]:
    """[start, stop) of each chunk of `spec.chunk_size` samples (the last one may be shorter)."""
    return [(start, min(start + spec.chunk_size, spec.samples)) for start in range(0, spec.samples, spec.chunk_size)]


def uniform_dimensions(spec: CampaignSpec) -> list[str]:
    """Label of each uniform dimension, in column order of `uniforms`: a scalar tolerance's
    key, and a polar key's radius and angle columns."""
    return [label for key, dist in spec.tolerances.items() for label in dist.uniform_labels(key)]


def normal_dimensions(spec: CampaignSpec) -> list[str]:
    """Label of each coordinate of the importance sampler's standard-normal space, in column
    order of `uniforms_of_normal`'s input: each tolerance's `normal_labels`, in tolerance order."""
    return [label for key, dist in spec.tolerances.items() for label in dist.normal_labels(key)]


def uniforms_of_normal(spec: CampaignSpec, z: np.ndarray) -> np.ndarray:
    """The design uniforms (n, n_dimensions), before the copula, of points z (n, d) of the
    importance sampler's standard-normal space: each tolerance's own sampling-space transform
    (`uniforms_of_normal` of its distribution class). Independent standard normals z give
    exactly the campaign's independent design uniforms."""
    parts, i = [], 0
    for key, dist in spec.tolerances.items():
        k = len(dist.normal_labels(key))
        parts.append(dist.uniforms_of_normal(z[:, i : i + k]))
        i += k
    return np.concatenate(parts, axis=1) if parts else np.empty((len(z), 0))


def uniforms(spec: CampaignSpec, start: int, stop: int) -> np.ndarray:
    """Design points of samples [start, stop), after the copula.

    Parameters
    ----------
    spec : the campaign (samples, seed, design, tolerances, correlation).
    start, stop : sample range, 0 <= start <= stop <= spec.samples.

    Returns
    -------
    u : ndarray, shape (stop - start, n_dimensions), in [2^-53, 1 - 2^-53]; columns as
        labelled by `uniform_dimensions`.
    """
    if not 0 <= start <= stop <= spec.samples:
        raise ValueError(f"sample range [{start}, {stop}) is not within the campaign's [0, {spec.samples})")
    d = len(uniform_dimensions(spec))
    first, last = start // SEED_BLOCK, math.ceil(stop / SEED_BLOCK)
    lo, hi = first * SEED_BLOCK, min(last * SEED_BLOCK, spec.samples)
    if stop == start:
        return np.empty((0, d))
    if spec.design == "sobol":
        u = _sobol(spec.seed, d, lo, hi)
    else:
        draw = _random_block if spec.design == "random" else _lhs_block
        u = np.concatenate([draw(spec.seed, b, d, min(SEED_BLOCK, spec.samples - b * SEED_BLOCK)) for b in range(first, last)])
    return np.clip(correlate(spec, u)[start - lo : stop - lo], U_MIN, U_MAX)


def _random_block(seed: int, block: int, d: int, m: int) -> np.ndarray:
    return block_generator(seed, block).random((m, d))


def _lhs_block(seed: int, block: int, d: int, m: int) -> np.ndarray:
    return qmc.LatinHypercube(d, rng=block_generator(seed, block)).random(m)


def _sobol(seed: int, d: int, lo: int, hi: int) -> np.ndarray:
    engine = qmc.Sobol(d, scramble=True, rng=np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed))))
    if lo:
        engine.fast_forward(lo)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="The balance properties", category=UserWarning)
        u = engine.random(hi - lo)
    return u + 0.5 / engine.maxn  # the cell midpoint: never 0


def correlate(spec: CampaignSpec, u: np.ndarray) -> np.ndarray:
    """Independent uniforms (n, n_dimensions) through the campaign's Gaussian copula (u itself
    when it has none): the step from design points to the uniforms `columns_from_uniforms` takes."""
    return u if spec.correlation is None else _gaussian_copula(u, spec)


def _gaussian_copula(u: np.ndarray, spec: CampaignSpec) -> np.ndarray:
    dims = uniform_dimensions(spec)
    index = [dims.index(p) for p in spec.correlation.paths]
    cholesky = spec.correlation.cholesky
    x = special.ndtri(np.clip(u[:, index], U_MIN, U_MAX))
    u = u.copy()
    # Summed term by term in a fixed order, not by BLAS, whose rounding depends on the array
    # shape: a sample must not depend on the range it is generated in.
    for i, column in enumerate(index):
        z = cholesky[i, 0] * x[:, 0]
        for j in range(1, i + 1):
            z = z + cholesky[i, j] * x[:, j]
        u[:, column] = special.ndtr(z)
    return u


def sample_columns(spec: CampaignSpec, start: int, stop: int) -> dict[str, np.ndarray]:
    """The sampled columns of samples [start, stop).

    Parameters
    ----------
    spec : the campaign.
    start, stop : sample range, 0 <= start <= stop <= spec.samples; multiples of SEED_BLOCK
        (or stop == spec.samples) generate no sample twice, any other range gives the same
        values as the aligned range cut.

    Returns
    -------
    columns : dict, keyed in the order of `spec.sampled_columns`, each shape (stop - start,):
        ``sample_id`` (int64, start .. stop - 1); for a scalar tolerance its field path
        (float64, the field's unit); for a polar key k the fields ``k_y_ft`` = r cos(angle),
        ``k_z_ft`` = r sin(angle) (``_rad`` for a tilt: Polar.fields) and the info columns ``k.radius`` (field unit) and
        ``k.angle_rad`` (rad). Pass ``{f: columns[f] for f in spec.perturbed_fields}`` to
        tolerance.models.batch.make_batch.
    """
    return columns_from_uniforms(spec, uniforms(spec, start, stop), np.arange(start, stop, dtype=np.int64))


def columns_from_uniforms(spec: CampaignSpec, u: np.ndarray, sample_id: np.ndarray) -> dict[str, np.ndarray]:
    """The sampled columns (as `sample_columns`) of design points `u`, shape (n, n_dimensions),
    after the copula and in (0, 1), with ids `sample_id` (n,): each tolerance's draw (its inverse CDF)."""
    columns: dict[str, np.ndarray] = {SAMPLE_ID: np.asarray(sample_id, dtype=np.int64)}
    i = 0
    for key, dist in spec.tolerances.items():
        k = len(dist.uniform_labels(key))
        columns |= dist.draw(key, u[:, i : i + k])
        i += k
    return columns
