"""Test-time callbacks: the export of depth / confidence maps, previews, fused clouds and their metrics."""

from mscvp_lit.callbacks.test_export import TestTimeExport

__all__ = ["TestTimeExport"]
