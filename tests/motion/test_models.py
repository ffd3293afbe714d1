import pytest
import torch

from core.motion.models import Discriminator, Generator, count_parameters, xavier_init


@pytest.fixture(scope="module")
def generator():
    torch.manual_seed(0)
    g = Generator(3)
    xavier_init(g)
    return g.eval()


def test_parameter_counts_match_the_paper():
    assert 3.2e6 < count_parameters(Generator(3)) < 3.5e6
    assert 0.7e6 < count_parameters(Discriminator(3)) < 1.0e6
    assert 0.8e6 < count_parameters(Generator(3, width=0.5)) < 0.9e6


@pytest.mark.parametrize("steps", [1, 3, 4, 9])
def test_any_latent_length_gives_16_frames_per_step(generator, steps):
    with torch.no_grad():
        out = generator(torch.randn(2, 512, steps), torch.zeros(2, steps, dtype=torch.long))
    assert out.shape == (2, 16 * steps, 25, 2)
    assert torch.isfinite(out).all()


def test_style_change_per_step_takes_effect(generator):
    torch.manual_seed(1)
    noise = torch.randn(1, 512, 8)
    same = torch.zeros(1, 8, dtype=torch.long)
    switched = same.clone()
    switched[0, 4:] = 2
    with torch.no_grad():
        a, b = generator(noise, same), generator(noise, switched)
    early = (a[:, :48] - b[:, :48]).abs().max()
    late = (a[:, 80:] - b[:, 80:]).abs().max()
    assert late > 10 * early  # the switch changes the second half, leaves the first half nearly alone
    assert late > 1e-2


def test_discriminator_takes_a_style_per_frame():
    torch.manual_seed(2)
    d = Discriminator(3).eval()
    poses = torch.randn(2, 64, 25, 2)
    s0 = torch.zeros(2, 64, dtype=torch.long)
    s1 = s0.clone()
    s1[:, 32:] = 1
    with torch.no_grad():
        assert d(poses, s0).shape == (2,)
        assert not torch.allclose(d(poses, s0), d(poses, s1))
    with pytest.raises(ValueError):
        d(torch.randn(1, 32, 25, 2), torch.zeros(1, 32, dtype=torch.long))
