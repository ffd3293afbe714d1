"""Diversity (clips for different music) and multimodality (clips for the same music
with different noise): mean pairwise Euclidean distances between feature vectors.
Best is close to the real data's value, not the largest."""

import numpy as np

from ..errors import DanceError


def mean_pairwise_distance(features):
    x = np.asarray(features, dtype=np.float64)
    if x.ndim != 2 or len(x) < 2:
        raise DanceError(f"diversity needs at least 2 feature vectors, got shape {x.shape}")
    sq = np.sum(x * x, axis=1)
    d2 = np.clip(sq[:, None] + sq[None, :] - 2.0 * x @ x.T, 0.0, None)
    iu = np.triu_indices(len(x), k=1)
    return float(np.mean(np.sqrt(d2[iu])))


def diversity(features):
    """Mean distance over all pairs of clips."""
    return mean_pairwise_distance(features)


def multimodality(groups):
    """`groups`: a list of (n_i, dims) arrays, each the clips made for one piece of
    music with different seeds; mean over groups (n_i >= 2) of their mean pairwise
    distance."""
    values = [mean_pairwise_distance(g) for g in groups if len(g) >= 2]
    if not values:
        raise DanceError("multimodality needs at least one piece of music with 2 or more generated dances "
                         "(generate the same song with several --seed values)")
    return float(np.mean(values))
