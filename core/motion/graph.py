"""Skeleton graphs for the GCNs: the pyramid 25 -> 11 -> 3 -> 1, the K=3 spatial
partitions of each level and the 0/1 masks that up/down-sample between levels.

Each coarse node *is* a joint of the finer level and stands for that joint plus its
1-hop neighbours there (method_facts.md, "Skeleton and graph pyramid").
"""

import numpy as np

from ..skeleton import CENTER_JOINT, EDGES, NUM_JOINTS

K_PARTITIONS = 3

# Coarse levels, as BODY_25 joint ids (the representative joint of each node).
LEVEL_11 = (1, 3, 6, 9, 11, 12, 14, 15, 16, 19, 22)
LEVEL_3 = (1, 11, 14)
LEVEL_1 = (1,)

# Edges of the coarse graphs, in BODY_25 joint ids.
EDGES_11 = (
    (1, 3), (1, 6), (1, 9), (1, 12), (1, 15), (1, 16),
    (9, 11), (12, 14), (11, 22), (14, 19),
)
EDGES_3 = ((1, 11), (1, 14))
EDGES_1 = ()


class Level:
    """One graph of the pyramid: its nodes (joint ids), edges, and adjacency."""

    def __init__(self, joints, edges):
        self.joints = tuple(joints)
        self.index = {j: i for i, j in enumerate(self.joints)}
        self.num_nodes = len(self.joints)
        self.edges = tuple((self.index[a], self.index[b]) for a, b in edges)
        adjacency = np.zeros((self.num_nodes, self.num_nodes), dtype=np.int64)
        for a, b in self.edges:
            adjacency[a, b] = adjacency[b, a] = 1
        self.adjacency = adjacency
        self.center = self.index[CENTER_JOINT]

    def hop_distance_to_center(self):
        dist = np.full(self.num_nodes, -1, dtype=np.int64)
        dist[self.center] = 0
        frontier = [self.center]
        while frontier:
            nxt = []
            for node in frontier:
                for other in np.nonzero(self.adjacency[node])[0]:
                    if dist[other] < 0:
                        dist[other] = dist[node] + 1
                        nxt.append(int(other))
            frontier = nxt
        if (dist < 0).any():
            raise ValueError("graph is not connected")
        return dist

    def partitions(self):
        """ST-GCN spatial configuration, max hop 1: (K=3, V, V) with A[k][i, j] the
        weight of node j's feature in node i's output; slice 0 the node itself,
        slice 1 neighbours closer to the centre, slice 2 neighbours farther away.
        Each output node averages over itself and its neighbours: the rows of the
        slices sum to 1 (ST-GCN's A D^-1 in its [input, output] indexing)."""
        v = self.num_nodes
        full = self.adjacency + np.eye(v, dtype=np.int64)
        degree = full.sum(axis=0).astype(np.float64)
        normalised = full / degree[:, None]
        dist = self.hop_distance_to_center()
        parts = np.zeros((K_PARTITIONS, v, v), dtype=np.float64)
        for i in range(v):
            for j in range(v):
                if i == j:
                    parts[0, i, j] = normalised[i, j]
                elif self.adjacency[i, j]:
                    k = 1 if dist[j] < dist[i] else 2
                    parts[k, i, j] = normalised[i, j]
        return parts.astype(np.float32)


LEVELS = {
    25: Level(range(NUM_JOINTS), EDGES),
    11: Level(LEVEL_11, EDGES_11),
    3: Level(LEVEL_3, EDGES_3),
    1: Level(LEVEL_1, EDGES_1),
}


def sampling_mask(fine_nodes, coarse_nodes):
    """(2, V_fine, V_coarse) 0/1 mask: slice 0 marks the coarse node that is the same
    joint as the fine node, slice 1 the coarse nodes that are 1-hop neighbours of it in
    the fine graph. Up-sampling (coarse -> fine) uses it as is, down-sampling its
    transpose (2, V_coarse, V_fine)."""
    fine = LEVELS[fine_nodes]
    coarse = LEVELS[coarse_nodes]
    mask = np.zeros((2, fine.num_nodes, coarse.num_nodes), dtype=np.float32)
    for c, joint in enumerate(coarse.joints):
        f = fine.index[joint]
        mask[0, f, c] = 1.0
        for neighbour in np.nonzero(fine.adjacency[f])[0]:
            mask[1, neighbour, c] = 1.0
    return mask


def covered_joints(fine_nodes, coarse_nodes):
    """For each coarse node, the fine nodes (as joint ids) it aggregates."""
    mask = sampling_mask(fine_nodes, coarse_nodes).sum(axis=0)
    fine = LEVELS[fine_nodes]
    return {
        joint: tuple(fine.joints[i] for i in np.nonzero(mask[:, c])[0])
        for c, joint in enumerate(LEVELS[coarse_nodes].joints)
    }
