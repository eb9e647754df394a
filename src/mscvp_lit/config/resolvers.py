"""OmegaConf resolvers the app's config files use (registered by ``import mscvp_lit``)."""

from __future__ import annotations

from typing import Any

from omegaconf import OmegaConf

SYNTHETIC_FOLDER = "mscvp_synthetic_folder"


def _synthetic_folder(*args: Any) -> str:
    """``${mscvp_synthetic_folder:...}``: :func:`~mscvp_lit.data.datasets.synthetic.synthetic_folder_name` of
    the same arguments, so that config paths follow the generator version (imported on first use:
    the package import stays light)."""
    from mscvp_lit.data.datasets.synthetic import synthetic_folder_name

    return synthetic_folder_name(*args)


def register_resolvers() -> None:
    """Register every resolver once (a second import is a no-op)."""
    if not OmegaConf.has_resolver(SYNTHETIC_FOLDER):
        OmegaConf.register_new_resolver(SYNTHETIC_FOLDER, _synthetic_folder)
