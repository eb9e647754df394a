"""``OfficialModel``: the official networks' interface, computed by the project's own components."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torch import Tensor, nn

from mscvp_lit.compat.builders import faithful_network
from mscvp_lit.compat.keys import (
    check_variant,
    official_to_project_key,
    project_to_official_key,
    strip_module_prefix,
)


def official_to_project_state_dict(
    variant: str, state_dict: Mapping[str, Tensor], expected: list[str]
) -> dict[str, Tensor]:
    """Rename an official state dict to PyramidMVSNet keys; strict about missing and unexpected keys.

    Args:
        variant: "cvp_mvsnet" or "mscvp_mvsnet".
        state_dict: official keys, with or without the ``module.`` prefix.
        expected: the PyramidMVSNet state-dict keys that must all be provided.
    Raises:
        RuntimeError: listing every missing and unexpected key.
    """
    check_variant(variant)
    renamed: dict[str, Tensor] = {}
    unexpected: list[str] = []
    for key, value in strip_module_prefix(state_dict).items():
        ours = official_to_project_key(variant, key)
        if ours is None or ours not in expected:
            unexpected.append(key)
        else:
            renamed[ours] = value  # type: ignore[assignment]
    missing = [project_to_official_key(variant, k) or k for k in expected if k not in renamed]
    if missing or unexpected:
        keys = [str(k).removeprefix("module.") for k in state_dict]
        # the other variant's file: MSCVP-MVSNet adds the long-range regulariser to CVP-MVSNet's keys
        other = "mscvp_mvsnet" if any(k.startswith("cost_reg_longrange.") for k in keys) else "cvp_mvsnet"
        official = any(k.startswith("featurePyramid.") for k in keys)
        advice = (
            f"; it looks like a {other} state dict: use --variant {other}"
            if official and other != variant
            else ""
        )
        raise RuntimeError(
            f"official {variant} state dict does not match: missing keys {missing[:4]}{_more(missing)}, "
            f"unexpected keys {unexpected[:4]}{_more(unexpected)}{advice}"
        )
    return renamed


def _more(keys: list[str], shown: int = 4) -> str:
    return f" and {len(keys) - shown} more" if len(keys) > shown else ""


class OfficialModel(nn.Module):
    """Drop-in replacement for the official ``network(args)`` (CVP-MVSNet or MSCVP-MVSNet).

    Args:
        variant: "cvp_mvsnet" or "mscvp_mvsnet".
        nsrc: number of source views used (``args.nsrc``).
        nscale: number of pyramid levels (``args.nscale``).
        mode: ``args.mode``, "train" (fixed DHS3 interval) or "test" (geometric interval).

    ``load_state_dict`` takes official keys; ``official_state_dict`` / ``official_grads`` return official
    names. The network itself is ``self.net``, a faithful :class:`~mscvp_lit.models.network.PyramidMVSNet`.
    """

    def __init__(self, variant: str, nsrc: int, nscale: int, mode: str) -> None:
        super().__init__()
        check_variant(variant)
        if nsrc < 1:
            raise ValueError(f"nsrc must be >= 1, got {nsrc}")
        self.variant = variant
        self.nsrc = nsrc
        self.nscale = nscale
        self.mode = mode
        self.net = faithful_network(variant, nscale, mode)

    # -- weights ---------------------------------------------------------------------------------------
    def load_state_dict(self, state_dict: Mapping[str, Any], strict: bool = True, assign: bool = False):  # type: ignore[override]
        """Load an official state dict (``module.`` prefix allowed); strict by default.

        A state dict of this module itself (keys ``net.*``) is also accepted.
        """
        keys = list(state_dict)
        if keys and all(k.startswith("net.") for k in keys):
            return super().load_state_dict(state_dict, strict=strict, assign=assign)
        expected = list(self.net.state_dict())
        renamed: dict[str, Any]
        if strict:
            renamed = official_to_project_state_dict(self.variant, state_dict, expected)
        else:
            renamed = {}
            for key, value in strip_module_prefix(state_dict).items():
                ours = official_to_project_key(self.variant, key)
                if ours is not None:
                    renamed[ours] = value
        return self.net.load_state_dict(renamed, strict=strict, assign=assign)

    def official_state_dict(self) -> dict[str, Tensor]:
        """The weights (and BN buffers) under the official key names."""
        out: dict[str, Tensor] = {}
        for key, value in self.net.state_dict().items():
            name = project_to_official_key(self.variant, key)
            if name is None:
                raise RuntimeError(f"parameter {key!r} has no official name for {self.variant}")
            out[name] = value
        return out

    def official_grads(self) -> dict[str, Tensor | None]:
        """Official parameter name -> current ``.grad``."""
        return {
            project_to_official_key(self.variant, name) or name: param.grad
            for name, param in self.net.named_parameters()
        }

    # -- forward ---------------------------------------------------------------------------------------
    def forward(
        self,
        ref_img: Tensor,
        src_imgs: Tensor,
        ref_in: Tensor,
        src_in: Tensor,
        ref_ex: Tensor,
        src_ex: Tensor,
        depth_min: Tensor,
        depth_max: Tensor,
    ) -> dict[str, Any]:
        """The official forward arguments and outputs.

        Args:
            ref_img [B,3,H,W], src_imgs [B,nsrc,3,H,W], ref_in [B,3,3], src_in [B,nsrc,3,3],
            ref_ex [B,4,4], src_ex [B,nsrc,4,4] world-to-camera, depth_min / depth_max [B] (float64).
        Returns:
            ``depth_est_list`` (finest first) and ``prob_confidence`` [B,H,W]; for MSCVP also
            ``depth_index`` [B,32,h,w] (level L-2 hypotheses), ``cost_volumn`` [prob [B,32,h,w]],
            ``confidences`` [[B,1,h,w]] and ``variances`` [[B,1,h,w]].
        """
        if src_imgs.shape[1] < self.nsrc:
            raise ValueError(f"src_imgs holds {src_imgs.shape[1]} views but nsrc is {self.nsrc}")
        n = self.nsrc
        images = torch.cat((ref_img.unsqueeze(1), src_imgs[:, :n]), dim=1)
        intrinsics = torch.cat((ref_in.unsqueeze(1), src_in[:, :n]), dim=1)
        extrinsics = torch.cat((ref_ex.unsqueeze(1), src_ex[:, :n]), dim=1)
        output = self.net(images, intrinsics, extrinsics, depth_min, depth_max, num_levels=self.nscale)
        levels = output["levels"][::-1]  # the official lists are finest first
        result: dict[str, Any] = {
            "depth_est_list": [lv["depth"] for lv in levels],
            "prob_confidence": output["confidence"],
        }
        if self.variant == "mscvp_mvsnet" and self.nscale >= 2:
            band = levels[self.nscale - 2]
            result["depth_index"] = band["hypotheses"]
            result["cost_volumn"] = [band["prob"]]
            result["confidences"] = [band["auf_confidence"].unsqueeze(1)]
            result["variances"] = [band["auf_sigma"].unsqueeze(1)]
        result["network_output"] = output
        return result
