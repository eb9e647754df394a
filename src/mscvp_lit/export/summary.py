"""Per-scan point-cloud metrics as loggable values and as ``pointcloud_metrics.json``."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mscvp_lit.export.scan_fusion import ScanFusion
from mscvp_lit.formats import write_bytes_atomic
from mscvp_lit.formats.json_values import finite_or_none

METRIC_KEYS = ("acc", "comp", "overall")
METRIC_PREFIXES = ("", "gt_")  # DTU metrics, GT-depth metrics


def summarize(scan_metrics: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """``test/<scan>/<metric>`` and the mean over scans ``test/<metric>`` (NaN when a scan's value is not
    finite) of the DTU and GT-depth metrics."""
    summary: dict[str, float] = {}
    for prefix in METRIC_PREFIXES:
        for key in METRIC_KEYS:
            name = f"{prefix}{key}"
            values = []
            for scan, metrics in sorted(scan_metrics.items()):
                if name in metrics:
                    summary[f"test/{scan}/{name}"] = float(metrics[name])
                    values.append(float(metrics[name]))
            finite = [v for v in values if math.isfinite(v)]
            if values:
                summary[f"test/{name}"] = (
                    float(np.mean(finite)) if len(finite) == len(values) else float("nan")
                )
    return summary


def write_metrics_json(
    path: Path,
    fusion: ScanFusion,
    dtu_gt_root: Path | None,
    scan_metrics: Mapping[str, Mapping[str, Any]],
    summary: Mapping[str, float],
    views: Mapping[str, Any] | None = None,
) -> None:
    """Fusion settings, DTU ground truth, per-scan metrics and their means (non-finite values: null), and
    ``views``: per scan, what the test loop noted about its views (non-finite ones, unseen fractions)."""
    content = {
        "fusion": {"preset": fusion.preset, **fusion.settings.as_kwargs()},
        "dtu_gt_root": str(dtu_gt_root) if dtu_gt_root else None,
        "scans": dict(scan_metrics),
        "mean": {k.removeprefix("test/"): v for k, v in summary.items() if k.count("/") == 1},
    }
    if views is not None:
        content["views"] = dict(views)
    text = json.dumps(finite_or_none(content), indent=2, default=_json_default, allow_nan=False)
    write_bytes_atomic(path, (text + "\n").encode())


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
