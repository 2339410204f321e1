"""Statistics over training seeds, the attribution study's
(docs/results/attribution-2026-12-25/PROTOCOL.md, "Tests").

A training seed is the unit of replication: everything measured on one
seed's policy (its evaluation tasks and episodes) is one draw, so a
bootstrap resamples seeds, never a seed's tasks apart. Within an arm the
learners share seed numbers and evaluation episodes: the comparison is
paired (one draw of seed indices for both sides, a sign flip of each
seed's difference). Across arms or fleet sizes the runs share nothing:
each side is resampled on its own, and the test permutes the seeds'
values between the two sides.

Intervals are percentile bootstrap intervals. p-values are exact
randomisation tests, not bootstrap shares: with 5 seeds of one sign a
bootstrap share is 2 / (REPS + 1), while the exact sign-flip test's is
2 / 2^5 = 0.0625, the smallest that 5 seeds can honestly give.

    d = paired(a, b)                 # {seed: value} each; d.mean, d.interval(), d.p
    d = independent(a, b)            # two arms: a and b may be per-seed differences
    holm([p, ...]), benjamini_hochberg([p, ...])
"""
import itertools
import math

import numpy as np

REPS = 20000
SMALLEST_EFFECT = 0.03  # coverage: the protocol's smallest effect that matters


class Bootstrap:
    """A difference, its bootstrap distribution and its test's p-value."""

    def __init__(self, mean, samples, n, p):
        self.mean, self.samples, self.n, self.p = float(mean), np.asarray(samples, dtype=float), n, p

    def interval(self, level=0.95):
        """Percentile interval (low, high)."""
        tail = (1.0 - level) / 2.0
        return (float(np.quantile(self.samples, tail)), float(np.quantile(self.samples, 1 - tail)))


def _at_least(stats, observed):
    """Share of `stats` whose size reaches the observed one (float-tolerant)."""
    return np.abs(stats) >= abs(observed) - 1e-12 * max(1.0, abs(observed))


def sign_flip_p(d, reps=REPS, seed=0):
    """Two-sided p of the paired differences `d` under the null that each
    seed's difference is as likely negative: the share of sign flips whose
    mean is at least as far from 0; every flip when there are at most
    2^16, else `reps` random ones with the +1 correction."""
    d = np.asarray(d, dtype=float)
    n = len(d)
    if n <= 16:
        signs = np.array(list(itertools.product((1.0, -1.0), repeat=n)))
        return float(np.mean(_at_least((signs * d).mean(axis=1), d.mean())))
    signs = np.random.default_rng(seed).choice((1.0, -1.0), size=(reps, n))
    return float((np.sum(_at_least((signs * d).mean(axis=1), d.mean())) + 1) / (reps + 1))


def permutation_p(x, y, reps=REPS, seed=0):
    """Two-sided p of mean(x) - mean(y) under the null that the values are
    exchangeable between the sides: every split when there are at most
    `reps`, else `reps` random ones with the +1 correction."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    pool, n = np.concatenate([x, y]), len(x)
    observed = x.mean() - y.mean()
    if math.comb(len(pool), n) <= reps:
        total = pool.sum()
        stats = [pool[list(c)].sum() / n - (total - pool[list(c)].sum()) / len(y)
                 for c in itertools.combinations(range(len(pool)), n)]
        return float(np.mean(_at_least(np.array(stats), observed)))
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(reps):
        perm = rng.permutation(pool)
        hits += bool(_at_least(np.array([perm[:n].mean() - perm[n:].mean()]), observed)[0])
    return float((hits + 1) / (reps + 1))


def _common(a, b):
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 2:
        raise ValueError(f"a paired comparison needs at least 2 common seeds, has {len(seeds)}")
    return seeds


def paired(a, b, reps=REPS, seed=0):
    """mean(a - b) over the seeds both have, resampling seed indices once
    for both sides; p by the sign-flip test."""
    seeds = _common(a, b)
    d = np.array([a[s] - b[s] for s in seeds], dtype=float)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(d), size=(reps, len(d)))
    return Bootstrap(d.mean(), d[idx].mean(axis=1), len(d), sign_flip_p(d, reps, seed))


def differences(a, b):
    """{seed: a - b} over the seeds both have (one arm's paired differences,
    to compare with another arm's by `independent`)."""
    return {s: a[s] - b[s] for s in _common(a, b)}


def independent(a, b, reps=REPS, seed=0):
    """mean(a) - mean(b), each side's seeds resampled on their own; p by
    the permutation test."""
    x, y = np.array(list(a.values()), dtype=float), np.array(list(b.values()), dtype=float)
    if len(x) < 2 or len(y) < 2:
        raise ValueError(f"an independent comparison needs at least 2 seeds a side, has "
                         f"{len(x)} and {len(y)}")
    rng = np.random.default_rng(seed)
    bx = x[rng.integers(0, len(x), size=(reps, len(x)))].mean(axis=1)
    by = y[rng.integers(0, len(y), size=(reps, len(y)))].mean(axis=1)
    return Bootstrap(x.mean() - y.mean(), bx - by, min(len(x), len(y)),
                     permutation_p(x, y, reps, seed))


def probability_of_improvement(a, b, reps=REPS, seed=0):
    """P(X > Y) over seed pairs (ties a half) of {seed: value} a and b, and
    its bootstrap over seeds of each side: (p, low, high)."""
    x, y = np.array(list(a.values()), dtype=float), np.array(list(b.values()), dtype=float)

    def p(xs, ys):
        return float(np.mean((xs[:, None] > ys[None, :]) + 0.5 * (xs[:, None] == ys[None, :])))

    rng = np.random.default_rng(seed)
    boot = [p(x[rng.integers(0, len(x), len(x))], y[rng.integers(0, len(y), len(y))])
            for _ in range(min(reps, 5000))]
    return p(x, y), float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))


def holm(pvalues):
    """Holm's step-down adjusted p-values, in the input's order."""
    p = np.asarray(pvalues, dtype=float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, (m - rank) * p[i])
        adjusted[i] = min(1.0, running)
    return adjusted.tolist()


def benjamini_hochberg(pvalues):
    """Benjamini-Hochberg adjusted p-values (q-values), in the input's order."""
    p = np.asarray(pvalues, dtype=float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 1.0
    for rank in range(m - 1, -1, -1):
        i = order[rank]
        running = min(running, p[i] * m / (rank + 1))
        adjusted[i] = running
    return adjusted.tolist()


def verdict(mean, adjusted_p, adjusted_interval, alpha=0.05, smallest=SMALLEST_EFFECT):
    """The protocol's rule: supported / contradicted when the corrected p is
    below alpha (by the sign of the difference); no effect that matters when
    the corrected interval lies within (-smallest, +smallest); else inconclusive."""
    if adjusted_p < alpha:
        return "supported" if mean > 0 else "contradicted"
    lo, hi = adjusted_interval
    if -smallest < lo and hi < smallest:
        return "no effect that matters"
    return "inconclusive"
