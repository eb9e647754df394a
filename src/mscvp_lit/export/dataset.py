"""What the test-time export needs from the test dataset, checked once before testing."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol, cast

from mscvp_lit.errors import ConfigError


class ExportDataset(Protocol):
    """The test dataset's description of its scans (:class:`~mscvp_lit.data.dataset.MVSDataset` has it).

    scans: the scan names. pairs(scan): view id -> source view ids, best first (the scan's pair list).
    reference_views(scan): the view ids the test set visits as reference views, in order.
    """

    @property
    def scans(self) -> Sequence[str]: ...

    def pairs(self, scan: str) -> Mapping[int, Sequence[int]]: ...

    def reference_views(self, scan: str) -> Sequence[int]: ...


_MEMBERS = {
    "scans": "scans (the scan names)",
    "pairs": "pairs(scan) (view id -> source view ids)",
    "reference_views": "reference_views(scan) (the view ids tested per scan)",
}


def check_export_dataset(dataset: object) -> ExportDataset:
    """``dataset`` as an :class:`ExportDataset`; raises :class:`ConfigError` naming what it lacks."""
    if dataset is None:
        raise ConfigError(
            "test-time export: no test dataset found (neither the DataModule's test_dataset nor the test "
            "DataLoader's dataset)"
        )
    missing = [
        text
        for name, text in _MEMBERS.items()
        if not hasattr(dataset, name) or (name != "scans" and not callable(getattr(dataset, name)))
    ]
    if missing:
        raise ConfigError(
            f"test-time export: the test dataset {type(dataset).__name__} lacks "
            + ", ".join(missing)
            + "; a test dataset must provide scans, pairs(scan) and reference_views(scan) "
            "(mscvp_lit.export.ExportDataset)"
        )
    return cast(ExportDataset, dataset)
