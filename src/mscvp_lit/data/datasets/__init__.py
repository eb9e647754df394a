"""One module per dataset: its on-disk layout, its DataModule and its splits (``conf/data/<option>.yaml``
names the DataModule)."""

from .blendedmvs import BlendedMVSDataModule, BlendedMVSLayout
from .dtu import DTUDataModule, DTUTestLayout, DTUTrainLayout
from .mvsnet_folder import MVSNetFolderDataModule, MVSNetFolderLayout
from .synthetic import SyntheticDataModule

__all__ = [
    "BlendedMVSDataModule",
    "BlendedMVSLayout",
    "DTUDataModule",
    "DTUTestLayout",
    "DTUTrainLayout",
    "MVSNetFolderDataModule",
    "MVSNetFolderLayout",
    "SyntheticDataModule",
]
