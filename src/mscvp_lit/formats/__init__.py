"""File formats, without torch or configuration: atomic writes, PFM maps, MVSNet camera and pair files,
images (and their size from the header), scan lists and PLY point clouds.

Every reader validates what it reads and raises :class:`~mscvp_lit.errors.DataFormatError` naming the file
(and the line where there is one) and the problem. Every writer writes to a temporary file next to the
target and renames it into place, so an interrupted write never leaves a half-written file behind.

``atomic``: :func:`atomic_open`, :func:`write_bytes_atomic`, :func:`current_umask`. ``pfm``, ``cameras``, ``pairs``, ``images``,
``scan_lists``, ``ply``: one format each; ``json_values``: :func:`finite_or_none` (NaN and inf as null).
"""

from mscvp_lit.formats.atomic import atomic_open, current_umask, write_bytes_atomic
from mscvp_lit.formats.cameras import (
    DTU_NUM_DEPTH_PLANES,
    CameraFile,
    check_camera,
    format_cam_file,
    read_cam_file,
    write_cam_file,
)
from mscvp_lit.formats.images import read_image, read_image_size, write_image
from mscvp_lit.formats.json_values import finite_or_none
from mscvp_lit.formats.pairs import pair_line_numbers, read_pair_file, write_pair_file
from mscvp_lit.formats.pfm import read_pfm, read_pfm_header, write_pfm
from mscvp_lit.formats.ply import write_ply
from mscvp_lit.formats.scan_lists import read_scan_list, write_scan_list

__all__ = [
    "DTU_NUM_DEPTH_PLANES",
    "CameraFile",
    "atomic_open",
    "check_camera",
    "current_umask",
    "finite_or_none",
    "format_cam_file",
    "pair_line_numbers",
    "read_cam_file",
    "read_image",
    "read_image_size",
    "read_pair_file",
    "read_pfm",
    "read_pfm_header",
    "read_scan_list",
    "write_bytes_atomic",
    "write_cam_file",
    "write_image",
    "write_pair_file",
    "write_pfm",
    "write_ply",
    "write_scan_list",
]
