"""Own photos -> MVSNet scene through COLMAP (``python -m mscvp_lit.colmap``; needs the ``colmap`` extra).

:mod:`~mscvp_lit.colmap.scene` writes the scene and needs only numpy; pycolmap is imported lazily by
:mod:`~mscvp_lit.colmap.reconstruct`.
"""

from mscvp_lit.colmap.scene import (
    SceneError,
    SparseScene,
    SparseView,
    depth_ranges,
    select_sources,
    view_selection_scores,
    write_scene,
)

__all__ = [
    "SceneError",
    "SparseScene",
    "SparseView",
    "depth_ranges",
    "select_sources",
    "view_selection_scores",
    "write_scene",
]
