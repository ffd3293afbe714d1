"""One-off conversion of a musicnn checkpoint (ISC licence, Jordi Pons / Music Technology
Group, UPF) to the project's `.npz` weights format, for core/music/musicnn.py.

The musicnn wheel on PyPI (`pip download --no-deps musicnn`) ships TensorFlow 1.x
checkpoints (`musicnn/MSD_musicnn/.index` + `.data-00000-of-00001`). This script reads
them WITHOUT TensorFlow: the `.index` file is a LevelDB-format table whose values are
BundleEntryProto messages (dtype, shape, offset, size of each tensor in the data file).

    pip download --no-deps -d /tmp/mk musicnn
    unzip -q /tmp/mk/musicnn-0.1.0-py3-none-any.whl -d /tmp/mk/x
    python scripts/convert_musicnn.py /tmp/mk/x/musicnn/MSD_musicnn assets/weights/musicnn_msd.npz
"""

import argparse
import os
import struct
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.errors import DanceError  # noqa: E402
from core.music import musicnn as em  # noqa: E402
from core.weights import save_weights  # noqa: E402

TABLE_MAGIC = 0xDB4775248B80FB57
TF_DTYPES = {1: np.float32, 2: np.float64, 3: np.int32, 9: np.int64, 10: np.bool_}


def _varint(buf, pos):
    result, shift = 0, 0
    while True:
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if b < 0x80:
            return result, pos
        shift += 7


def _proto_fields(buf):
    """Yield (field number, wire type, value) of a protobuf message (varint, 64-bit,
    length-delimited and 32-bit wire types)."""
    pos = 0
    while pos < len(buf):
        key, pos = _varint(buf, pos)
        field, wire = key >> 3, key & 7
        if wire == 0:
            value, pos = _varint(buf, pos)
        elif wire == 1:
            value, pos = buf[pos:pos + 8], pos + 8
        elif wire == 2:
            n, pos = _varint(buf, pos)
            value, pos = buf[pos:pos + n], pos + n
        elif wire == 5:
            value, pos = buf[pos:pos + 4], pos + 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        yield field, wire, value


def _block(data, offset, size):
    """Key/value entries of one LevelDB table block (prefix-compressed keys)."""
    trailer = data[offset + size]
    if trailer != 0:
        raise DanceError("checkpoint index block is compressed; only uncompressed TF bundles are supported")
    block = data[offset:offset + size]
    n_restarts = struct.unpack("<I", block[-4:])[0]
    end = len(block) - 4 * (n_restarts + 1)
    pos, key, out = 0, b"", []
    while pos < end:
        shared, pos = _varint(block, pos)
        unshared, pos = _varint(block, pos)
        vlen, pos = _varint(block, pos)
        key = key[:shared] + block[pos:pos + unshared]
        pos += unshared
        out.append((key, block[pos:pos + vlen]))
        pos += vlen
    return out


def _handle(buf, pos=0):
    offset, pos = _varint(buf, pos)
    size, pos = _varint(buf, pos)
    return offset, size, pos


def read_tf_checkpoint(prefix):
    """{variable name: ndarray} of a TF bundle checkpoint at `prefix` (the path without
    the '.index' / '.data-00000-of-00001' suffix)."""
    with open(prefix + ".index", "rb") as f:
        index = f.read()
    with open(prefix + ".data-00000-of-00001", "rb") as f:
        data = f.read()
    if struct.unpack("<Q", index[-8:])[0] != TABLE_MAGIC:
        raise DanceError(f"{prefix}.index is not a TensorFlow checkpoint index")
    footer = index[-48:]
    _, _, pos = _handle(footer)  # metaindex (unused)
    idx_off, idx_size, _ = _handle(footer, pos)
    tensors = {}
    for _, handle in _block(index, idx_off, idx_size):
        off, size, _ = _handle(handle)
        for key, value in _block(index, off, size):
            if key == b"":  # BundleHeaderProto
                continue
            dtype, shape, t_off, t_size, shard = 1, [], 0, 0, 0
            for field, _, v in _proto_fields(value):
                if field == 1:
                    dtype = v
                elif field == 2:
                    for f2, _, dim in _proto_fields(v):
                        if f2 == 2:
                            shape.append(next(val for f3, _, val in _proto_fields(dim) if f3 == 1))
                elif field == 3:
                    shard = v
                elif field == 4:
                    t_off = v
                elif field == 5:
                    t_size = v
            if shard != 0:
                raise DanceError(f"{prefix}: tensor {key!r} is in shard {shard}; only single-shard bundles are supported")
            if dtype not in TF_DTYPES:
                continue
            arr = np.frombuffer(data[t_off:t_off + t_size], dtype=TF_DTYPES[dtype]).reshape(shape)
            tensors[key.decode()] = arr.copy()
    return tensors


# TF1 layer names in graph-construction order (models.build_musicnn), mapped to ours
CONV_ORDER = ["front_74", "front_77", "front_s128", "front_s64", "front_s32", "mid_1", "mid_2", "mid_3"]
BN_ORDER = ["input_bn", "front_74_bn", "front_77_bn", "front_s128_bn", "front_s64_bn", "front_s32_bn",
            "mid_1_bn", "mid_2_bn", "mid_3_bn", "pool_bn", "dense_bn"]
DENSE_ORDER = ["dense", "out"]


def _layer_suffix(i):
    return "" if i == 0 else f"_{i}"


def convert(tensors):
    """Rename musicnn's TF variables (conv2d_3/kernel, ...) to em.weight_shapes()."""
    out = {}

    def take(name):
        for key in (name, "model/" + name):
            if key in tensors:
                return tensors[key]
        raise DanceError(f"checkpoint has no variable {name}: is this a musicnn (not vgg) checkpoint?")

    for i, ours in enumerate(CONV_ORDER):
        out[f"{ours}.kernel"] = take(f"conv2d{_layer_suffix(i)}/kernel")
        out[f"{ours}.bias"] = take(f"conv2d{_layer_suffix(i)}/bias")
    for i, ours in enumerate(BN_ORDER):
        base = f"batch_normalization{_layer_suffix(i)}/"
        for tf_name, our_name in (("gamma", "gamma"), ("beta", "beta"), ("moving_mean", "mean"),
                                  ("moving_variance", "var")):
            out[f"{ours}.{our_name}"] = take(base + tf_name)
    for i, ours in enumerate(DENSE_ORDER):
        out[f"{ours}.kernel"] = take(f"dense{_layer_suffix(i)}/kernel")
        out[f"{ours}.bias"] = take(f"dense{_layer_suffix(i)}/bias")
    return {k: np.asarray(v, dtype=np.float32) for k, v in out.items()}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model_dir", help="e.g. musicnn/MSD_musicnn from the unpacked musicnn wheel")
    p.add_argument("out", help="output .npz")
    p.add_argument("--list", action="store_true", help="print the checkpoint's variables and exit")
    args = p.parse_args(argv)
    name = os.path.basename(os.path.normpath(args.model_dir))
    tensors = read_tf_checkpoint(os.path.join(args.model_dir, ""))
    if args.list:
        for k in sorted(tensors):
            print(k, tensors[k].shape, tensors[k].dtype)
        return 0
    if name.startswith("MSD"):
        labels = em.MSD_LABELS
    elif name.startswith("MTT"):
        labels = em.MTT_LABELS
    else:
        raise DanceError(f"{args.model_dir}: expected a folder named MSD_musicnn or MTT_musicnn")
    arrays = convert(tensors)
    meta = {"kind": em.KIND, "architecture_version": 1, "model": name, "tags": list(labels),
            "source": "musicnn 0.1.0 (PyPI wheel), https://github.com/jordipons/musicnn",
            "licence": "ISC, Copyright (c) Music Technology Group, Universitat Pompeu Fabra 2019 (Jordi Pons)"}
    save_weights(args.out, arrays, meta)
    n = sum(a.size for a in arrays.values())
    print(f"wrote {args.out}: {len(arrays)} arrays, {n} parameters, {os.path.getsize(args.out) / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
