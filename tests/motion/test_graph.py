import numpy as np
import pytest

from core import skeleton
from core.motion import graph


def test_body25_tree():
    assert len(skeleton.JOINT_NAMES) == 25
    assert len(skeleton.EDGES) == 24
    assert skeleton.PARENTS[skeleton.NECK] == -1
    # the mirror map is an involution and keeps the midline
    mirror = np.array(skeleton.MIRROR)
    assert (mirror[mirror] == np.arange(25)).all()
    for j in (0, 1, 8):
        assert mirror[j] == j
    assert skeleton.JOINT_NAMES[mirror[skeleton.JOINT_INDEX["LHeel"]]] == "RHeel"


@pytest.mark.parametrize("nodes", [25, 11, 3, 1])
def test_partitions_shape_and_normalisation(nodes):
    parts = graph.LEVELS[nodes].partitions()
    assert parts.shape == (3, nodes, nodes)
    # every output node averages over itself and its neighbours
    np.testing.assert_allclose(parts.sum(axis=(0, 2)), 1.0, rtol=1e-6)
    # slice 0 is the node itself only
    assert np.count_nonzero(parts[0] - np.diag(np.diag(parts[0]))) == 0
    adjacency = graph.LEVELS[nodes].adjacency
    assert ((parts[1] + parts[2] > 0) == (adjacency > 0)).all()


def test_partition_direction_is_relative_to_the_neck():
    parts = graph.LEVELS[25].partitions()
    r_elbow, r_shoulder, r_wrist = 3, 2, 4
    assert parts[1, r_elbow, r_shoulder] > 0  # shoulder is closer to the neck
    assert parts[2, r_elbow, r_wrist] > 0  # wrist is farther
    assert parts[1, r_elbow, r_wrist] == 0


def test_coarse_nodes_cover_their_neighbourhoods():
    cover = graph.covered_joints(25, 11)
    assert cover[1] == (0, 1, 2, 5, 8)
    assert cover[3] == (2, 3, 4)
    assert cover[11] == (10, 11, 22, 24)
    assert sorted(set(j for joints in cover.values() for j in joints)) == list(range(25))
    cover3 = graph.covered_joints(11, 3)
    assert set(cover3[11]) == {9, 11, 22}  # right hip, ankle and big toe: the right leg
    assert set(cover3[1]) == {1, 3, 6, 9, 12, 15, 16}
    assert graph.covered_joints(3, 1) == {1: (1, 11, 14)}


@pytest.mark.parametrize("fine,coarse", [(25, 11), (11, 3), (3, 1)])
def test_sampling_masks(fine, coarse):
    mask = graph.sampling_mask(fine, coarse)
    assert mask.shape == (2, fine, coarse)
    assert set(np.unique(mask)) <= {0.0, 1.0}
    assert mask[0].sum() == coarse  # each coarse node is exactly one fine joint
    assert (mask.sum(axis=(0, 2)) > 0).all()  # every fine node is fed by some coarse node
