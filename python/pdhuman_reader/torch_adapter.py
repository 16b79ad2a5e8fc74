"""A ``torch.utils.data.Dataset`` over :class:`PDHumanDataset`, for when torch is installed."""

import numpy as np

from .dataset import PDHumanDataset
from .fields import IMAGE_FIELDS


def _import_torch():
    try:
        import torch
    except ImportError as e:
        raise ImportError("pdhuman_reader's torch adapter needs torch: pip install './python[torch]'") from e
    return torch


def _to_torch(value, torch):
    if isinstance(value, np.ndarray):
        return torch.from_numpy(value.astype(np.int32) if value.dtype == np.uint16 else value)
    if isinstance(value, dict):
        return {k: _to_torch(v, torch) for k, v in value.items()}
    return value


def sample_to_torch(sample):
    """A sample dict with its arrays as tensors (uint16 IUV widened to int32, which torch lacks)."""
    return _to_torch(sample, _import_torch())


def torch_dataset(root, split="train", protocol=None, transform=None, fields=IMAGE_FIELDS):
    """A torch Dataset yielding the samples of :class:`PDHumanDataset` (with the image ``fields``
    asked for) as :func:`sample_to_torch` gives them; ``transform`` is applied last."""
    torch = _import_torch()

    class PDHumanTorchDataset(torch.utils.data.Dataset):
        def __init__(self):
            self.inner = PDHumanDataset(root, split, protocol, fields)

        def __len__(self):
            return len(self.inner)

        def __getitem__(self, i):
            sample = _to_torch(self.inner[i], torch)
            return transform(sample) if transform is not None else sample

    return PDHumanTorchDataset()
