"""An independent style classifier of real motion: a linear model (multinomial logistic
regression) on limb-orientation histograms and kinetic features of a 64-frame window.

"Independent" because it shares nothing with the networks that shape or judge the
generator: not the training-time style judge (a temporal CNN), not the evaluation's
ST-GCN. A generator that fools those two by some artefact of their architecture still
has to get the gross shape of the dance right here: how often each limb points which
way, and how fast and how hard each joint moves. numpy only.

Features per window (body units, y up): for each of LIMB_BONES, a soft histogram of the
bone's image-plane angle over the frames (ANGLE_BINS bins, linear interpolation between
neighbouring bins), plus the log of each joint's kinetic features (horizontal and
vertical kinetic energy, mean acceleration: core.metrics.kinetic). Left-right mirrored
copies of the training windows are added, so the model does not learn which side a
style's dancer favoured."""

import numpy as np

from ..skeleton import JOINT_INDEX as J
from ..skeleton import MIRROR
from .kinetic import kinetic_features

LIMB_BONES = (  # (from, to)
    ("RShoulder", "RElbow"), ("RElbow", "RWrist"), ("LShoulder", "LElbow"), ("LElbow", "LWrist"),
    ("RHip", "RKnee"), ("RKnee", "RAnkle"), ("LHip", "LKnee"), ("LKnee", "LAnkle"),
    ("MidHip", "Neck"), ("Neck", "Nose"), ("RShoulder", "LShoulder"), ("RHip", "LHip"),
    ("RAnkle", "RBigToe"), ("LAnkle", "LBigToe"),
)
ANGLE_BINS = 8
L2 = 1e-2
STEPS = 400
LEARNING_RATE = 0.5


def orientation_histograms(window):
    """(T, 25, 2) -> (len(LIMB_BONES) * ANGLE_BINS,) soft angle histograms, each summing to 1."""
    a = np.array([J[f] for f, _ in LIMB_BONES])
    b = np.array([J[t] for _, t in LIMB_BONES])
    d = window[:, b] - window[:, a]  # (T, bones, 2)
    angle = np.mod(np.arctan2(d[..., 1], d[..., 0]), 2 * np.pi) / (2 * np.pi) * ANGLE_BINS
    lo = np.floor(angle).astype(np.int64) % ANGLE_BINS
    frac = angle - np.floor(angle)
    hist = np.zeros((len(LIMB_BONES), ANGLE_BINS))
    bones = np.broadcast_to(np.arange(len(LIMB_BONES)), lo.shape)
    np.add.at(hist, (bones, lo), 1.0 - frac)
    np.add.at(hist, (bones, (lo + 1) % ANGLE_BINS), frac)
    return (hist / len(window)).ravel()


def window_features(window, fps):
    window = np.asarray(window, dtype=np.float64)
    return np.concatenate([orientation_histograms(window), np.log(kinetic_features(window, fps) + 1e-6)])


def mirror_windows(windows):
    """Left-right mirror (x -> -x, left and right joints swapped) of (M, T, 25, 2) windows."""
    out = np.asarray(windows, dtype=np.float64)[:, :, list(MIRROR)].copy()
    out[..., 0] *= -1.0
    return out


def _softmax(z):
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


class LinearStyleClassifier:
    """Multinomial logistic regression with L2, trained by full-batch gradient descent with
    class-balanced weights on standardised features. Deterministic (no random draws)."""

    def __init__(self, num_styles, fps):
        self.num_styles = num_styles
        self.fps = float(fps)

    def features(self, windows):
        return np.stack([window_features(w, self.fps) for w in windows])

    def fit(self, windows, styles, mirror=True):
        styles = np.asarray(styles, dtype=np.int64)
        x = self.features(windows)
        if mirror:
            x = np.concatenate([x, self.features(mirror_windows(windows))])
            styles = np.concatenate([styles, styles])
        self.mean = x.mean(axis=0)
        self.std = np.where(x.std(axis=0) > 1e-9, x.std(axis=0), 1.0)
        x = (x - self.mean) / self.std
        counts = np.bincount(styles, minlength=self.num_styles).astype(np.float64)
        weight = (len(styles) / (self.num_styles * np.maximum(counts, 1.0)))[styles]
        weight /= weight.sum()
        onehot = np.eye(self.num_styles)[styles]
        self.w = np.zeros((x.shape[1], self.num_styles))
        self.b = np.zeros(self.num_styles)
        for _ in range(STEPS):
            p = _softmax(x @ self.w + self.b)
            g = (p - onehot) * weight[:, None]
            self.w -= LEARNING_RATE * (x.T @ g + L2 * self.w)
            self.b -= LEARNING_RATE * g.sum(axis=0)
        return self

    def predict(self, windows):
        x = (self.features(windows) - self.mean) / self.std
        return np.argmax(x @ self.w + self.b, axis=1)


def recall_per_style(predicted, styles, style_names):
    """{style name: share of its windows called that style} for the styles present."""
    predicted, styles = np.asarray(predicted), np.asarray(styles)
    return {name: float(np.mean(predicted[styles == s] == s)) for s, name in enumerate(style_names)
            if np.any(styles == s)}
