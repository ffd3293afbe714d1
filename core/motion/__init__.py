"""The motion wing: the BODY_25 graph pyramid, GP latent noise, the generator and
discriminator (torch, training only), their numpy inference runtime, smoothing, and
`generate_dance` (a duration, a style timeline and a seed in, 2D poses out)."""
