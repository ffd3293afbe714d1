"""Numpy inference of the Generator from an exported `.npz` (no torch: this is what
runs inside Blender). Layout inside is (time, nodes, channels) for one sequence; the
math mirrors core/motion/models.py in eval mode (dropout off, BatchNorm running statistics).

A long song runs in chunks of latent steps with a margin wider than the network's
temporal reach, so memory stays bounded and the output equals a single pass.
"""

import numpy as np

from ..errors import DanceError
from ..weights import check_shapes, load_weights
from .graph import K_PARTITIONS, LEVELS, sampling_mask

KIND = "generator"
SUPPORTED_VERSIONS = (1, 2, 3)  # 2 adds per-node biases, 3 per-node up-sampling gains (core/motion/models.py)
FRAMES_PER_STEP = 16
LEAKY_SLOPE = 0.01
BN_EPS = 1e-5
CHUNK_STEPS = 256
CHUNK_MARGIN = 2  # latent steps; the generator's temporal reach is under one step


def scaled(channels, width):
    return max(1, int(round(channels * width)))


def generator_plan(width):
    """The layer sequence of core.motion.models.Generator: (op, name, *args)."""
    c = lambda n: scaled(n, width)  # noqa: E731
    return [
        ("block", "block1", c(512) + c(512), c(512), 1, 1, True),
        ("graph", "up1_3", 1, 3, c(512)),
        ("block", "block2", c(512), c(256), 3, 1, True),
        ("tup", "tup1", c(256)),
        ("block", "block3", c(256), c(128), 3, 1, True),
        ("tup", "tup2", c(128)),
        ("graph", "up3_11", 3, 11, c(128)),
        ("block", "block4", c(128), c(64), 11, 3, True),
        ("tup", "tup3", c(64)),
        ("block", "block5", c(64), c(32), 11, 3, True),
        ("tup", "tup4", c(32)),
        ("graph", "up11_25", 11, 25, c(32)),
        ("block", "block6", c(32), c(16), 25, 7, True),
        ("block", "out", c(16), 2, 25, 7, False),
    ]


def _bn_shapes(prefix, channels):
    return {f"{prefix}.{k}": (channels,) for k in ("weight", "bias", "running_mean", "running_var")}


def expected_shapes(width, num_styles, version=SUPPORTED_VERSIONS[-1], style_norms=False):
    shapes = {"style_embedding.weight": (num_styles, scaled(512, width))}
    for op in generator_plan(width):
        kind, name = op[0], op[1]
        if kind == "block":
            _, _, c_in, c_out, nodes, kt, _ = op
            if version >= 2:
                shapes[f"{name}.node_bias"] = (1, c_out, 1, nodes)
            if style_norms:  # a gain and a bias per style after bn1, bn2 (and the residual's batch norm)
                norms = 2 if c_in == c_out else 3
                shapes[f"{name}.style_gain"] = shapes[f"{name}.style_bias"] = (norms, num_styles, c_out)
            shapes[f"{name}.gcn.weight"] = (c_out * K_PARTITIONS, c_in, 1, 1)
            shapes[f"{name}.gcn.bias"] = (c_out * K_PARTITIONS,)
            shapes.update(_bn_shapes(f"{name}.bn1", c_out))
            shapes[f"{name}.tcn.weight"] = (c_out, c_out, kt, 1)
            shapes[f"{name}.tcn.bias"] = (c_out,)
            shapes.update(_bn_shapes(f"{name}.bn2", c_out))
            if c_in != c_out:
                shapes[f"{name}.residual.0.weight"] = (c_out, c_in, 1, 1)
                shapes[f"{name}.residual.0.bias"] = (c_out,)
                shapes.update(_bn_shapes(f"{name}.residual.1", c_out))
        elif kind == "graph":
            _, _, v_in, v_out, ch = op
            shapes[f"{name}.weight"] = (2, v_out, v_in)
            if version >= 3:
                shapes[f"{name}.node_gain"] = (1, ch, 1, v_out)
        elif kind == "tup":
            _, _, ch = op
            shapes[f"{name}.weight"] = (ch, ch, 2, 1)
            shapes[f"{name}.bias"] = (ch,)
    return shapes


def _matmul(x, w):
    """(T, V, C_in) @ (C_in, C_out) as one 2-D product (3-D matmul loops over T)."""
    return (x.reshape(-1, x.shape[-1]) @ w).reshape(x.shape[:-1] + (w.shape[1],))


def _leaky(x):
    return np.where(x > 0, x, x * np.float32(LEAKY_SLOPE))


EQUALISER_PREFIX = "equaliser."  # every equaliser array's name starts so


def equaliser_array(part):
    """The weights-file array holding an equaliser curve's taps (core.motion.equaliser.PARTS)."""
    return f"{EQUALISER_PREFIX}taps" if part == "driven" else f"{EQUALISER_PREFIX}{part}_taps"


class GeneratorRuntime:
    """An exported generator, ready to turn latent noise + per-step styles into poses."""

    def __init__(self, arrays, meta, path="<memory>"):
        self.path = path
        self.meta = meta
        try:
            self.style_names = list(meta["style_names"])
            self.fps = float(meta["fps"])
            self.width = float(meta["width"])
        except KeyError as exc:
            raise DanceError(f"{path}: generator metadata lacks {exc}") from None
        self.noise_channels = scaled(512, self.width)
        self.version = int(meta.get("architecture_version", 1))
        self.style_norms = bool(meta.get("style_norms", False))
        shapes = expected_shapes(self.width, len(self.style_names), self.version, self.style_norms)
        filter_meta = meta.get("output_filter")
        if filter_meta:
            shapes["output_filter.taps"] = (len(self.style_names), int(filter_meta["taps"]))
        equaliser_meta = meta.get("equaliser")
        parts = set(equaliser_meta.get("parts", ("driven",))) if equaliser_meta else set()
        for part in sorted(parts):
            shapes[equaliser_array(part)] = (len(self.style_names), int(equaliser_meta["taps"]))
        check_shapes(path, arrays, shapes)
        self.p = {k: np.asarray(v, dtype=np.float32) for k, v in arrays.items()}
        # the fixed low-pass the model was trained through (core.motion.output_filter), or None
        self.filter_taps = self.p.get("output_filter.taps") if filter_meta else None
        # the joint-angle band gains fitted to this model's dances (core.motion.equaliser), or None
        self.equaliser_taps = self.p.get("equaliser.taps") if equaliser_meta else None
        # its cut-only curve for the other angles and the bone lengths (later fits), or None
        self.equaliser_rest_taps = self.p.get("equaliser.rest_taps") if "rest" in parts else None
        # its own curve for the mid-hip path (later fits; before, the first curve filtered it), or None
        self.equaliser_root_taps = self.p.get("equaliser.root_taps") if "root" in parts else None
        self.plan = generator_plan(self.width)
        self._partitions = {v: LEVELS[v].partitions() for v in (1, 3, 11, 25)}
        self._prepare()

    @classmethod
    def load(cls, path):
        arrays, meta = load_weights(path, KIND, SUPPORTED_VERSIONS)
        return cls(arrays, meta, path=str(path))

    def _prepare(self):
        """Fold each BatchNorm into a scale and shift, and each graph-sampling weight
        into one (V_out, V_in) matrix, once."""
        p = self.p
        self._bn = {}
        self._graph = {}
        self._node_bias = {}
        self._node_gain = {}
        self._mat = {}  # contiguous (in, out) matrices: BLAS needs unit strides to be fast
        contiguous = np.ascontiguousarray
        for op in self.plan:
            kind, name = op[0], op[1]
            if kind == "block":
                if self.version >= 2:
                    self._node_bias[name] = contiguous(p[f"{name}.node_bias"][0, :, 0, :].T)  # (V, C)
                self._mat[f"{name}.gcn"] = contiguous(p[f"{name}.gcn.weight"][:, :, 0, 0].T)
                tcn = p[f"{name}.tcn.weight"][:, :, :, 0]
                self._mat[f"{name}.tcn"] = [contiguous(tcn[:, :, k].T) for k in range(tcn.shape[2])]
                if op[2] != op[3]:
                    self._mat[f"{name}.residual"] = contiguous(p[f"{name}.residual.0.weight"][:, :, 0, 0].T)
                prefixes = [f"{name}.bn1", f"{name}.bn2"]
                if op[2] != op[3]:
                    prefixes.append(f"{name}.residual.1")
                for bn in prefixes:
                    scale = p[f"{bn}.weight"] / np.sqrt(p[f"{bn}.running_var"] + BN_EPS)
                    self._bn[bn] = (scale, p[f"{bn}.bias"] - p[f"{bn}.running_mean"] * scale)
            elif kind == "tup":
                w = p[f"{name}.weight"][:, :, :, 0]  # (in, out, 2)
                self._mat[name] = [contiguous(w[:, :, 0]), contiguous(w[:, :, 1])]
            elif kind == "graph":
                _, _, v_in, v_out, _ = op
                if self.version >= 3:
                    self._node_gain[name] = contiguous(p[f"{name}.node_gain"][0, :, 0, :].T)  # (V, C)
                if v_out > v_in:
                    mask = sampling_mask(v_out, v_in)
                else:
                    mask = sampling_mask(v_in, v_out).transpose(0, 2, 1)
                self._graph[name] = (p[f"{name}.weight"] * mask).sum(axis=0)

    def _batchnorm(self, x, name, styles=None, norm=0):
        """x (T, V, C); with style norms, `styles` (T,) picks each frame's gain and bias."""
        scale, shift = self._bn[name]
        if self.style_norms:
            block = name.split(".")[0]
            gain = self.p[f"{block}.style_gain"][norm][styles][:, None, :]  # (T, 1, C)
            bias = self.p[f"{block}.style_bias"][norm][styles][:, None, :]
            return x * (scale * gain) + (shift * gain + bias)
        return x * scale + shift

    def _block(self, x, name, c_in, c_out, nodes, kt, final_activation, styles=None):
        p = self.p
        t, v, _ = x.shape
        y = _matmul(x, self._mat[f"{name}.gcn"]) + p[f"{name}.gcn.bias"]
        y = y.reshape(t, v, K_PARTITIONS, c_out)
        y = np.einsum("tjkc,kij->tic", y, self._partitions[nodes], optimize=True)
        if self.version >= 2:
            y = y + self._node_bias[name]
        y = _leaky(self._batchnorm(y, f"{name}.bn1", styles, 0))
        pad = (kt - 1) // 2
        if pad:
            y = np.concatenate([np.zeros((pad, v, c_out), y.dtype), y, np.zeros((pad, v, c_out), y.dtype)])
        z = p[f"{name}.tcn.bias"] + sum(_matmul(y[k:k + t], w) for k, w in enumerate(self._mat[f"{name}.tcn"]))
        z = self._batchnorm(z, f"{name}.bn2", styles, 1)
        if c_in == c_out:
            res = x
        else:
            res = _matmul(x, self._mat[f"{name}.residual"]) + p[f"{name}.residual.0.bias"]
            res = self._batchnorm(res, f"{name}.residual.1", styles, 2)
        z = z + res
        return _leaky(z) if final_activation else z

    def _temporal_up(self, x, name):
        even, odd = self._mat[name]
        b = self.p[f"{name}.bias"]
        t, v, _ = x.shape
        out = np.empty((t, 2, v, even.shape[1]), dtype=np.float32)
        out[:, 0] = _matmul(x, even) + b
        out[:, 1] = _matmul(x, odd) + b
        out = out.reshape(2 * t, v, even.shape[1])
        return out

    def _forward_all(self, noise, step_styles):
        emb = self.p["style_embedding.weight"][step_styles]  # (T, E)
        x = np.concatenate([noise.T, emb], axis=1)[:, None, :].astype(np.float32)  # (T, 1, C)
        styles = step_styles  # each row's style at the current frame rate
        for op in self.plan:
            kind, name = op[0], op[1]
            if kind == "block":
                x = self._block(x, *op[1:], styles=styles)
            elif kind == "graph":
                x = np.einsum("tjc,ij->tic", x, self._graph[name], optimize=True)
                if self.version >= 3:
                    x = x * self._node_gain[name]
            else:
                x = self._temporal_up(x, name)
                styles = np.repeat(styles, 2)
        return x  # (16T, 25, 2)

    def forward(self, noise, step_styles, chunk_steps=CHUNK_STEPS):
        """noise (C_noise, T), step_styles (T,) ints -> poses (16T, 25, 2) float32 in the
        model's training normalisation."""
        noise = np.asarray(noise, dtype=np.float32)
        step_styles = np.asarray(step_styles, dtype=np.int64)
        if noise.ndim != 2 or noise.shape[0] != self.noise_channels:
            raise ValueError(f"noise must be ({self.noise_channels}, T), got {noise.shape}")
        t = noise.shape[1]
        if step_styles.shape != (t,):
            raise ValueError(f"need one style per latent step: {t}, got {step_styles.shape}")
        if step_styles.min() < 0 or step_styles.max() >= len(self.style_names):
            raise ValueError("style id out of range")
        if t <= chunk_steps:
            return self._forward_all(noise, step_styles)
        out = np.empty((FRAMES_PER_STEP * t, 25, 2), dtype=np.float32)
        for start in range(0, t, chunk_steps):
            end = min(t, start + chunk_steps)
            lo, hi = max(0, start - CHUNK_MARGIN), min(t, end + CHUNK_MARGIN)
            piece = self._forward_all(noise[:, lo:hi], step_styles[lo:hi])
            skip = (start - lo) * FRAMES_PER_STEP
            out[start * FRAMES_PER_STEP:end * FRAMES_PER_STEP] = piece[skip:skip + (end - start) * FRAMES_PER_STEP]
        return out
