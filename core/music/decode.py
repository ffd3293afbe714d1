"""Audio decoding to a mono float32 array at a requested rate.

One function, two real decoders: libsndfile (through `soundfile`) on the command
line, Blender's bundled `aud` inside Blender. wav, flac, ogg and mp3 are read by both.
Resampling uses a polyphase filter (scipy.signal.resample_poly) or aud's resampler.
"""

import contextlib
import os
from fractions import Fraction

import numpy as np

from ..errors import DanceError

SUPPORTED = (".wav", ".flac", ".ogg", ".oga", ".mp3", ".aif", ".aiff")
MIN_SECONDS = 0.5


def _have(module):
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def _unreadable(path):
    # the decoders' own messages ("File does not exist ...") mislead for a file that exists
    return f"{path} is not a readable audio file: use wav, flac, ogg or mp3 (the file exists but no decoder can read it)"


@contextlib.contextmanager
def _quiet_stderr():
    """libsndfile's mp3 decoder prints "Note: Illegal Audio-MPEG-Header ..." lines straight to
    file descriptor 2 for a damaged file; the user gets our one clear error instead."""
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to silence
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _decode_soundfile(path, rate):
    import soundfile

    try:
        with _quiet_stderr():
            data, source_rate = soundfile.read(path, dtype="float32", always_2d=True)
    except Exception:  # soundfile raises LibsndfileError / RuntimeError / TypeError
        raise DanceError(_unreadable(path)) from None
    mono = data.mean(axis=1) if data.size else np.zeros(0, np.float32)
    return resample(mono, source_rate, rate)


def _decode_aud(path, rate):
    import aud

    try:
        sound = aud.Sound(path)
        specs = sound.specs  # (rate, channels); raises for files aud cannot open
        data = sound.resample(rate, False).data() if specs[0] != rate else sound.data()
    except Exception:
        raise DanceError(_unreadable(path)) from None
    data = np.asarray(data, dtype=np.float32)
    if data.ndim == 2:
        data = data.mean(axis=1)
    return np.ascontiguousarray(data, dtype=np.float32)


def resample(samples, source_rate, target_rate):
    samples = np.asarray(samples, dtype=np.float32)
    if int(source_rate) == int(target_rate) or samples.size == 0:
        return samples
    from scipy.signal import resample_poly

    ratio = Fraction(int(target_rate), int(source_rate))
    out = resample_poly(samples, ratio.numerator, ratio.denominator)
    return out.astype(np.float32)


def backend_name():
    """'soundfile' where it is installed (command line), else 'aud' (inside Blender)."""
    if _have("soundfile") and _have("scipy"):
        return "soundfile"
    if _have("aud"):
        return "aud"
    raise DanceError("no audio decoder: install the requirements (soundfile, scipy) or run inside Blender")


def decode_audio(path, rate=16000, backend=None, min_seconds=MIN_SECONDS):
    """Decode `path` to (mono float32 samples, rate). DanceError for a missing file, a file
    no decoder can read, or audio shorter than `min_seconds`."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise DanceError(f"audio file not found: {path}")
    if os.path.getsize(path) == 0:
        raise DanceError(f"audio file is empty (0 bytes): {path}")
    backend = backend or backend_name()
    decode = _decode_soundfile if backend == "soundfile" else _decode_aud
    samples = decode(path, rate)
    duration = len(samples) / float(rate)
    if duration < min_seconds:
        raise DanceError(
            f"audio file {path} is {duration:.2f} s long; Music to Dance needs at least {min_seconds} s of music"
        )
    if not np.all(np.isfinite(samples)):
        raise DanceError(f"audio file {path} decodes to invalid samples (NaN/inf)")
    return samples, rate
