"""Built-in synthetic MVS scenes: procedural textured primitives, exact depth, DTU-like cameras and
lights, written in the DTU and BlendedMVS layouts with DTU point-cloud ground truth.

``python -m mscvp_lit.data.synthetic --out DIR --scenes N --layout dtu|blendedmvs`` writes them to DIR;
:func:`ensure_generated` caches them under ``<cache>/<params hash>``.
"""

from .generate import SyntheticParams, ensure_generated, generate, scan_name

__all__ = ["SyntheticParams", "ensure_generated", "generate", "scan_name"]
