"""Shared test fixtures: small audio files and random generator weights."""

import numpy as np
import soundfile


def write_tone(path, seconds, rate=22050, freq=440.0, channels=1, fmt=None):
    t = np.arange(int(rate * seconds)) / rate
    mono = 0.3 * np.sin(2 * np.pi * freq * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 2 * t))
    data = np.stack([mono] * channels, axis=1) if channels > 1 else mono
    soundfile.write(str(path), data.astype(np.float32), rate, format=fmt)
    return str(path)
