"""One generator from style tunes of one parent: the parent's weights, and each tuned
style's own rows (its embedding row and, with style norms, its batch-norm gains and biases)
from that style's tune.

Why this is exact: a `--tune-style` run trains only those rows, with batch norm frozen on
the parent's statistics, so the dance of any other style is the parent's to the bit.
Tunes of different styles from one parent change disjoint arrays, and a file holding each
tune's rows dances every tuned style as its tune does and every other style as the parent.
So styles can be tuned side by side (one run per core) and put together afterwards.

Works on exported `.npz` files (`python -m core export`), in numpy; only
`recalibrate_exported` needs torch.

Measured (2026-12-23, model card): a tune learns its rows against the parent's frozen
batch-norm statistics, which no longer describe the tuned network's activations. A ballet
tune that moved at 1.30 x real speed as trained moved at 1.06 x once the statistics were
measured afresh on it, passing every bound. Measuring them again changes every style a
little, so a recalibrated merge is no longer exact: check every style after it."""

import numpy as np

from ..errors import DanceError
from ..motion.runtime import EQUALISER_PREFIX, KIND, SUPPORTED_VERSIONS
from ..weights import load_weights, save_weights

# shared arrays may differ by the rounding of averaging identical checkpoints
SHARED_TOLERANCE = 1e-6


def style_axis(name):
    """The axis along which the array `name` (a generator state-dict name) holds one entry
    per style, or None for an array all styles share. The tune trains exactly these."""
    if name == "style_embedding.weight":
        return 0
    if name.endswith(("style_gain", "style_bias")):
        return 1  # (norms, styles, channels)
    return None


def _tuned_style(meta, path):
    training = meta.get("training", {})
    style = training.get("tuned_style")
    if training.get("anchored_tune"):
        raise DanceError(f"{path} comes from an --anchor-weight run, which trains the whole generator: it is a "
                         "network of its own, not a tune to merge (use it as it is)")
    if not style:
        raise DanceError(f"{path} is not a style tune (its metadata names no tuned style): give files that "
                         "`python -m core export` wrote from a `train gan --tune-style` run")
    return style


def _check_same_generator(parent_path, parent, parent_meta, path, arrays, meta):
    for key in ("style_names", "width", "architecture_version", "style_norms", "output_filter"):
        if parent_meta.get(key) != meta.get(key):
            raise DanceError(f"{path} holds another generator than {parent_path} ({key} {meta.get(key)!r}, "
                             f"parent {parent_meta.get(key)!r}): merge tunes of this parent only")
    if set(arrays) != set(parent):
        odd = sorted(set(arrays) ^ set(parent))[0]
        raise DanceError(f"{path} and {parent_path} do not hold the same arrays ('{odd}'): merge tunes of this "
                         "parent only")
    for name, value in arrays.items():
        if value.shape != parent[name].shape:
            raise DanceError(f"{path}: '{name}' has shape {value.shape}, the parent's {parent[name].shape}")
        if style_axis(name) is None and not np.allclose(value, parent[name], rtol=SHARED_TOLERANCE,
                                                        atol=SHARED_TOLERANCE):
            raise DanceError(f"{path} was not tuned from {parent_path}: its shared array '{name}' differs "
                             "(a tune changes only its style's rows; a whole-network run cannot be merged)")


def _without_equaliser(arrays, meta):
    arrays = {k: v for k, v in arrays.items() if not k.startswith(EQUALISER_PREFIX)}
    meta = {k: v for k, v in meta.items() if k != "equaliser"}
    return arrays, meta


def merge_style_tunes(parent_path, tune_paths, out_path, recalibrate=False, seed=0):
    """Write the parent with each tune's style rows to `out_path` (with `recalibrate`, its
    batch-norm statistics measured afresh first: `recalibrated`); returns {style: {"file",
    "epochs"...}} as the file's metadata records it ("merged_tunes").
    Equalisers are dropped (one is fitted to a network's own dances: fit it again on the
    merged file with `python -m core train equaliser`)."""
    parent, parent_meta = _without_equaliser(*load_weights(parent_path, KIND, SUPPORTED_VERSIONS))
    style_names = list(parent_meta["style_names"])
    merged = {name: np.array(value) for name, value in parent.items()}
    by_style = {}
    for path in tune_paths:
        arrays, meta = _without_equaliser(*load_weights(path, KIND, SUPPORTED_VERSIONS))
        style = _tuned_style(meta, path)
        if style not in style_names:
            raise DanceError(f"{path} tunes '{style}', which {parent_path} does not generate "
                             f"({', '.join(style_names)})")
        if style in by_style:
            raise DanceError(f"{by_style[style]['file']} and {path} both tune '{style}': give one tune per style")
        _check_same_generator(parent_path, parent, parent_meta, path, arrays, meta)
        index = style_names.index(style)
        for name, value in arrays.items():
            axis = style_axis(name)
            if axis is not None:
                where = [slice(None)] * value.ndim
                where[axis] = index
                merged[name][tuple(where)] = value[tuple(where)]
        by_style[style] = {"file": str(path), "epochs": meta.get("epochs"),
                           **({"averaged_epochs": meta["averaged_epochs"]} if "averaged_epochs" in meta else {})}
    if not by_style:
        raise DanceError("give at least one tune to merge into the parent")
    meta = dict(parent_meta)
    meta["training"] = {k: v for k, v in parent_meta.get("training", {}).items() if k != "tuned_style"}
    meta["merged_tunes"] = by_style
    if recalibrate:
        merged, meta = recalibrated(merged, meta, seed=seed)
    save_weights(out_path, merged, meta)
    return by_style


def recalibrated(arrays, meta, seed=0):
    """A generator's arrays and metadata (without an equaliser) with its batch-norm
    statistics measured afresh (core/train/average.py: seeded noise, styles balanced,
    dropout off). Needs torch."""
    import torch

    from ..motion.models import Generator, filter_taps_of, has_style_norms
    from .average import recalibrate_generator
    from .export import exported_arrays, generator_meta

    tensors = {name: torch.from_numpy(np.array(value)) for name, value in arrays.items()}
    generator = Generator(len(meta["style_names"]), width=meta["width"], version=meta["architecture_version"],
                          filter_taps=filter_taps_of(tensors), style_norms=has_style_norms(tensors))
    state = generator.state_dict()
    state.update(tensors)
    generator.load_state_dict(state)
    recalibrate_generator(generator, seed=seed)
    own = set(generator_meta(generator, meta["style_names"]))
    extra = {k: v for k, v in meta.items() if k not in own}
    extra["batch_norm"] = "recalibrated (dropout off)"
    return exported_arrays(generator), generator_meta(generator, meta["style_names"], fps=meta["fps"],
                                                      normalisation=meta.get("normalisation"), extra=extra)


def recalibrate_exported(path, seed=0):
    """Measure the batch-norm statistics of the exported generator at `path` afresh and
    write it back, without an equaliser (fit one again: it was fitted to the network's old
    dances)."""
    arrays, meta = recalibrated(*_without_equaliser(*load_weights(path, KIND, SUPPORTED_VERSIONS)), seed=seed)
    save_weights(path, arrays, meta)
    return path
