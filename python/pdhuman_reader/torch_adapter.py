"""A ``torch.utils.data.Dataset`` over :class:`PDHumanDataset`, for when torch is installed."""

import numpy as np

from .dataset import PDHumanDataset


def _to_torch(value, torch):
    if isinstance(value, np.ndarray):
        return torch.from_numpy(value.astype(np.int32) if value.dtype == np.uint16 else value)
    if isinstance(value, dict):
        return {k: _to_torch(v, torch) for k, v in value.items()}
    return value


def torch_dataset(root, split="train", protocol=None, transform=None):
    """A torch Dataset yielding the samples of :class:`PDHumanDataset` with arrays as tensors
    (uint16 IUV widened to int32, which torch lacks); ``transform`` is applied last."""
    try:
        import torch
        from torch.utils.data import Dataset
    except ImportError as e:
        raise ImportError("pdhuman_reader.torch_dataset needs torch: pip install './python[torch]'") from e

    class PDHumanTorchDataset(Dataset):
        def __init__(self):
            self.inner = PDHumanDataset(root, split, protocol)

        def __len__(self):
            return len(self.inner)

        def __getitem__(self, i):
            sample = _to_torch(self.inner[i], torch)
            return transform(sample) if transform is not None else sample

    return PDHumanTorchDataset()
