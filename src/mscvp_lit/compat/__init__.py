"""Compatibility with the official CVP-MVSNet and MSCVP-MVSNet code.

- :class:`OfficialModel`: the official ``network(args)`` interface (official state-dict keys, forward
  arguments and output dict), computed by the project's own components in faithful settings.
- :func:`official_loss`: the official training losses.
- :func:`load_official_checkpoint`, :func:`convert_official_checkpoint`: legacy checkpoints
  (``python -m mscvp_lit.compat convert OFFICIAL.ckpt OUT.ckpt --variant mscvp_mvsnet``); evaluate a
  converted checkpoint with ``model/net=cvp_official`` or ``model/net=mscvp_official``.
"""

from mscvp_lit.compat.builders import faithful_network, official_net_config
from mscvp_lit.compat.checkpoint import (
    FAITHFUL_NET_CONFIG,
    convert_official_checkpoint,
    load_official_checkpoint,
)
from mscvp_lit.compat.keys import (
    VARIANTS,
    official_to_project_key,
    project_to_official_key,
    strip_module_prefix,
)
from mscvp_lit.compat.loss import official_loss, official_loss_terms
from mscvp_lit.compat.model import OfficialModel, official_to_project_state_dict

__all__ = [
    "FAITHFUL_NET_CONFIG",
    "VARIANTS",
    "OfficialModel",
    "convert_official_checkpoint",
    "faithful_network",
    "load_official_checkpoint",
    "official_loss",
    "official_loss_terms",
    "official_net_config",
    "official_to_project_key",
    "official_to_project_state_dict",
    "project_to_official_key",
    "strip_module_prefix",
]
