"""Data: file formats, layouts, the generic MVS dataset, synthetic scenes and the DataModules.

Batches follow :class:`mscvp_lit.types.MVSBatch` (see :mod:`mscvp_lit.data.datamodules`).
"""

from .datamodules import (
    BlendedMVSDataModule,
    DTUDataModule,
    MVSDataModule,
    MVSNetFolderDataModule,
    SyntheticDataModule,
)
from .dataset import BadSampleWarning, MVSDataset, Sample
from .io import DataFormatError
from .layouts import BlendedMVSLayout, DTUTestLayout, DTUTrainLayout, Layout, MVSNetFolderLayout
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
