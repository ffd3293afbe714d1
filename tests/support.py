"""Shared test fixtures: a standing BODY_25 skeleton and small audio files."""

import numpy as np
import soundfile

# Standing BODY_25 skeleton, Z up, metres, facing the camera (which looks along +Y);
# the dancer's left is +X. Torso (neck to mid-hip) = 0.5 m.
STANDING = np.array([
    (0.0, -0.08, 1.60), (0.0, 0.0, 1.45), (-0.18, 0.0, 1.42), (-0.20, 0.0, 1.15), (-0.22, 0.0, 0.90),
    (0.18, 0.0, 1.42), (0.20, 0.0, 1.15), (0.22, 0.0, 0.90), (0.0, 0.0, 0.95), (-0.10, 0.0, 0.95),
    (-0.10, 0.0, 0.50), (-0.10, 0.0, 0.08), (0.10, 0.0, 0.95), (0.10, 0.0, 0.50), (0.10, 0.0, 0.08),
    (-0.03, -0.07, 1.64), (0.03, -0.07, 1.64), (-0.07, 0.0, 1.62), (0.07, 0.0, 1.62), (0.12, -0.15, 0.0),
    (0.16, -0.13, 0.0), (0.10, 0.03, 0.0), (-0.12, -0.15, 0.0), (-0.16, -0.13, 0.0), (-0.10, 0.03, 0.0),
])


def write_tone(path, seconds, rate=22050, freq=440.0, channels=1, fmt=None):
    t = np.arange(int(rate * seconds)) / rate
    mono = 0.3 * np.sin(2 * np.pi * freq * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 2 * t))
    data = np.stack([mono] * channels, axis=1) if channels > 1 else mono
    soundfile.write(str(path), data.astype(np.float32), rate, format=fmt)
    return str(path)


def paper_layout_dataset(root, clips_per_style=3, frames=120, styles=("ballet", "michael", "salsa")):
    """The original dataset's layout: <root>/<style>/<clip>/data/<frame>.npy, 15 fps, y down;
    each style waves its right wrist at its own rate."""
    rng = np.random.default_rng(0)
    for s, style in enumerate(styles):
        for c in range(clips_per_style):
            folder = root / style / f"clip{c}" / "data"
            folder.mkdir(parents=True)
            phase = rng.uniform(0, 6)
            for f in range(frames):
                pose = np.stack([300.0 + 200.0 * STANDING[:, 0], 400.0 - 200.0 * STANDING[:, 2]], -1)  # pixels, y down
                pose[4, 0] += 40.0 * np.sin(0.2 * (s + 1) * f + phase)
                np.save(folder / f"{f:05d}.npy", pose.astype(np.float32))


def tiny_data(seed=0, count=32):
    """`count` 64-frame BODY_25 windows of three styles (0, 1, 2 in turn): a seeded pose
    swaying on sines, enough for a training step to mean something."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, 64)[None, :, None, None]
    base = rng.normal(0, 1, (1, 1, 25, 2))
    windows = base + 0.3 * np.sin(t + rng.uniform(0, 6, (count, 1, 25, 2)))
    return windows.astype(np.float32), np.arange(count) % 3
