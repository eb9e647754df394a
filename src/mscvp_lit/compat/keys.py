"""Parameter-name mapping between the official CVP-MVSNet / MSCVP-MVSNet state dicts and PyramidMVSNet."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Literal

Variant = Literal["cvp_mvsnet", "mscvp_mvsnet"]
VARIANTS: tuple[str, ...] = ("cvp_mvsnet", "mscvp_mvsnet")

_FEATURE_LAYERS = ("aa", "ba", "bb", "bc", "bd", "be", "bf", "bg", "bh")
_UNET_BLOCKS = (
    ("enc0.0.", "conv0."),
    ("enc0.1.", "conv0a."),
    ("enc1.0.", "conv1."),
    ("enc1.1.", "conv2."),
    ("enc1.2.", "conv2a."),
    ("enc2.0.", "conv3."),
    ("enc2.1.", "conv4."),
    ("enc2.2.", "conv4a."),
    ("dec1.conv.", "conv5.0."),
    ("dec1.bn.", "conv5.1."),
    ("dec0.conv.", "conv6.0."),
    ("dec0.bn.", "conv6.1."),
    ("head.", "prob0."),
)


def check_variant(variant: str) -> None:
    if variant not in VARIANTS:
        raise ValueError(f"unknown official variant {variant!r}; expected one of {VARIANTS}")


def prefix_table(variant: str) -> list[tuple[str, str]]:
    """(project prefix, official prefix) pairs; a prefix ending without '.' is an exact name."""
    check_variant(variant)
    table = [
        (f"feature.layers.{2 * i}.", f"featurePyramid.conv0{name}.0.")
        for i, name in enumerate(_FEATURE_LAYERS)
    ]
    unets = (
        [("regularizers.shared.", "cost_reg_refine.")]
        if variant == "cvp_mvsnet"
        else [
            ("regularizers.long_range.", "cost_reg_longrange."),
            ("regularizers.refine.", "cost_reg_refine."),
        ]
    )
    for ours, theirs in unets:
        table += [(ours + a, theirs + b) for a, b in _UNET_BLOCKS]
    if variant == "mscvp_mvsnet":
        table += [
            ("plan.levels.1.strategy.gamma", "gamma_s2"),
            ("plan.levels.1.strategy.beta", "beta_s2"),
            ("auf.alpha_c", "confidence_gamma"),
            ("auf.beta_c", "confidence_beta"),
            ("auf.head.0.", "conf_est_net_stage2.conf_net.0.0."),
            ("auf.head.1.", "conf_est_net_stage2.conf_net.0.1."),
            ("auf.head.3.", "conf_est_net_stage2.conf_net.1."),
        ]
    return table


def _translate(key: str, table: Iterable[tuple[str, str]]) -> str | None:
    for src, dst in table:
        if src.endswith("."):
            if key.startswith(src):
                return dst + key[len(src) :]
        elif key == src:
            return dst
    return None


def project_to_official_key(variant: str, key: str) -> str | None:
    """Official name of a PyramidMVSNet state-dict key (None if it has no official counterpart)."""
    return _translate(key, prefix_table(variant))


def official_to_project_key(variant: str, key: str) -> str | None:
    """PyramidMVSNet name of an official state-dict key (None if unknown)."""
    return _translate(key, [(b, a) for a, b in prefix_table(variant)])


def strip_module_prefix(state_dict: Mapping[str, object]) -> dict[str, object]:
    """Remove the ``module.`` prefix that ``nn.DataParallel`` adds (if every key has it)."""
    keys = list(state_dict)
    if keys and all(k.startswith("module.") for k in keys):
        return {k[len("module.") :]: v for k, v in state_dict.items()}
    return dict(state_dict)
