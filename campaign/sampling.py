"""Points in the unit hypercube: random, Latin hypercube, Sobol/Saltelli.

``unit_samples(sampler, n, d, seed)`` returns an array of shape (rows, d):
rows = n for random and lhs, n (d + 2) for sobol (Saltelli's design for first-
order and total indices, SALib's ``sobol.sample`` with ``calc_second_order``
off; n should be a power of 2). Each row is one flight.
"""

from __future__ import annotations

import numpy as np

SAMPLERS = ("random", "lhs", "sobol")


def rows_for(sampler: str, n: int, d: int) -> int:
    return n * (d + 2) if sampler == "sobol" else n


def latin_hypercube(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """One point in each of the n equal strata of every coordinate, strata paired at random (McKay 1979)."""
    strata = np.stack([rng.permutation(n) for _ in range(d)], axis=1) if d else np.zeros((n, 0))
    return (strata + rng.random((n, d))) / n


def saltelli_problem(d: int) -> dict:
    return {"num_vars": d, "names": [f"u{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}


def unit_samples(sampler: str, n: int, d: int, seed: int) -> np.ndarray:
    if sampler not in SAMPLERS:
        raise ValueError(f"sampler {sampler!r} is not one of {'|'.join(SAMPLERS)}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, SAMPLERS.index(sampler)]))
    if sampler == "random":
        return rng.random((n, d))
    if sampler == "lhs":
        return latin_hypercube(n, d, rng)
    if d == 0:
        return np.zeros((n * 2, 0))
    from SALib.sample import sobol

    return np.asarray(sobol.sample(saltelli_problem(d), n, calc_second_order=False, scramble=True, seed=seed))


def sobol_indices(y: np.ndarray, d: int, seed: int, conf_level: float = 0.95) -> dict:
    """First-order S1 and total ST indices with confidence half-widths, from a Saltelli-ordered output."""
    from SALib.analyze import sobol

    res = sobol.analyze(saltelli_problem(d), np.asarray(y, dtype=float), calc_second_order=False,
                        conf_level=conf_level, seed=seed)
    return {key: [float(x) for x in res[key]] for key in ("S1", "S1_conf", "ST", "ST_conf")}
