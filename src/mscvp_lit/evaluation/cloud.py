"""Point-cloud primitives: chunked nearest-neighbour distances and seeded greedy thinning."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# points per KD-tree query batch: bounds the memory of one query to a few hundred MB
QUERY_CHUNK = 1_000_000


def as_points(points: np.ndarray, name: str) -> np.ndarray:
    """Validate an [N,3] array and return it as contiguous float64."""
    array = np.asarray(points)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name} must be an [N,3] array, got shape {array.shape}")
    array = np.ascontiguousarray(array, dtype=np.float64)
    if not np.isfinite(array).all():
        raise ValueError(f"{name} contains non-finite coordinates")
    return array


def nearest_distances(
    query: np.ndarray, reference: np.ndarray | cKDTree, max_dist: float = np.inf, workers: int = -1
) -> np.ndarray:
    """Distance [N] from each query point to its nearest reference point (inf where >= ``max_dist``,
    or where the reference is empty)."""
    if isinstance(reference, cKDTree):
        tree = reference
    else:
        if len(reference) == 0:
            return np.full(len(query), np.inf)
        tree = cKDTree(reference)
    out = np.empty(len(query), dtype=np.float64)
    for start in range(0, len(query), QUERY_CHUNK):
        stop = min(start + QUERY_CHUNK, len(query))
        out[start:stop], _ = tree.query(
            query[start:stop], k=1, distance_upper_bound=max_dist, workers=workers
        )
    return out


def thin_points(points: np.ndarray, min_dist: float, seed: int = 0, chunk: int = 1_000_000) -> np.ndarray:
    """Boolean keep-mask [N] of a greedy thinning to ``min_dist`` in a seeded random order.

    Semantics of the DTU ``reducePts_haa``: visit the points in a random order; a point that is still kept
    removes every other point within ``min_dist`` (inclusive). The result equals that sequential greedy
    pass exactly; it is computed chunk by chunk of the random order, each chunk by parallel rounds (a point
    is kept once all its earlier neighbours are removed, removed once any earlier neighbour is kept), so
    memory is bounded by the neighbour pairs of one chunk.
    """
    num = len(points)
    if num == 0:
        return np.zeros(0, dtype=bool)
    order = np.random.default_rng(seed).permutation(num)
    rank = np.empty(num, dtype=np.int64)
    rank[order] = np.arange(num)
    tree = cKDTree(points)
    kept = np.zeros(num, dtype=bool)
    for start in range(0, num, chunk):
        members = order[start : start + chunk]  # local index i <-> rank start + i
        size = len(members)
        pairs = cKDTree(points[members]).sparse_distance_matrix(tree, min_dist, output_type="ndarray")
        local = pairs["i"]
        other_rank = rank[pairs["j"]]
        earlier = other_rank < start + local
        local, other_rank, other = local[earlier], other_rank[earlier], pairs["j"][earlier]
        del pairs
        # neighbours from earlier chunks are decided: a kept one removes the member
        from_before = other_rank < start
        undecided = np.ones(size, dtype=bool)
        undecided[local[from_before & kept[other]]] = False
        # edges a -> b inside the chunk, a earlier than b (local indices)
        a, b = other_rank[~from_before] - start, local[~from_before]
        del local, other_rank, other, from_before
        keep_now = np.zeros(size, dtype=bool)
        live = undecided[a] & undecided[b]
        a, b = a[live], b[live]
        while undecided.any():
            # a point with an undecided earlier neighbour has to wait
            blocked = np.zeros(size, dtype=bool)
            blocked[b] = True
            newly_kept = undecided & ~blocked
            keep_now |= newly_kept
            undecided &= ~newly_kept
            undecided[b[newly_kept[a]]] = False
            live = undecided[a] & undecided[b]
            a, b = a[live], b[live]
        kept[members[keep_now]] = True
    return kept
