import numpy as np

from core.motion.latent import length_scales, rbf_correlation, sample_gp_noise


def test_length_scale_schedule():
    scales = length_scales(512)
    assert scales[0] == 200.0 / 512 and scales[-1] == 200.0


def test_seeded_and_shapes():
    a = sample_gp_noise(10, 512, rng=7)
    assert a.shape == (512, 10) and a.dtype == np.float32
    assert np.array_equal(a, sample_gp_noise(10, 512, rng=7))
    assert not np.array_equal(a, sample_gp_noise(10, 512, rng=8))
    assert sample_gp_noise(4, 64, rng=0, batch=5).shape == (5, 64, 4)
    assert sample_gp_noise(1, 16, rng=0).shape == (16, 1)


def test_neighbour_correlation_is_the_same_for_training_clips_and_long_songs():
    channels = 512
    expected = rbf_correlation([1, 2], length_scales(channels))  # (C, 2)
    clips = sample_gp_noise(4, channels, rng=0, batch=4000)  # training: 4 steps
    song = sample_gp_noise(4000, channels, rng=1)  # one long song
    for lag in (1, 2):
        short = (clips[:, :, :-lag] * clips[:, :, lag:]).mean(axis=(0, 2))
        long = (song[:, :-lag] * song[:, lag:]).mean(axis=1)
        # longest length scales are the correlated ones; compare them where it matters
        np.testing.assert_allclose(short[-64:], expected[-64:, lag - 1], atol=0.05)
        np.testing.assert_allclose(long[-64:], expected[-64:, lag - 1], atol=0.05)
    assert expected[-1, 0] > 0.2  # the slowest channel really is correlated across steps
    np.testing.assert_allclose(song.var(axis=1).mean(), 1.0, atol=0.02)


def test_long_song_is_not_independent_pieces():
    song = sample_gp_noise(400, 512, rng=3)
    # correlation across a 4-step boundary equals correlation inside a block
    inside = (song[-32:, 1:-1:4] * song[-32:, 2::4]).mean()
    across = (song[-32:, 3:-1:4] * song[-32:, 4::4]).mean()
    assert abs(inside - across) < 0.06 and across > 0.1
