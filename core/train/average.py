"""A generator made of several epochs' checkpoints: their weights averaged, then the batch
norm statistics measured afresh on the averaged network.

Why: adversarial training oscillates. Measured on the output-filter runs, one epoch's
ballet moved at 0.76 x real speed and the next at 1.33 x, its kinetic FID 0.8 then 9.1 x
the floor; the average of the weights of neighbouring epochs sits in the middle of that
orbit (Yazici et al. 2019, "The unusual effectiveness of averaging in GAN training").

The running batch-norm statistics of the checkpoints belong to their own weights, so
after averaging they are measured again: seeded GP noise with every style equally often,
in training-size batches, dropout off (as at inference), batch norm accumulating an exact
average. Recalibrating also removes a train/inference mismatch of every checkpoint: its
running statistics were gathered with dropout on."""

import numpy as np

from ..motion.latent import sample_gp_noise

RECALIBRATION_BATCHES = 64
RECALIBRATION_BATCH = 16
RECALIBRATION_STEPS = 4  # latent steps per clip: the 64-frame training clips


def average_states(states):
    """Element-wise mean of state dicts with the same keys and shapes (integer entries,
    such as batch counters, are taken from the last)."""
    import torch

    keys = list(states[0])
    for state in states[1:]:
        if list(state) != keys:
            raise ValueError("the checkpoints hold different generators: their weights cannot be averaged")
    out = {}
    for key in keys:
        values = [s[key] for s in states]
        if values[-1].is_floating_point():
            out[key] = torch.stack([v.float() for v in values]).mean(dim=0).to(values[-1].dtype)
        else:
            out[key] = values[-1].clone()
    return out


def recalibrate_generator(generator, seed=0, batches=RECALIBRATION_BATCHES, batch=RECALIBRATION_BATCH,
                          steps=RECALIBRATION_STEPS):
    """Measure the generator's batch-norm statistics on seeded noise, styles balanced, dropout
    off. Leaves it in eval mode."""
    import torch

    norms = [m for m in generator.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average over all batches
    generator.train()
    for m in generator.modules():
        if isinstance(m, torch.nn.Dropout):
            m.eval()
    rng = np.random.default_rng(seed)
    styles = np.arange(batches * batch) % generator.num_styles
    rng.shuffle(styles)
    with torch.no_grad():
        for b in range(batches):
            noise = sample_gp_noise(steps, generator.noise_channels, rng=rng, batch=batch)
            ids = torch.from_numpy(styles[b * batch:(b + 1) * batch])[:, None].expand(batch, steps)
            generator(torch.from_numpy(noise), ids)
    for m in norms:
        m.momentum = 0.1
    generator.eval()
    return generator
