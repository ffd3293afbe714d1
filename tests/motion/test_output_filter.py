import numpy as np
import pytest
import torch

from core.motion.generate import generate_dance
from core.motion.models import Generator, OutputFilter, xavier_init
from core.motion.output_filter import (
    amplitude_response,
    apply_output_filter,
    design_style_filters,
    lowpass_taps,
    velocity_spectrum,
)
from core.motion.runtime import GeneratorRuntime
from core.music.timeline import Segment
from core.train.export import export_generator, filter_description

FPS = 24.0


def sines(freqs_amps, frames=64, count=40, seed=0):
    """(count, frames, 25, 2) windows: every coordinate a sum of sines of random phase."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    out = np.zeros((count, frames, 25, 2))
    for f, a in freqs_amps:
        phase = rng.uniform(0, 2 * np.pi, (count, 1, 25, 2))
        out += a * np.sin(2 * np.pi * f * t[None, :, None, None] + phase)
    return out


def test_taps_are_a_zero_phase_lowpass_with_half_amplitude_at_the_cutoff():
    taps = lowpass_taps(6.0, FPS)
    assert len(taps) == 25 and np.allclose(taps, taps[::-1]) and abs(taps.sum() - 1) < 1e-12
    gain = amplitude_response(taps, [0.0, 2.0, 6.0, 9.0, 11.0], FPS)
    assert gain[0] == pytest.approx(1.0) and gain[1] > 0.99
    assert 0.4 < gain[2] < 0.6
    assert gain[3] < 0.05 and gain[4] < 0.01


def test_design_puts_each_styles_cutoff_where_its_real_power_ends():
    slow = sines([(1.5, 1.0), (3.0, 0.3)])  # all velocity power below ~3 Hz
    fast = sines([(1.5, 1.0), (7.0, 0.5)], seed=1)  # a lot of it at 7 Hz
    windows = np.concatenate([slow, fast])
    styles = np.repeat([0, 1], len(slow))
    taps, cutoffs = design_style_filters(windows, styles, 2, FPS, power_share=0.99)
    assert taps.shape == (2, 25)
    assert 2.5 < cutoffs[0] < 5.0 and 6.5 < cutoffs[1] < 9.0
    freqs, power = velocity_spectrum(fast, FPS)
    assert freqs[np.argmax(power)] == pytest.approx(7.0, abs=0.5)
    assert filter_description(taps, FPS)["half_amplitude_hz"][0] == pytest.approx(cutoffs[0], abs=0.35)


def test_still_poses_and_steady_travel_pass_unchanged_and_flicker_is_removed():
    t = np.arange(80)
    travel = np.zeros((80, 25, 2))
    travel[..., 0] = 0.5 + 0.02 * t[:, None]  # walking right at constant speed
    travel[..., 1] = np.linspace(-1, 1, 25)[None]
    taps, _ = design_style_filters(sines([(2.0, 1.0)]), np.zeros(40, int), 1, FPS)
    out = apply_output_filter(travel, np.zeros(80, int), taps)
    assert np.abs(out - travel).max() < 1e-5  # odd reflection keeps position and velocity at the ends
    flicker = travel + 0.05 * (-1.0) ** t[:, None, None]  # 12 Hz frame-to-frame shake
    shaken = apply_output_filter(flicker, np.zeros(80, int), taps)
    assert np.abs(shaken - travel)[12:-12].max() < 0.05 / 20


def test_each_frame_uses_its_styles_taps_and_short_sequences_work():
    taps = np.stack([lowpass_taps(2.0, FPS), lowpass_taps(10.0, FPS)]).astype(np.float32)
    x = sines([(6.0, 1.0)], frames=96, count=1)[0]
    styles = np.repeat([0, 1], 48)
    out = apply_output_filter(x, styles, taps)
    assert np.abs(out[12:36]).max() < 0.1 * np.abs(x).max()  # 2 Hz filter kills 6 Hz
    assert np.abs(out[60:84] - x[60:84]).max() < 0.15  # 10 Hz filter keeps it
    for frames in (1, 2, 5):
        short = apply_output_filter(x[:frames], styles[:frames], taps)
        assert short.shape == (frames, 25, 2) and np.isfinite(short).all()


def test_torch_filter_layer_matches_the_numpy_runtime(tmp_path):
    taps, _ = design_style_filters(sines([(2.0, 1.0), (5.0, 0.5)]), np.arange(40) % 3, 3, FPS)
    x = np.random.default_rng(0).standard_normal((2, 64, 25, 2)).astype(np.float32)
    styles = np.random.default_rng(1).integers(0, 3, (2, 64))
    with torch.no_grad():
        got = OutputFilter(taps)(torch.from_numpy(x), torch.from_numpy(styles)).numpy()
    for b in range(2):
        assert np.abs(got[b] - apply_output_filter(x[b], styles[b], taps)).max() < 1e-5

    torch.manual_seed(0)
    g = Generator(3, width=0.25, filter_taps=taps)
    xavier_init(g)
    g.eval()
    path = export_generator(g, tmp_path / "g.npz", ["ballet", "salsa", "pop"],
                            extra={"output_filter": filter_description(taps, FPS)})
    rt = GeneratorRuntime.load(path)
    assert rt.filter_taps is not None and rt.filter_taps.shape == (3, 25)
    noise = np.random.default_rng(2).standard_normal((rt.noise_channels, 6)).astype(np.float32)
    step_styles = np.array([0, 0, 1, 1, 2, 2])
    with torch.no_grad():
        want = g(torch.from_numpy(noise)[None], torch.from_numpy(step_styles)[None])[0].numpy()
    raw = rt.forward(noise, step_styles)
    assert np.abs(apply_output_filter(raw, np.repeat(step_styles, 16), rt.filter_taps) - want).max() < 1e-4
    assert np.abs(raw - want).max() > 1e-3  # the filter does something: the runtime must apply it

    segments = [Segment(0.0, 2.0, "ballet", 1.0)]
    a = generate_dance(rt, 2.0, 3, segments, foot_lock=False)
    b = generate_dance(rt, 2.0, 3, segments, smooth=False, foot_lock=False)
    assert np.array_equal(a.poses, b.poses)  # the filter is part of the model, not optional smoothing
