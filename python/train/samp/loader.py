"""Reads an `hsi dataset samp` export with the standard library alone (numpy and torch are
optional: arrays come back as numpy arrays when numpy is importable, else as flat
`array.array('f')` with their shapes).

The export holds, in SAMP's layout (see metadata.json "layout"):
  train-NNNNN.safetensors / test-NNNNN.safetensors: X [n, 647], Y [n, 647], I [n, 2048] float32,
      sequence [n], frame [n] uint32 (rows of one sequence are consecutive frames);
  goalnet-{train,test}.safetensors: X [m, 2048], Y [m, 6];
  norm.safetensors and norm_data/{MotionNet,GoalNet}/*.bin: training-split statistics.

Example:
    from samp import SampExport
    data = SampExport("out/")
    x, y, i = data.motionnet("train", shard=0)        # arrays of one shard
    for rows in data.windows("train", length=60):     # SAMP's 2 s roll-out windows
        ...
"""

import array
import json
import os
import struct

_DTYPES = {"F32": ("f", 4), "U32": ("I", 4)}


def _numpy():
    try:
        import numpy  # noqa: F401

        return numpy
    except ImportError:
        return None


def read_safetensors(path):
    """Returns {name: (shape, values)}; values are numpy arrays if numpy is available, else
    flat array.array objects. Raises ValueError naming the file on malformed input."""
    with open(path, "rb") as f:
        head = f.read(8)
        if len(head) != 8:
            raise ValueError(f"{path}: shorter than a safetensors header")
        (n,) = struct.unpack("<Q", head)
        if n > 100_000_000:
            raise ValueError(f"{path}: header length {n} is implausible")
        try:
            header = json.loads(f.read(n))
        except ValueError as e:
            raise ValueError(f"{path}: header is not JSON ({e})") from e
        data = f.read()
    out = {}
    np = _numpy()
    for name, info in header.items():
        if name == "__metadata__":
            continue
        code, size = _DTYPES.get(info.get("dtype"), (None, None))
        if code is None:
            raise ValueError(f"{path}: tensor {name} has unsupported dtype {info.get('dtype')}")
        start, end = info["data_offsets"]
        shape = tuple(info["shape"])
        count = 1
        for d in shape:
            count *= d
        if end - start != count * size or end > len(data):
            raise ValueError(f"{path}: tensor {name} does not fit its shape {shape}")
        raw = data[start:end]
        if np is not None:
            dt = np.float32 if code == "f" else np.uint32
            values = np.frombuffer(raw, dtype=dt).reshape(shape)
        else:
            values = array.array(code)
            values.frombytes(raw)
            if values.itemsize != size:
                raise ValueError(f"{path}: this Python's '{code}' is not {size} bytes")
        out[name] = (shape, values)
    return out


class SampExport:
    """An export folder: its metadata, shards, GoalNet samples and statistics."""

    def __init__(self, folder):
        self.folder = folder
        meta_path = os.path.join(folder, "metadata.json")
        if not os.path.exists(meta_path):
            raise FileNotFoundError(f"{meta_path}: not an hsi dataset export (no metadata.json)")
        with open(meta_path) as f:
            self.metadata = json.load(f)
        if self.metadata.get("format") != "hsi-samp":
            raise ValueError(f"{meta_path}: format is {self.metadata.get('format')!r}, not 'hsi-samp'")
        layout = self.metadata["layout"]
        self.state_dim = layout["state_dim"]
        self.voxel_dim = layout["voxel_dim"]
        self.sections = {s["name"]: (s["offset"], s["len"]) for s in layout["state_sections"]}

    def shards(self, split):
        return [s["file"] for s in self.metadata["report"]["shards"] if s["file"].startswith(split + "-")]

    def motionnet(self, split, shard):
        """(X, Y, I) of one shard, each with its shape checked against the layout."""
        name = self.shards(split)[shard]
        t = read_safetensors(os.path.join(self.folder, name))
        for key, dim in (("X", self.state_dim), ("Y", self.state_dim), ("I", self.voxel_dim)):
            if t[key][0][1:] != (dim,):
                raise ValueError(f"{name}: {key} has shape {t[key][0]}, expected [n, {dim}]")
        return t["X"][1], t["Y"][1], t["I"][1]

    def sequence_ids(self, split, shard):
        name = self.shards(split)[shard]
        return read_safetensors(os.path.join(self.folder, name))["sequence"][1]

    def frame_ids(self, split, shard):
        """Frame index of each row within its sequence (rows over the penetration limit are
        dropped, so consecutive rows are not always consecutive frames)."""
        name = self.shards(split)[shard]
        return read_safetensors(os.path.join(self.folder, name))["frame"][1]

    def windows(self, split, length=60):
        """(shard, first row) of each non-overlapping run of `length` rows that are consecutive
        frames of one sequence (SAMP_Training's roll-out windows)."""
        for k in range(len(self.shards(split))):
            seq = list(self.sequence_ids(split, k))
            frame = list(self.frame_ids(split, k))
            for start in range(0, len(seq) - length + 1, length):
                end = start + length - 1
                if seq[start] == seq[end] and frame[end] - frame[start] == length - 1:
                    yield k, start

    def goalnet(self, split):
        t = read_safetensors(os.path.join(self.folder, f"goalnet-{split}.safetensors"))
        return t["X"][1], t["Y"][1]

    def norms(self):
        return {k: v for k, (_, v) in read_safetensors(os.path.join(self.folder, "norm.safetensors")).items()}
