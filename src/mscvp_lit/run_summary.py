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


def empty_cloud_warnings(callbacks: Sequence[Any]) -> list[str]:
    """A warning per fused scan with 0 points, naming the fusion checks that removed every pixel."""
    warnings = []
    for callback in callbacks:
        scan_metrics: Mapping[str, Mapping[str, Any]] = getattr(callback, "scan_metrics", None) or {}
        fusion = getattr(callback, "fusion", None)
        settings: dict[str, Any] = getattr(getattr(fusion, "settings", None), "as_kwargs", dict)()
        checks = ", ".join(f"{k}={v}" for k, v in settings.items() if k in _CHECK_KEYS) or "its checks"
        preset = getattr(fusion, "preset", "?")
        for scan, metrics in sorted(scan_metrics.items()):
            if metrics.get("num_points") != 0:
                continue
            views = metrics.get("num_views")
            warnings.append(
                f"points/{scan}.ply has 0 points: no pixel passed the fusion checks (fusion={preset}: "
                f"{checks}; {views} view(s)). Likely an untrained or short-trained network (low confidence) "
                f"or too few views: relax the checks, e.g. {_relaxed(settings)}, or test more views "
                "(data.test_views)"
            )
    return warnings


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
