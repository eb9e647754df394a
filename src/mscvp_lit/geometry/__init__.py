"""Camera geometry: per-level intrinsics, plane-sweep projection, epipolar depth intervals."""

from mscvp_lit.geometry.cameras import level_intrinsics, pyramid_sizes
from mscvp_lit.geometry.epipolar import epipolar_depth_interval, epipolar_pixel_intervals
from mscvp_lit.geometry.homography import reference_to_source_projection, source_pixel_coordinates

__all__ = [
    "epipolar_depth_interval",
    "epipolar_pixel_intervals",
    "level_intrinsics",
    "pyramid_sizes",
    "reference_to_source_projection",
    "source_pixel_coordinates",
]
