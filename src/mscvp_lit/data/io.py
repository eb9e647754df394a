"""The data package's view of the file formats layer: the readers and writers of :mod:`mscvp_lit.formats`
and :class:`~mscvp_lit.errors.DataFormatError`, under the names the ``data`` modules import them by.
Code outside ``data/`` imports :mod:`mscvp_lit.formats` and :mod:`mscvp_lit.errors` directly."""

from mscvp_lit.errors import DEFAULT_DATA_HINT, DataFormatError
from mscvp_lit.formats import (
    DTU_NUM_DEPTH_PLANES,
    CameraFile,
    atomic_open,
    check_camera,
    format_cam_file,
    pair_line_numbers,
    read_cam_file,
    read_image,
    read_image_size,
    read_pair_file,
    read_pfm,
    read_pfm_header,
    read_scan_list,
    write_bytes_atomic,
    write_cam_file,
    write_image,
    write_pair_file,
    write_pfm,
    write_scan_list,
)

__all__ = [
    "DEFAULT_DATA_HINT",
    "DTU_NUM_DEPTH_PLANES",
    "CameraFile",
    "DataFormatError",
    "atomic_open",
    "check_camera",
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
    "write_scan_list",
]
