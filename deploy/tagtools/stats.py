"""The statistics of a study: paired intervals, the verdict rule, curves' bands."""
import numpy as np
from scipy import stats

TAIL_SHARE = 0.2  # "end of training": the last 20 % of a run's episodes


def t_quantile_975(n):
    """Two-sided 95% Student-t quantile for n samples (n - 1 degrees of freedom)."""
    if n < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, n - 1))


def paired_difference(a, b):
    """Mean of a[key] - b[key] over the keys both have (seeds, or (seed, episode)),
    with its 95 % Student-t confidence half-width: (mean, half, n)."""
    keys = sorted(set(a) & set(b))
    d = np.array([a[k] - b[k] for k in keys], dtype=float)
    if len(d) == 0:
        return float("nan"), float("nan"), 0
    half = t_quantile_975(len(d)) * d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else float("nan")
    return float(d.mean()), float(half), len(d)


def interval_verdict(mean, half, claim_sign):
    """'agrees' when the 95 % interval lies wholly on the claimed side of 0
    (claim_sign +1: a > b claimed; -1: a < b), 'disagrees' when it lies wholly
    on the other side, otherwise 'inconclusive'."""
    if not np.isfinite(half):
        return "inconclusive"
    lo, hi = mean - half, mean + half
    if claim_sign > 0:
        return "agrees" if lo > 0 else ("**disagrees**" if hi < 0 else "inconclusive")
    return "agrees" if hi < 0 else ("**disagrees**" if lo > 0 else "inconclusive")


def smooth(x, window):
    """Trailing moving average (the first values average what there is)."""
    if window <= 1:
        return np.asarray(x, dtype=float)
    c = np.cumsum(np.insert(np.asarray(x, dtype=float), 0, 0.0))
    out = np.empty(len(x))
    for i in range(len(x)):
        lo = max(0, i + 1 - window)
        out[i] = (c[i + 1] - c[lo]) / (i + 1 - lo)
    return out


def mean_and_ci(series_by_seed):
    """Per-index mean and 95% CI half-width over seeds (arrays cut to the shortest)."""
    arrays = [np.asarray(s, dtype=float) for s in series_by_seed]
    n = min(len(a) for a in arrays)
    stack = np.vstack([a[:n] for a in arrays])
    mean = stack.mean(axis=0)
    if stack.shape[0] < 2:
        return mean, np.zeros(n)
    half = t_quantile_975(stack.shape[0]) * stack.std(axis=0, ddof=1) / np.sqrt(stack.shape[0])
    return mean, half


def tail_mean(x):
    """The mean over the last 20 % of a series (at least its last value)."""
    x = np.asarray(x, dtype=float)
    return float(np.mean(x[-max(1, int(round(len(x) * TAIL_SHARE))):]))


def seed_means(per_episode):
    """{seed: mean} of {(seed, episode): value}."""
    by = {}
    for (seed, _), v in per_episode.items():
        by.setdefault(seed, []).append(v)
    return {s: float(np.mean(v)) for s, v in by.items()}


def level(values, scale=1.0, digits=3):
    """The mean of `values` x scale as text, 'n/a' for none."""
    v = np.array(list(values), dtype=float) * scale
    return f"{v.mean():.{digits}f}" if len(v) else "n/a"


# Aggregates over runs and tasks as rliable defines them (Agarwal et al.,
# "Deep RL at the Edge of the Statistical Precipice", 2021): a score matrix
# is [runs, tasks]; intervals come from a stratified bootstrap (runs
# resampled with replacement within each task).

def iqm(scores):
    """The interquartile mean: the mean of the middle 50 % of all scores."""
    return float(stats.trim_mean(np.asarray(scores, dtype=float).ravel(), 0.25))


def _resampled(matrix, rng):
    """One stratified bootstrap sample of a [runs, tasks] matrix."""
    runs, tasks = matrix.shape
    idx = rng.integers(0, runs, size=(runs, tasks))
    return matrix[idx, np.arange(tasks)[None, :]]


def iqm_interval(matrix, reps=2000, seed=0):
    """(IQM, low, high) of a [runs, tasks] score matrix, 95 % percentile
    interval of the stratified bootstrap."""
    m = np.asarray(matrix, dtype=float)
    rng = np.random.default_rng(seed)
    boot = [iqm(_resampled(m, rng)) for _ in range(reps)]
    return iqm(m), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def probability_of_improvement(x, y):
    """P(X > Y) of two [runs, tasks] matrices (runs may differ in number):
    per task the probability that a run of X scores above a run of Y (ties
    count a half; the Mann-Whitney U statistic over n m), averaged over tasks."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    per_task = []
    for t in range(x.shape[1]):
        a, b = x[:, t][:, None], y[:, t][None, :]
        per_task.append(float(np.mean((a > b) + 0.5 * (a == b))))
    return float(np.mean(per_task))


def probability_of_improvement_interval(x, y, reps=2000, seed=0):
    """(P(X > Y), low, high), 95 % percentile interval of the stratified
    bootstrap of both matrices."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    rng = np.random.default_rng(seed)
    boot = [probability_of_improvement(_resampled(x, rng), _resampled(y, rng)) for _ in range(reps)]
    return (probability_of_improvement(x, y), float(np.percentile(boot, 2.5)),
            float(np.percentile(boot, 97.5)))
