"""OpenPose BODY_25: joint names, kinematic parents, edges, left/right mirror pairs."""

JOINT_NAMES = (
    "Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist",
    "MidHip", "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye",
    "LEye", "REar", "LEar", "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel",
)
NUM_JOINTS = 25
JOINT_INDEX = {name: i for i, name in enumerate(JOINT_NAMES)}

NOSE, NECK, MID_HIP = 0, 1, 8
CENTER_JOINT = NECK  # the graph centre used for the spatial partitions

# Parent of each joint in the tree rooted at the neck (OpenPose's own edge order); -1 for the root.
PARENTS = (
    1, -1, 1, 2, 3, 1, 5, 6,
    1, 8, 9, 10, 8, 12, 13, 0,
    0, 15, 16, 14, 19, 14, 11, 22, 11,
)
EDGES = tuple((p, c) for c, p in enumerate(PARENTS) if p >= 0)

# Same joint on the other side of the body (itself for joints on the midline).
MIRROR = (
    0, 1, 5, 6, 7, 2, 3, 4,
    8, 12, 13, 14, 9, 10, 11, 16,
    15, 18, 17, 22, 23, 24, 19, 20, 21,
)

# Limb chains (root to tip) used by augmentation and lifting.
LIMBS = {
    "right_arm": (2, 3, 4),
    "left_arm": (5, 6, 7),
    "right_leg": (9, 10, 11),
    "left_leg": (12, 13, 14),
}
FEET = {"left": (14, 19, 20, 21), "right": (11, 22, 23, 24)}


def children(joint):
    return [c for c, p in enumerate(PARENTS) if p == joint]
