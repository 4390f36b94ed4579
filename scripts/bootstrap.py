"""The scripts' paired statistics: the 95 % percentile bootstrap interval of the mean of paired
differences (resampling the pairs, 10 000 resamples, seed 1), as eval::pairedDifference computes
it in the library. Imported by paired_rpe.py, accuracy_time.py and traffic.py."""
import numpy as np


def interval(d, resamples=10000, seed=1):
    """(low, high): the 2.5 and 97.5 percentiles of the bootstrapped mean of d."""
    d = np.asarray(d, dtype=float)
    rng = np.random.default_rng(seed)
    means = d[rng.integers(0, len(d), size=(resamples, len(d)))].mean(axis=1)
    return tuple(np.percentile(means, [2.5, 97.5]))
