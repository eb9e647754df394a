"""OmegaConf resolvers the app's config files use (registered by ``import mscvp_lit``)."""

from __future__ import annotations

from omegaconf import OmegaConf

SYNTHETIC_FOLDER = "mscvp_synthetic_folder"


def _synthetic_folder(
    num_train: int,
    num_val: int,
    num_test: int,
    views: int,
    lights: int,
    height: int,
    width: int,
    seed: int,
    layout: str,
) -> str:
    """``${mscvp_synthetic_folder:...}``: the cache folder name of a synthetic data set, from the same
    function the DataModule uses, so that config paths follow the generator version."""
    from mscvp_lit.data.datamodules import synthetic_folder_name

    return synthetic_folder_name(num_train, num_val, num_test, views, lights, height, width, seed, layout)


def register_resolvers() -> None:
    """Register every resolver once (a second import is a no-op)."""
    if not OmegaConf.has_resolver(SYNTHETIC_FOLDER):
        OmegaConf.register_new_resolver(SYNTHETIC_FOLDER, _synthetic_folder)
