"""musicnn (Pons & Serra, 2019) in numpy: a pretrained music-tagging CNN used as an audio
embedding for the style classifier. The weights are converted once from the musicnn
PyPI wheel (ISC licence, Jordi Pons / Music Technology Group, UPF) by
scripts/convert_musicnn.py; no TensorFlow is needed here (Blender runs this).

Front end exactly as musicnn's extractor: 16 kHz, 512-point STFT (Hann, centred, reflect
padding), hop 256 (62.5 frames/s), 96 Slaney mel bands 0-8 kHz with Slaney area
normalisation, power, rounded to float16, log10(10000 x + 1) (in float32: musicnn's
float16 log overflows on loud input). The network was trained on
3 s patches (187 frames) but is fully convolutional with global pooling, so it runs on
any patch length.

Network (models.build_musicnn): input batch norm; timbral convolutions 7x38 and 7x67
(204 filters each, time-padded 'same', frequency 'valid') and temporal convolutions
128x1, 64x1, 32x1 (51 filters each, 'same'), each ReLU, batch norm, max over frequency;
mid-end: three 7-frame convolutions of 64 filters over the 561 front-end channels (ReLU,
batch norm, the 2nd and 3rd residual); back-end: max and mean over time of the 753
concatenated channels, batch norm, dense 200 ReLU + batch norm (the "penultimate"
embedding), dense to the tags, sigmoid."""

import numpy as np

from ..errors import DanceError
from ..weights import check_shapes, load_weights

KIND = "audio_embedding"
ARCHITECTURE_VERSIONS = (1,)
RATE = 16000
N_FFT = 512
HOP = 256
N_MELS = 96
PATCH_FRAMES = 187  # 3 s, what the models were trained on
FPS = RATE / HOP
BN_EPS = 1e-3  # tf.compat.v1.layers.batch_normalization default

TIMBRAL = (("front_74", 38), ("front_77", 67))  # frequency extents int(0.4 * 96), int(0.7 * 96)
TEMPORAL = (("front_s128", 128), ("front_s64", 64), ("front_s32", 32))
N_TIMBRAL, N_TEMPORAL, N_MID = 204, 51, 64
FRONT_CHANNELS = 2 * N_TIMBRAL + 3 * N_TEMPORAL  # 561
MID_CHANNELS = FRONT_CHANNELS + 3 * N_MID  # 753
N_PENULTIMATE = 200
CHUNK_FRAMES = 1024  # frames per matmul in the front end (bounds memory to ~70 MB)

MTT_LABELS = ['guitar', 'classical', 'slow', 'techno', 'strings', 'drums', 'electronic', 'rock', 'fast',
              'piano', 'ambient', 'beat', 'violin', 'vocal', 'synth', 'female', 'indian', 'opera', 'male',
              'singing', 'vocals', 'no vocals', 'harpsichord', 'loud', 'quiet', 'flute', 'woman', 'male vocal',
              'no vocal', 'pop', 'soft', 'sitar', 'solo', 'man', 'classic', 'choir', 'voice', 'new age', 'dance',
              'male voice', 'female vocal', 'beats', 'harp', 'cello', 'no voice', 'weird', 'country', 'metal',
              'female voice', 'choral']
MSD_LABELS = ['rock', 'pop', 'alternative', 'indie', 'electronic', 'female vocalists', 'dance', '00s',
              'alternative rock', 'jazz', 'beautiful', 'metal', 'chillout', 'male vocalists', 'classic rock',
              'soul', 'indie rock', 'Mellow', 'electronica', '80s', 'folk', '90s', 'chill', 'instrumental', 'punk',
              'oldies', 'blues', 'hard rock', 'ambient', 'acoustic', 'experimental', 'female vocalist', 'guitar',
              'Hip-Hop', '70s', 'party', 'country', 'easy listening', 'sexy', 'catchy', 'funk', 'electro',
              'heavy metal', 'Progressive rock', '60s', 'rnb', 'indie pop', 'sad', 'House', 'happy']


# ---------------------------------------------------------------- mel front end

def _slaney_hz_to_mel(f):
    f = np.asarray(f, dtype=np.float64)
    f_sp, min_log_hz = 200.0 / 3, 1000.0
    logstep = np.log(6.4) / 27.0
    lin = f / f_sp
    return np.where(f >= min_log_hz, min_log_hz / f_sp + np.log(np.maximum(f, 1e-10) / min_log_hz) / logstep, lin)


def _slaney_mel_to_hz(m):
    m = np.asarray(m, dtype=np.float64)
    f_sp, min_log_hz = 200.0 / 3, 1000.0
    min_log_mel = min_log_hz / f_sp
    logstep = np.log(6.4) / 27.0
    return np.where(m >= min_log_mel, min_log_hz * np.exp(logstep * (m - min_log_mel)), f_sp * m)


def mel_filterbank(rate=RATE, n_fft=N_FFT, n_mels=N_MELS):
    """(n_mels, n_fft // 2 + 1) Slaney mel filters (librosa.filters.mel defaults:
    fmin 0, fmax rate / 2, norm='slaney')."""
    fft_freqs = np.linspace(0, rate / 2.0, n_fft // 2 + 1)
    mel_f = _slaney_mel_to_hz(np.linspace(_slaney_hz_to_mel(0.0), _slaney_hz_to_mel(rate / 2.0), n_mels + 2))
    fdiff = np.diff(mel_f)
    ramps = mel_f[:, None] - fft_freqs[None, :]
    lower = -ramps[:-2] / fdiff[:-1, None]
    upper = ramps[2:] / fdiff[1:, None]
    weights = np.maximum(0.0, np.minimum(lower, upper))
    weights *= (2.0 / (mel_f[2:] - mel_f[:-2]))[:, None]
    return weights.astype(np.float32)


_FILTERS = {}


def log_mel(samples):
    """(frames, 96) musicnn input spectrogram of 16 kHz mono samples."""
    x = np.asarray(samples, dtype=np.float32)
    if x.ndim != 1:
        raise DanceError("musicnn needs mono audio (one channel)")
    pad = N_FFT // 2
    if len(x) <= pad:  # reflect padding needs more samples than it mirrors
        x = np.pad(x, (0, pad + 1 - len(x)))
    padded = np.pad(x, (pad, pad), mode="reflect")
    n = 1 + (len(padded) - N_FFT) // HOP
    frames = np.lib.stride_tricks.as_strided(
        padded, shape=(n, N_FFT), strides=(padded.strides[0] * HOP, padded.strides[0]), writeable=False)
    window = (0.5 - 0.5 * np.cos(2 * np.pi * np.arange(N_FFT) / N_FFT)).astype(np.float32)  # periodic Hann
    spec = np.fft.rfft(frames * window, axis=1)
    power = (spec.real ** 2 + spec.imag ** 2).astype(np.float32)
    if "mel" not in _FILTERS:
        _FILTERS["mel"] = mel_filterbank().T.copy()
    mel = power @ _FILTERS["mel"]
    # musicnn rounds the power to float16, then takes the log in float16, where 10000 x
    # overflows to inf above x = 6.55 (loud tonal music) and the network outputs NaN.
    # Here the log is taken in float32: identical where the original is finite.
    mel = np.minimum(mel, 65504.0).astype(np.float16).astype(np.float32)
    return np.log10(10000.0 * mel + 1.0).astype(np.float32)


# ---------------------------------------------------------------- network

def weight_shapes(n_tags):
    shapes = {}

    def bn(name, c):
        for p in ("gamma", "beta", "mean", "var"):
            shapes[f"{name}.{p}"] = (c,)

    bn("input_bn", 1)
    for name, width in TIMBRAL:
        shapes[f"{name}.kernel"] = (7, width, 1, N_TIMBRAL)
        shapes[f"{name}.bias"] = (N_TIMBRAL,)
        bn(f"{name}_bn", N_TIMBRAL)
    for name, length in TEMPORAL:
        shapes[f"{name}.kernel"] = (length, 1, 1, N_TEMPORAL)
        shapes[f"{name}.bias"] = (N_TEMPORAL,)
        bn(f"{name}_bn", N_TEMPORAL)
    for i, c_in in ((1, FRONT_CHANNELS), (2, N_MID), (3, N_MID)):
        shapes[f"mid_{i}.kernel"] = (7, c_in, 1, N_MID)
        shapes[f"mid_{i}.bias"] = (N_MID,)
        bn(f"mid_{i}_bn", N_MID)
    bn("pool_bn", 2 * MID_CHANNELS)
    shapes["dense.kernel"] = (2 * MID_CHANNELS, N_PENULTIMATE)
    shapes["dense.bias"] = (N_PENULTIMATE,)
    bn("dense_bn", N_PENULTIMATE)
    shapes["out.kernel"] = (N_PENULTIMATE, n_tags)
    shapes["out.bias"] = (n_tags,)
    return shapes


def _frames_view(x, length):
    """(T - length + 1, length, ...) sliding windows along axis 0, no copy."""
    n = x.shape[0] - length + 1
    return np.lib.stride_tricks.as_strided(x, (n, length) + x.shape[1:], (x.strides[0],) + x.strides, writeable=False)


class Musicnn:
    def __init__(self, arrays, meta, path="<memory>"):
        self.meta = meta
        self.path = path
        self.tags = list(meta.get("tags") or [])
        if not self.tags:
            raise DanceError(f"{path}: musicnn metadata has no tag names")
        a = {k: np.asarray(v, dtype=np.float32) for k, v in arrays.items()}
        check_shapes(path, a, weight_shapes(len(self.tags)))
        self.a = a
        # batch norms folded to scale/shift (inference mode)
        self.bn = {}
        for key in a:
            if key.endswith(".gamma"):
                name = key[:-6]
                scale = a[f"{name}.gamma"] / np.sqrt(a[f"{name}.var"] + BN_EPS)
                self.bn[name] = (scale, a[f"{name}.beta"] - a[f"{name}.mean"] * scale)
        # the three temporal kernels as one 128-tap matmul: a k-tap 'same' kernel covers
        # input frames t - (k - 1) // 2 .. t + k // 2, i.e. taps 63 - (k - 1) // 2 .. of 128
        temporal = np.zeros((128, 3 * N_TEMPORAL), np.float32)
        for i, (name, length) in enumerate(TEMPORAL):
            first = 63 - (length - 1) // 2
            temporal[first:first + length, i * N_TEMPORAL:(i + 1) * N_TEMPORAL] = a[f"{name}.kernel"][:, 0, 0, :]
        self.temporal_kernel = temporal
        self.temporal_bias = np.concatenate([a[f"{n}.bias"] for n, _ in TEMPORAL])
        self.temporal_bn = tuple(np.concatenate([self.bn[f"{n}_bn"][j] for n, _ in TEMPORAL]) for j in (0, 1))

    @classmethod
    def load(cls, path):
        arrays, meta = load_weights(path, KIND, ARCHITECTURE_VERSIONS)
        return cls(arrays, meta, path)

    def _affine(self, x, name):
        scale, shift = self.bn[name]
        return x * scale + shift

    def front_end(self, mel):
        """(T, 96) spectrogram -> (T, 561) front-end features (the 5 blocks concatenated)."""
        t_len = mel.shape[0]
        x = self._affine(np.asarray(mel, dtype=np.float32), "input_bn")
        out = np.empty((t_len, FRONT_CHANNELS), np.float32)
        xt = np.pad(x, ((3, 3), (0, 0)))  # timbral: time 'same' for a 7-frame kernel
        xs = np.pad(x, ((63, 64), (0, 0)))  # temporal: 'same' for the 128-tap kernel
        for t0 in range(0, t_len, CHUNK_FRAMES):
            t1 = min(t_len, t0 + CHUNK_FRAMES)
            col = 0
            for name, width in TIMBRAL:
                seg = xt[t0:t1 + 6]
                # (frames, 7, 96) -> patches (frames, freq positions, 7, width)
                win = _frames_view(seg, 7)
                n_f = N_MELS - width + 1
                s = win.strides
                cols = np.lib.stride_tricks.as_strided(win, (win.shape[0], n_f, 7, width), (s[0], s[2], s[1], s[2]),
                                                       writeable=False)
                y = cols.reshape(-1, 7 * width) @ self.a[f"{name}.kernel"].reshape(7 * width, N_TIMBRAL)
                y += self.a[f"{name}.bias"]
                np.maximum(y, 0.0, out=y)
                scale, shift = self.bn[f"{name}_bn"]
                y *= scale
                y += shift
                out[t0:t1, col:col + N_TIMBRAL] = y.reshape(t1 - t0, n_f, N_TIMBRAL).max(axis=1)
                col += N_TIMBRAL
            win = _frames_view(xs[t0:t1 + 127], 128)  # (frames, 128, 96)
            # contiguous (frames * 96, 128) rows: a strided view makes the matmul ~10x slower
            y = np.ascontiguousarray(win.transpose(0, 2, 1)).reshape(-1, 128) @ self.temporal_kernel
            y += self.temporal_bias
            np.maximum(y, 0.0, out=y)
            y *= self.temporal_bn[0]
            y += self.temporal_bn[1]
            out[t0:t1, col:] = y.reshape(t1 - t0, N_MELS, 3 * N_TEMPORAL).max(axis=1)
        return out

    def _mid_conv(self, x, i):
        xp = np.pad(x, ((3, 3), (0, 0)))
        win = _frames_view(xp, 7)  # (T, 7, C)
        k = self.a[f"mid_{i}.kernel"]
        y = np.ascontiguousarray(win).reshape(len(x), -1) @ k.reshape(-1, N_MID)
        return self._affine(np.maximum(y + self.a[f"mid_{i}.bias"], 0.0), f"mid_{i}_bn")

    def mid_end(self, front):
        """(T, 561) -> (T, 753): front-end features and the three mid-end layers."""
        m1 = self._mid_conv(front, 1)
        m2 = self._mid_conv(m1, 2) + m1
        m3 = self._mid_conv(m2, 3) + m2
        return np.concatenate([front, m1, m2, m3], axis=1)

    def back_end(self, features):
        """(B, T, 753) mid-end features of B patches -> (penultimate (B, 200), tag
        probabilities (B, n_tags))."""
        f = np.asarray(features, dtype=np.float32)
        pooled = np.stack([f.max(axis=1), f.mean(axis=1)], axis=2).reshape(len(f), -1)  # TF order: max, mean per channel
        z = self._affine(pooled, "pool_bn")
        pen = self._affine(np.maximum(z @ self.a["dense.kernel"] + self.a["dense.bias"], 0.0), "dense_bn")
        logits = pen @ self.a["out.kernel"] + self.a["out.bias"]
        return pen, 1.0 / (1.0 + np.exp(-logits))

    def patches(self, mels):
        """musicnn on independent patches: (B, T, 96) -> (penultimate, tag probabilities)."""
        mels = np.asarray(mels, dtype=np.float32)
        feats = np.stack([self.mid_end(self.front_end(m)) for m in mels])
        return self.back_end(feats)

    def song_features(self, mel):
        """(T, 753) mid-end features over a whole song in one pass: convolutions see the
        song around each frame instead of a patch's zero padding, so pooling any span of
        these approximates running the network on that span (exact away from its edges)."""
        return self.mid_end(self.front_end(mel))

    def pool_spans(self, features, spans_frames):
        """Back end over frame spans [(first, end), ...] of song_features()."""
        pen, tags = [], []
        for a, b in spans_frames:
            p, t = self.back_end(features[a:b][None])
            pen.append(p[0])
            tags.append(t[0])
        return np.stack(pen), np.stack(tags)


# ---------------------------------------------------------------- song -> window embeddings

TARGET_RMS_DB = -20.0  # songs are levelled before the mel: musicnn's input range is level-bound


def level_song(samples, target_db=TARGET_RMS_DB):
    """Scale a whole song to `target_db` dBFS RMS (silence stays silence)."""
    x = np.asarray(samples, dtype=np.float32)
    rms = float(np.sqrt(np.mean(np.square(x, dtype=np.float64)))) if len(x) else 0.0
    if rms < 1e-6:
        return x
    return (x * (10.0 ** (target_db / 20.0) / rms)).astype(np.float32)


def window_frame_spans(starts, window_seconds, n_frames):
    """Mel-frame spans of windows starting at `starts` (s); a span running past the end
    is moved back, as the classifier's other front ends do."""
    length = max(1, min(n_frames, int(round(window_seconds * FPS))))
    spans = []
    for s in starts:
        first = int(min(max(0, int(round(s * FPS))), n_frames - length))
        spans.append((first, first + length))
    return spans


def window_embeddings(model, samples, starts, window_seconds):
    """(penultimate (n, 200), tag probabilities (n, n_tags)) of windows of a 16 kHz mono
    song: one pass of the convolutions over the levelled song, back end per window."""
    mel = log_mel(level_song(samples))
    if len(mel) < 8:
        mel = np.pad(mel, ((0, 8 - len(mel)), (0, 0)))
    feats = model.song_features(mel)
    return model.pool_spans(feats, window_frame_spans(starts, window_seconds, len(feats)))
