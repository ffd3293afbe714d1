"""Music style classifier in numpy: the front ends (window cutting, log-mel statistics
with tempo/meter features, mu-law waveform) and inference of the trained models from a
`.npz` weights file. Blender runs this (no torch, no scipy); training shares the same
feature code so both see identical inputs."""

import numpy as np

from ..errors import DanceError
from ..weights import check_shapes, load_weights
from . import features as af
from . import tempo

KIND = "classifier"
ARCHITECTURE_VERSIONS = (1,)
RATE = af.RATE
DANCE_FPS = 15.0
BLOCK_FRAMES = 64
WINDOW_SECONDS = BLOCK_FRAMES / DANCE_FPS  # one generator block, ~4.27 s
RHYTHM_CONTEXT_SECONDS = 2 * WINDOW_SECONDS  # tempo needs more beats than one window holds
MEL_FPS = RATE / af.HOP
WINDOW_MEL_FRAMES = int(round(WINDOW_SECONDS * MEL_FPS))
WINDOW_SAMPLES = int(round(WINDOW_SECONDS * RATE))
STAT_BANDS = 16
MOD_GROUPS = 4
MOD_EDGES_HZ = np.geomspace(0.5, 12.0, 9)
FRONT_ENDS = ("mel", "soundnet")
MEL_HEADS = ("linear", "mlp", "cnn")

# SoundNet-style 1D CNN: (out channels, kernel, stride, padding, max-pool after)
SOUNDNET_LAYERS = (
    (32, 64, 2, 32, 4),
    (64, 32, 2, 16, 4),
    (128, 16, 2, 8, 4),
    (256, 8, 2, 4, 1),
    (1024, 16, 12, 0, 1),
)
LEAKY_SLOPE = 0.2
BN_EPS = 1e-5
# patch CNN on the normalised log-mel: (out channels, max-pool after)
MEL_CNN_LAYERS = ((16, 2), (32, 2), (32, 2))
PATCH_SCALE = 1.0 / 20.0  # dB -> about unit range


# the statistics vector, in order: name -> length
FEATURE_GROUPS = {
    "shape": STAT_BANDS,  # spectral envelope (level-free)
    "dynamics": STAT_BANDS,  # per-band std over time
    "modulation": MOD_GROUPS * (len(MOD_EDGES_HZ) - 1),
    "flux": MOD_GROUPS,
    "tempo": 4,  # log tempo, pulse clarity, triple score, onset strength
    "rhythm": tempo.RHYTHM_FEATURES - 4,  # onset autocorrelation, beat and fixed lags
    "pattern": tempo.BEAT_PROFILE_POSITIONS,  # onset strength at 8 points inside the beat
}


def n_stat_features():
    return sum(FEATURE_GROUPS.values())


def feature_mask(groups=None):
    """Boolean mask over the statistics vector selecting `groups` (all when None)."""
    groups = list(FEATURE_GROUPS) if groups is None else list(groups)
    unknown = set(groups) - set(FEATURE_GROUPS)
    if unknown:
        raise DanceError(f"unknown classifier feature groups {sorted(unknown)}; known: {', '.join(FEATURE_GROUPS)}")
    return np.concatenate([np.full(n, name in groups) for name, n in FEATURE_GROUPS.items()])


# ---------------------------------------------------------------- windows

def window_spans(duration, window=WINDOW_SECONDS):
    """(start, end) seconds of consecutive windows covering 0..duration (last one short)."""
    n = max(1, int(np.ceil(duration / window - 1e-9)))
    starts = np.arange(n) * window
    ends = np.minimum(starts + window, duration)
    return [(float(s), float(e)) for s, e in zip(starts, ends)]


def _slice_padded(array, start, length):
    """array[start:start+length] along axis 0; a span running past the end is moved back
    (a short last window sees the song's final full window); a song shorter than one
    window is repeated."""
    n = len(array)
    if n == 0:
        return np.zeros((length,) + array.shape[1:], dtype=array.dtype)
    if n < length:
        reps = int(np.ceil(length / n))
        return np.concatenate([array] * reps, axis=0)[:length]
    start = int(min(max(0, start), n - length))
    return array[start:start + length]


def window_rms_db(samples, spans, rate=RATE):
    out = []
    for s, e in spans:
        seg = samples[int(s * rate):max(int(s * rate) + 1, int(e * rate))]
        rms = float(np.sqrt(np.mean(np.square(seg, dtype=np.float64)))) if len(seg) else 0.0
        out.append(20.0 * np.log10(max(rms, 1e-10)))
    return np.array(out)


# ---------------------------------------------------------------- mel front end

class SongAnalysis:
    """Whole-song log-mel and onset envelope, computed once and sliced per window."""

    def __init__(self, samples, rate=RATE):
        if rate != RATE:
            samples = af.resample(samples, rate, RATE)
        self.samples = np.asarray(samples, dtype=np.float32)
        self.duration = len(self.samples) / float(RATE)
        self.logmel = af.log_mel(self.samples)
        self.env, self.env_fps = tempo.onset_envelope(self.samples, RATE)
        self.bpm, _ = tempo.tempo_from_envelope(self.env, self.env_fps)
        self.beat_frames = tempo.track_beats(self.env, self.env_fps, self.bpm)

    def mel_window(self, start):
        return _slice_padded(self.logmel, int(round(start * MEL_FPS)), WINDOW_MEL_FRAMES)

    def env_context(self, start):
        """(onset envelope around the window, beat indices into it or None: songs
        shorter than the context are repeated and their beats re-tracked)."""
        centre = start + WINDOW_SECONDS / 2
        length = int(round(RHYTHM_CONTEXT_SECONDS * self.env_fps))
        first = int(round((centre - RHYTHM_CONTEXT_SECONDS / 2) * self.env_fps))
        if len(self.env) < length:
            return _slice_padded(self.env, first, length), None
        first = int(min(max(0, first), len(self.env) - length))
        beats = self.beat_frames[(self.beat_frames >= first) & (self.beat_frames < first + length)] - first
        return self.env[first:first + length], beats

    def wave_window(self, start):
        return _slice_padded(self.samples, int(round(start * RATE)), WINDOW_SAMPLES)


def _pool_bands(values, n_out=STAT_BANDS):
    return values.reshape(n_out, -1).mean(axis=1)


def mel_stats(logmel_window, env_context, beat_frames=None):
    """Fixed-length description of one window: spectral shape (level-free), per-band
    dynamics, modulation spectrum of 4 band groups, onset flux, tempo/meter/rhythm."""
    band_mean = logmel_window.mean(axis=0)
    shape = _pool_bands(band_mean)
    shape = shape - shape.mean()
    norm = af.normalise_bands(logmel_window)
    dyn = _pool_bands(norm.std(axis=0))
    groups = norm.reshape(len(norm), MOD_GROUPS, -1).mean(axis=2)  # (T, groups)
    spec = np.abs(np.fft.rfft(groups * np.hanning(len(groups))[:, None], axis=0))
    freqs = np.fft.rfftfreq(len(groups), 1.0 / MEL_FPS)
    mod = []
    for lo, hi in zip(MOD_EDGES_HZ[:-1], MOD_EDGES_HZ[1:]):
        sel = (freqs >= lo) & (freqs < hi)
        mod.append(spec[sel].mean(axis=0) if sel.any() else np.zeros(MOD_GROUPS))
    mod = np.log1p(np.stack(mod, axis=1)).ravel()  # (groups * bands)
    flux = np.maximum(0.0, np.diff(logmel_window, axis=0)).reshape(len(logmel_window) - 1, MOD_GROUPS, -1).mean(axis=(0, 2))
    if beat_frames is None:
        bpm, _ = tempo.tempo_from_envelope(env_context, tempo.ENV_FPS)
        beat_frames = tempo.track_beats(env_context, tempo.ENV_FPS, bpm)
    rhythm = tempo.rhythm_features(env_context, tempo.ENV_FPS, beat_frames)
    pattern = tempo.beat_profile(env_context, beat_frames)
    return np.concatenate([shape, dyn, mod, np.log1p(flux), rhythm, pattern]).astype(np.float32)


def mel_inputs(analysis, starts):
    """(stats (n, F), patches (n, 1, N_MELS, T)) for windows starting at `starts` (s)."""
    stats, patches = [], []
    for s in starts:
        win = analysis.mel_window(s)
        stats.append(mel_stats(win, *analysis.env_context(s)))
        patches.append((af.normalise_bands(win).T * PATCH_SCALE)[None])
    return np.stack(stats).astype(np.float32), np.stack(patches).astype(np.float32)


def soundnet_inputs(analysis, starts):
    """(n, 1, WINDOW_SAMPLES) mu-law waveforms."""
    return np.stack([af.mu_law_encode(analysis.wave_window(s))[None] for s in starts]).astype(np.float32)


# ---------------------------------------------------------------- numpy layers

def _batchnorm(x, arrays, name, axis=1):
    shape = [1] * x.ndim
    shape[axis] = -1
    scale = arrays[f"{name}.weight"] / np.sqrt(arrays[f"{name}.running_var"] + BN_EPS)
    shift = arrays[f"{name}.bias"] - arrays[f"{name}.running_mean"] * scale
    return x * scale.reshape(shape) + shift.reshape(shape)


def conv1d(x, weight, bias, stride, padding):
    """x (B, C, L), weight (O, C, K) -> (B, O, L') as one matmul over strided patches."""
    b, c, length = x.shape
    o, _, k = weight.shape
    if padding:
        x = np.pad(x, ((0, 0), (0, 0), (padding, padding)))
    n_out = (x.shape[2] - k) // stride + 1
    s = x.strides
    cols = np.lib.stride_tricks.as_strided(x, (b, n_out, c, k), (s[0], s[2] * stride, s[1], s[2]), writeable=False)
    out = cols.reshape(b * n_out, c * k) @ weight.reshape(o, c * k).T
    out = out.reshape(b, n_out, o).transpose(0, 2, 1)
    return out + bias[None, :, None] if bias is not None else out


def conv2d_same3(x, weight, bias):
    """3x3 convolution, padding 1. x (B, C, H, W), weight (O, C, 3, 3)."""
    b, c, h, w = x.shape
    o = weight.shape[0]
    xp = np.pad(x, ((0, 0), (0, 0), (1, 1), (1, 1)))
    s = xp.strides
    cols = np.lib.stride_tricks.as_strided(xp, (b, h, w, c, 3, 3), (s[0], s[2], s[3], s[1], s[2], s[3]), writeable=False)
    out = cols.reshape(b * h * w, c * 9) @ weight.reshape(o, c * 9).T
    out = out.reshape(b, h, w, o).transpose(0, 3, 1, 2)
    return out + bias[None, :, None, None]


def maxpool1d(x, k):
    if k == 1:
        return x
    n = x.shape[2] // k
    return x[:, :, :n * k].reshape(x.shape[0], x.shape[1], n, k).max(axis=3)


def maxpool2d(x, k):
    b, c, h, w = x.shape
    h2, w2 = h // k, w // k
    return x[:, :, :h2 * k, :w2 * k].reshape(b, c, h2, k, w2, k).max(axis=(3, 5))


def leaky_relu(x, slope=LEAKY_SLOPE):
    return np.where(x > 0, x, slope * x)


# ---------------------------------------------------------------- expected shapes

def soundnet_shapes(n_classes):
    shapes, c_in = {}, 1
    for i, (c_out, k, _, _, _) in enumerate(SOUNDNET_LAYERS):
        shapes[f"layers.{i}.conv.weight"] = (c_out, c_in, k)
        shapes[f"layers.{i}.conv.bias"] = (c_out,)
        for p in ("weight", "bias", "running_mean", "running_var"):
            shapes[f"layers.{i}.bn.{p}"] = (c_out,)
        c_in = c_out
    shapes["head.weight"] = (n_classes, c_in)
    shapes["head.bias"] = (n_classes,)
    return shapes


def mel_shapes(n_classes, head, n_features, hidden):
    shapes = {"feat_mean": (n_features,), "feat_std": (n_features,)}
    width = n_features
    if head == "mlp":
        shapes["hidden.weight"] = (hidden, n_features)
        shapes["hidden.bias"] = (hidden,)
        width = hidden
    if head == "cnn":
        c_in = 1
        for i, (c_out, _) in enumerate(MEL_CNN_LAYERS):
            shapes[f"convs.{i}.conv.weight"] = (c_out, c_in, 3, 3)
            shapes[f"convs.{i}.conv.bias"] = (c_out,)
            for p in ("weight", "bias", "running_mean", "running_var"):
                shapes[f"convs.{i}.bn.{p}"] = (c_out,)
            c_in = c_out
        width = n_features + c_in
    shapes["out.weight"] = (n_classes, width)
    shapes["out.bias"] = (n_classes,)
    return shapes


# ---------------------------------------------------------------- the runtime

def softmax(logits):
    z = logits - logits.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


class ClassifierRuntime:
    def __init__(self, arrays, meta, path="<memory>"):
        self.arrays = {k: np.asarray(v, dtype=np.float32) for k, v in arrays.items()}
        self.meta = meta
        self.path = path
        self.style_names = list(meta["style_names"])
        self.front_end = meta.get("front_end", "mel")
        self.head = meta.get("head", "linear")
        if self.front_end not in FRONT_ENDS:
            raise DanceError(f"{path}: unknown classifier front end '{self.front_end}'")
        n = len(self.style_names)
        self.mask = feature_mask(meta.get("feature_groups"))
        if self.front_end == "soundnet":
            check_shapes(path, self.arrays, soundnet_shapes(n))
        else:
            if self.head not in MEL_HEADS:
                raise DanceError(f"{path}: unknown classifier head '{self.head}'")
            check_shapes(path, self.arrays, mel_shapes(n, self.head, int(self.mask.sum()), meta.get("hidden", 64)))

    @classmethod
    def load(cls, path):
        arrays, meta = load_weights(path, KIND, ARCHITECTURE_VERSIONS)
        if not meta.get("style_names"):
            raise DanceError(f"{path}: classifier metadata has no style_names")
        return cls(arrays, meta, path)

    # logits from prepared inputs (the parity test compares these with torch)
    def soundnet_logits(self, waves):
        a = self.arrays
        x = np.asarray(waves, dtype=np.float32)
        for i, (_, _, stride, pad, pool) in enumerate(SOUNDNET_LAYERS):
            x = conv1d(x, a[f"layers.{i}.conv.weight"], a[f"layers.{i}.conv.bias"], stride, pad)
            x = leaky_relu(_batchnorm(x, a, f"layers.{i}.bn"))
            x = maxpool1d(x, pool)
        return x.mean(axis=2) @ a["head.weight"].T + a["head.bias"]

    def mel_logits(self, stats, patches=None):
        a = self.arrays
        stats = np.asarray(stats, dtype=np.float32)
        if stats.shape[1] != len(a["feat_mean"]):  # full statistics vector: select the trained groups
            stats = stats[:, self.mask]
        z = (stats - a["feat_mean"]) / a["feat_std"]
        if self.head == "mlp":
            z = np.maximum(0.0, z @ a["hidden.weight"].T + a["hidden.bias"])
        elif self.head == "cnn":
            x = np.asarray(patches, dtype=np.float32)
            for i, (_, pool) in enumerate(MEL_CNN_LAYERS):
                x = conv2d_same3(x, a[f"convs.{i}.conv.weight"], a[f"convs.{i}.conv.bias"])
                x = np.maximum(0.0, _batchnorm(x, a, f"convs.{i}.bn"))
                x = maxpool2d(x, pool)
            z = np.concatenate([z, x.mean(axis=(2, 3))], axis=1)
        return z @ a["out.weight"].T + a["out.bias"]

    def window_probabilities(self, analysis, starts, batch=16):
        """(n_windows, n_styles) probabilities for windows starting at `starts`."""
        out = []
        for i in range(0, len(starts), batch):
            chunk = starts[i:i + batch]
            if self.front_end == "soundnet":
                logits = self.soundnet_logits(soundnet_inputs(analysis, chunk))
            else:
                stats, patches = mel_inputs(analysis, chunk)
                logits = self.mel_logits(stats, patches if self.head == "cnn" else None)
            out.append(softmax(logits.astype(np.float64)))
        return np.concatenate(out, axis=0) if out else np.zeros((0, len(self.style_names)))
