"""Test-time callbacks: the export of depth / confidence maps, previews, fused clouds and their metrics."""

from mscvp_lit.callbacks.depth_export import DepthMapExport

__all__ = ["DepthMapExport"]
