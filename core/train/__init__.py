"""The training wing (torch): the GAN trainer, the audio classifier's trainer, the
style judge used by GAN training, and export of checkpoints to `.npz` weights."""
