"""The end-of-run summary: one table of the run's metrics, its warnings (e.g. a fused cloud without
points, with the likely cause) and where its outputs are."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

# outputs a user looks at, in the order the summary lists them
OUTPUTS = ("metrics.json", "points", "previews", "figures")


def output_paths(output_dir: Path) -> list[Path]:
    """The run's result files and folders that exist (metrics.json, points/, previews/, figures/)."""
    return [output_dir / name for name in OUTPUTS if (output_dir / name).exists()]


# a cloud that keeps less of its views' pixels than this gets a warning with the likely cause
SPARSE_CLOUD_SHARE = 0.02


def cloud_warnings(callbacks: Sequence[Any]) -> list[str]:
    """A warning per fused scan with 0 points, naming the fusion checks that removed every pixel and the
    setting that most likely did: ``trainer.limit_test_batches`` where it left too few views tested for
    the fusion's ``min_views``, the fusion's ``min_views`` where the test set itself has too few views,
    else the confidence threshold (an untrained or short-trained network); and one per scan whose cloud
    keeps under ``SPARSE_CLOUD_SHARE`` of its views' pixels (:func:`sparse_cloud_warning`)."""
    warnings = []
    for callback in callbacks:
        scan_metrics: Mapping[str, Mapping[str, Any]] = getattr(callback, "scan_metrics", None) or {}
        fusion = getattr(callback, "fusion", None)
        settings: dict[str, Any] = getattr(getattr(fusion, "settings", None), "as_kwargs", dict)()
        checks = ", ".join(f"{k}={v}" for k, v in settings.items() if k in _CHECK_KEYS) or "its checks"
        preset = getattr(fusion, "preset", "?")
        untested: Mapping[str, Sequence[int]] = getattr(callback, "untested_views", None) or {}
        for scan, metrics in sorted(scan_metrics.items()):
            if metrics.get("num_points") != 0:
                sparse = sparse_cloud_warning(scan, metrics, settings, preset)
                if sparse:
                    warnings.append(sparse)
                continue
            views = metrics.get("num_views")
            cause = _empty_cloud_cause(settings, views, list(untested.get(scan, [])), callback)
            warnings.append(
                f"points/{scan}.ply has 0 points: no pixel passed the fusion checks (fusion={preset}: "
                f"{checks}; {views} view(s)). {cause}"
            )
    return warnings


def sparse_cloud_warning(
    scan: str, metrics: Mapping[str, Any], settings: Mapping[str, Any], preset: str
) -> str | None:
    """The warning for a cloud that keeps under ``SPARSE_CLOUD_SHARE`` of its views' pixels (None when
    it keeps more, or its density is unknown), with the check that most likely removed them: the
    confidence threshold where few pixels reach it, else the agreement between views."""
    share, confident = metrics.get("fused_pixel_share"), metrics.get("confident_pixel_share")
    if not isinstance(share, float) or not isinstance(confident, float) or share >= SPARSE_CLOUD_SHARE:
        return None
    head = (
        f"points/{scan}.ply keeps {share:.2%} of its views' pixels ({metrics.get('num_points')} points, "
        f"{metrics.get('points_per_view', 0.0):.0f} per view; fusion={preset}). "
    )
    conf = settings.get("conf_threshold")
    if confident < 4 * SPARSE_CLOUD_SHARE:
        lowered = round(float(conf) / 2, 3) if isinstance(conf, (int, float)) else "a lower value"
        return head + (
            f"Only {confident:.1%} of the pixels reach conf_threshold={conf}: the network is unsure on "
            "these views (trained briefly, or on other images); lower it, e.g. "
            f"callbacks.test_export.fusion_overrides='{{conf_threshold: {lowered}}}'"
        )
    return head + (
        f"{confident:.1%} of the pixels pass conf_threshold={conf}, but few of them agree across views: "
        "the views' depths disagree (depth errors, or camera poses that are off); loosen the agreement, "
        f"e.g. {_loosened_agreement(settings)}"
    )


def _loosened_agreement(settings: Mapping[str, Any]) -> str:
    """The override that doubles the reprojection/depth (or disparity) tolerances and asks one view fewer."""
    loosened = []
    for key in ("reproj_px", "rel_depth", "disp_threshold"):
        value = settings.get(key)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            loosened.append(f"{key}: {round(2 * float(value), 4)}")
    views = settings.get("min_views")
    if isinstance(views, int) and not isinstance(views, bool) and views > 1:
        loosened.append(f"min_views: {views - 1}")
    if not loosened:
        return "a looser fusion preset (callbacks.test_export.fusion=mvsnet)"
    return f"callbacks.test_export.fusion_overrides='{{{', '.join(loosened)}}}'"


def fewest_agreeing_views(settings: Mapping[str, Any]) -> int | None:
    """The fewest other views that must agree on a pixel for the fusion to keep it (its ``min_views``;
    the loosest rule's where there are several), or None where the settings have none."""
    value = settings.get("min_views")
    values = list(value) if isinstance(value, (list, tuple)) else [value]
    counts = [v for v in values if isinstance(v, int) and not isinstance(v, bool)]
    return min(counts) if counts else None


def _empty_cloud_cause(settings: Mapping[str, Any], views: Any, untested: list[int], callback: Any) -> str:
    """Why a scan fused no point, and the key that fixes it."""
    needed = fewest_agreeing_views(settings)
    if not isinstance(views, int) or needed is None or views - 1 >= needed:
        return (
            "Likely an untrained or short-trained network (low confidence): relax the checks, e.g. "
            f"{_relaxed(settings)}"
        )
    rule = f"the fusion keeps a pixel only where min_views={needed} other tested views agree"
    if untested:
        limit = getattr(callback, "test_batch_limit", None)
        per_batch = max(int(getattr(callback, "test_batch_size", 1) or 1), 1)
        batches = -(-(needed + 1) // per_batch)
        cut = f"trainer.limit_test_batches={limit}" if limit is not None else "trainer.limit_test_batches"
        return (
            f"Too few views: {cut} left {len(untested)} of the scan's {views + len(untested)} views "
            f"untested, and {rule}: test at least {needed + 1} views, e.g. "
            f"trainer.limit_test_batches={batches} (null tests every view)"
        )
    if views >= 2:
        lowered = f"callbacks.test_export.fusion_overrides='{{min_views: {views - 1}}}'"
        return f"Too few views: the test set has {views} view(s) of the scan, and {rule}: lower it, e.g. {lowered}"
    return f"Too few views: the test set has {views} view of the scan, and {rule}: give the scan more views"


def _relaxed(settings: Mapping[str, Any]) -> str:
    """The override that halves the confidence threshold and asks one view fewer."""
    relaxed = []
    conf, views = settings.get("conf_threshold"), settings.get("min_views")
    if isinstance(conf, (int, float)):
        relaxed.append(f"conf_threshold: {round(conf / 2, 3)}")
    if isinstance(views, int) and views > 1:
        relaxed.append(f"min_views: {views - 1}")
    return (
        f"callbacks.test_export.fusion_overrides='{{{', '.join(relaxed)}}}'"
        if relaxed
        else "other thresholds"
    )


_CHECK_KEYS = ("conf_threshold", "reproj_px", "rel_depth", "disp_threshold", "min_views")


def print_summary(payload: Mapping[str, Any], output_dir: Path) -> None:
    """Print the summary table (metrics without per-stage values, time, memory, warnings, outputs)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"mscvp_lit: {payload['experiment'] or 'run'} ({output_dir})", show_lines=False)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in payload["metrics"].items():
        if "/stage" in key:
            continue
        table.add_row(key, "n/a" if value is None else f"{value:.4f}")
    table.add_row("wall time (s)", f"{payload['wall_time_s']:.1f}")
    table.add_row(
        f"peak memory ({payload['peak_memory_kind']}, MB)", f"{payload['peak_memory_bytes'] / 2**20:.0f}"
    )
    if payload.get("test_seconds_per_view") is not None:
        table.add_row("test seconds per view", f"{payload['test_seconds_per_view']:.3f}")
    console = Console(stderr=False, soft_wrap=True)
    console.print(table)
    for warning in payload.get("warnings") or []:
        console.print(f"warning: {warning}", markup=False, highlight=False)
    for path in output_paths(output_dir):
        label = f"{path.name}/" if path.is_dir() else path.name
        console.print(f"{label:<14} {path}", markup=False, highlight=False)
