"""The data package's view of the file formats layer: every reader and writer of :mod:`mscvp_lit.formats`
and the errors of :mod:`mscvp_lit.errors` (``DataFormatError``), under the names the ``data`` modules
import them by (``from .io import read_pfm``). Code outside ``data/`` imports those two directly."""

from mscvp_lit.errors import *  # noqa: F403 (their __all__ is this module's)
from mscvp_lit.formats import *  # noqa: F403
