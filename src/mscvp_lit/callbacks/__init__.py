"""Test-time callbacks: depth / confidence export, previews, fusion and point-cloud evaluation."""

from mscvp_lit.callbacks.test_writer import TestTimeWriter

__all__ = ["TestTimeWriter"]
