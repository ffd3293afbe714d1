"""Torch -> `.npz` export of a trained Generator (needs torch; inference does not)."""

import numpy as np

from ..errors import DanceError
from ..motion.runtime import EQUALISER_PREFIX, KIND, SUPPORTED_VERSIONS
from ..weights import load_weights, save_weights

DEFAULT_NORMALISATION = {"method": "root_window"}
# state-dict entries the file leaves out: fixed graph buffers and batch-norm counters, rebuilt by the model
NOT_EXPORTED = ("num_batches_tracked", ".A", ".mask")


def generator_meta(generator, style_names, fps=24.0, normalisation=None, extra=None):
    from ..motion.latent import ORDER, SIGMA, STEP_SPACING

    if len(style_names) != generator.num_styles:
        raise DanceError(f"{len(style_names)} style names for a generator with {generator.num_styles} styles")
    meta = {
        "kind": KIND,
        "architecture_version": int(getattr(generator, "version", SUPPORTED_VERSIONS[-1])),
        "width": float(generator.width),
        "style_names": list(style_names),
        "fps": float(fps),
        "frames_per_step": 16,
        "noise_channels": int(generator.noise_channels),
        "normalisation": dict(normalisation or DEFAULT_NORMALISATION),
        "latent": {"sigma": SIGMA, "step_spacing": STEP_SPACING, "order": ORDER},
    }
    if getattr(generator, "style_norms", False):
        meta["style_norms"] = True
    meta.update(extra or {})
    return meta


def filter_description(taps, fps, power_share=None):
    """Metadata of an output filter: taps per style and each style's half-amplitude
    frequency, measured from the taps."""
    from ..motion.output_filter import amplitude_response

    freqs = np.linspace(0.0, fps / 2.0, 2401)
    cutoffs = []
    for row in np.asarray(taps, dtype=np.float64):
        gain = amplitude_response(row, freqs, fps)
        cutoffs.append(round(float(freqs[np.argmax(gain < 0.5)]), 2))
    return {"taps": int(np.asarray(taps).shape[1]), "half_amplitude_hz": cutoffs,
            **({"power_share": float(power_share)} if power_share else {})}


def exported_arrays(generator):
    """The generator's state as a weights file holds it: numpy arrays by state-dict name."""
    return {
        name: tensor.detach().cpu().numpy()
        for name, tensor in generator.state_dict().items()
        if not name.endswith(NOT_EXPORTED)
    }


def export_generator(generator, path, style_names, fps=24.0, normalisation=None, extra=None):
    save_weights(path, exported_arrays(generator), generator_meta(generator, style_names, fps, normalisation, extra))
    return path


def random_generator_weights(path, style_names=("ballet", "salsa", "pop"), seed=0, width=1.0, fps=24.0):
    """Export an untrained (Xavier-initialised, seeded) generator: for tests and for
    checking a pipeline before trained weights exist."""
    import torch

    from ..motion.models import Generator, xavier_init

    torch.manual_seed(seed)
    generator = Generator(len(style_names), width=width)
    xavier_init(generator)
    generator.eval()
    return export_generator(generator, path, style_names, fps=fps, extra={"trained": False})


def read_exported_generator(path):
    """The generator of an exported `.npz` (as `python -m core export` writes it) as torch
    tensors by state-dict name, and its metadata. The equaliser's taps are left out: the
    equaliser is fitted to a trained network afterwards (`python -m core train equaliser`),
    not trained with it."""
    import torch

    arrays, meta = load_weights(path, KIND, SUPPORTED_VERSIONS)
    tensors = {name: torch.from_numpy(np.array(value)) for name, value in arrays.items()
               if not name.startswith(EQUALISER_PREFIX)}
    return tensors, meta
