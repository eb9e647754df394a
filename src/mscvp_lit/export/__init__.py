"""Test-time export, without Lightning: per-view files of a test run, a scan's views as one structure
(from the test loop or from a finished run folder), its fusion, point-cloud evaluation and the metrics file.

``records``: per-view test results as numpy. ``layout``: the run folder's file names. ``view_files``: a
view's files. ``scan``: :class:`ScanViews` and the source indices. ``run_dir``: a finished run's scans.
``scan_fusion``: a fusion preset applied to a scan. ``evaluators``: the point-cloud evaluators.
``pipeline``: fuse, write and evaluate one scan. ``summary``: loggable metrics and
``pointcloud_metrics.json``. ``dataset``: what the test dataset must provide.
"""

from mscvp_lit.export.dataset import ExportDataset, check_export_dataset
from mscvp_lit.export.evaluators import (
    EVALUATORS,
    DTUEvaluator,
    GTDepthEvaluator,
    PointCloudEvaluator,
    make_evaluator,
)
from mscvp_lit.export.layout import RunLayout
from mscvp_lit.export.pipeline import fuse_and_evaluate
from mscvp_lit.export.records import ViewRecord, records_from_batch
from mscvp_lit.export.run_dir import load_run_scan, run_scans
from mscvp_lit.export.scan import ScanViews, source_indices
from mscvp_lit.export.scan_fusion import ScanFusion
from mscvp_lit.export.summary import summarize, write_metrics_json
from mscvp_lit.export.view_files import ViewFiles

__all__ = [
    "EVALUATORS",
    "DTUEvaluator",
    "ExportDataset",
    "GTDepthEvaluator",
    "PointCloudEvaluator",
    "RunLayout",
    "ScanFusion",
    "ScanViews",
    "ViewFiles",
    "ViewRecord",
    "check_export_dataset",
    "fuse_and_evaluate",
    "load_run_scan",
    "make_evaluator",
    "records_from_batch",
    "run_scans",
    "source_indices",
    "summarize",
    "write_metrics_json",
]
