"""Reader for pdhuman datasets: per sample the RGB, IUV, depth and distortion images, the camera,
the SMPL parameters and the keypoints, as numpy arrays (and torch tensors, where torch is installed)."""

from .dataset import PDHumanDataset, read_exr_channel, read_iuv_png, read_rgb
from .torch_adapter import torch_dataset

__all__ = ["PDHumanDataset", "read_exr_channel", "read_iuv_png", "read_rgb", "torch_dataset"]
