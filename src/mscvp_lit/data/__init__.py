"""Data: file formats, the generic MVS dataset and its sample checks, synthetic scenes, and one module per
dataset (:mod:`mscvp_lit.data.datasets`: layout, DataModule and splits).

Batches follow :class:`mscvp_lit.types.MVSBatch` (see :mod:`mscvp_lit.data.base`).
"""

from mscvp_lit.errors import DataFormatError

from .base import Layout, MVSDataModule
from .dataset import MVSDataset
from .datasets import (
    BlendedMVSDataModule,
    BlendedMVSLayout,
    DTUDataModule,
    DTUTestLayout,
    DTUTrainLayout,
    MVSNetFolderDataModule,
    MVSNetFolderLayout,
    SyntheticDataModule,
)
from .samples import BadSampleWarning, Sample
from .transforms import ViewTransform

__all__ = [
    "BadSampleWarning",
    "BlendedMVSDataModule",
    "BlendedMVSLayout",
    "DTUDataModule",
    "DTUTestLayout",
    "DTUTrainLayout",
    "DataFormatError",
    "Layout",
    "MVSDataModule",
    "MVSDataset",
    "MVSNetFolderDataModule",
    "MVSNetFolderLayout",
    "Sample",
    "SyntheticDataModule",
    "ViewTransform",
]
