"""A product of patch-CNN experts: several patch CNNs read the same ground their own way.

Under non-uniform light one patch CNN names shaded ground by its brightness (gravel in a
building's shade is called road until it is brightened 2.5 times), while the same net
without brightness (``local_norm_px``) loses the sunlit concrete that only its brightness
tells from road (docs/vision.md, section 7). Their errors differ, so their product is
better than either: each expert ``i`` gives class probabilities ``p_i`` and the product
of experts gives ``p ∝ prod_i p_i``, i.e. the sum of the experts' log-probabilities
followed by a softmax. A class any one expert rules out stays ruled out.

:class:`PatchCNNExperts` holds the experts, each a :class:`~trav_nets.nets.PatchCNN`
built from the arguments all experts share and its own (``experts``: by default the plain
net and the net without brightness at sigma 16 px), and is a net of the terrain_image
family like a single patch CNN:

* ``forward`` gives the dense maps: the sum of the experts' per-cell log-softmax as the
  class logits (a softmax of them is the product's probabilities), the mean of their
  standardised costs as the cost;
* ``patch_outputs`` gives one output per patch, each expert pooling its cells as its
  ``class_pool`` says before the product.

Training (``train_each``, the default): the terrain_image task gives each expert its own
loss on the same batch (:meth:`trav_nets.tasks.TerrainImageTask._losses`) and sums them,
which is training each expert alone on the same batches: an expert does not learn to lean
on another's mistakes. With ``train_each=False`` the task trains the product itself (one
loss on the combined logits). Validation, evaluation and the exported predictor read the
product either way.

The exported dense predictor runs every expert on every frame: its compute is the sum of
the experts' (about twice one net's for the default pair, ``benchmarks/dense_predictor.py``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, List  # noqa: UP035 (TorchScript's list types)

import torch
from torch import nn

from trav_nets.nets.patch_cnn import STRIDE, PatchCNN

#: the default experts: the plain patch CNN and the patch CNN without brightness
DEFAULT_EXPERTS: tuple[dict[str, Any], ...] = ({}, {"local_norm_px": 16.0})
#: PatchCNN arguments that must be the same in every expert: how a patch's class is read
#: from the dense map (evaluate.py and meta.json state one reading for the predictor)
SHARED_ONLY = ("class_pool", "class_window")


class PatchCNNExperts(nn.Module):
    """Normalised RGB ``(N, 3, H, W)`` -> the product of experts' dense ``(logits, cost)``.

    Args:
        num_classes: K >= 2 terrain classes.
        experts: one mapping per expert (at least two) of the PatchCNN arguments that are
            its own (e.g. ``{"local_norm_px": 16}``); ``{}``: the shared arguments alone.
        train_each: the task trains each expert on its own loss (module docstring); False:
            the product's loss.
        **shared: PatchCNN arguments of every expert (width, dropout, class_pool, ...);
            ``class_pool`` and ``class_window`` may only be given here.
    """

    family: ClassVar[str] = "terrain_image"
    stride: ClassVar[int] = STRIDE

    def __init__(
        self,
        num_classes: int,
        experts: Sequence[Mapping[str, Any]] = DEFAULT_EXPERTS,
        train_each: bool = True,
        **shared: Any,
    ) -> None:
        super().__init__()
        if isinstance(experts, (str, Mapping)) or len(experts) < 2:
            raise ValueError(
                "PatchCNNExperts: model.net_kwargs.experts must be a list of at least two "
                f"mappings of PatchCNN arguments (one per expert), got {experts!r}"
            )
        members: list[PatchCNN] = []
        self.expert_kwargs: list[dict[str, Any]] = []
        for i, own in enumerate(experts):
            if not isinstance(own, Mapping):
                raise ValueError(
                    f"PatchCNNExperts: model.net_kwargs.experts[{i}] must be a mapping of "
                    f"PatchCNN arguments, got {own!r}"
                )
            fixed = sorted(set(own) & set(SHARED_ONLY))
            if fixed:
                raise ValueError(
                    f"PatchCNNExperts: model.net_kwargs.experts[{i}] sets {fixed}: every "
                    "expert reads a patch's class the same way; set them in net_kwargs"
                )
            kwargs = {**shared, **dict(own)}
            try:
                members.append(PatchCNN(num_classes, **kwargs))
            except TypeError as err:  # an argument PatchCNN does not take
                raise ValueError(
                    f"PatchCNNExperts: model.net_kwargs.experts[{i}] = {dict(own)} with the "
                    f"shared {dict(shared)}: {err}"
                ) from err
            self.expert_kwargs.append(dict(own))
        self.members = nn.ModuleList(members)
        self.num_classes = int(num_classes)
        self.train_each = bool(train_each)
        self.class_pool = members[0].class_pool
        self.class_window = members[0].class_window
        # a class cell depends on the union of its experts' fields
        self.receptive_field_px = max(m.receptive_field_px for m in members)

    @staticmethod
    def output_size(height: int, width: int) -> tuple[int, int]:
        """Cells ``(ceil(H / 8), ceil(W / 8))`` of the maps of an (N, 3, H, W) input."""
        return PatchCNN.output_size(height, width)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Dense maps of normalised RGB ``x`` (N, 3, H, W).

        Returns:
            logits: (N, K, ceil(H / 8), ceil(W / 8)), the sum of the experts' class
                log-probabilities (its softmax is their normalised product).
            cost: (N, 1, ceil(H / 8), ceil(W / 8)), the mean of their normalised costs.
        """
        logits: List[torch.Tensor] = []  # noqa: UP006
        costs: List[torch.Tensor] = []  # noqa: UP006
        for member in self.members:
            member_logits, cost = member(x)
            logits.append(member_logits)
            costs.append(cost)
        return combine_experts(logits, costs)

    def patch_outputs(
        self, x: torch.Tensor, margin_px: int = 0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One output per patch: (N, K) the sum of the experts' log-probabilities of their
        own pooled logits (:meth:`PatchCNN.patch_outputs`), (N,) the mean of their costs."""
        outputs = [m.patch_outputs(x, margin_px) for m in self.members]
        return combine_experts([o[0] for o in outputs], [o[1] for o in outputs])


def combine_experts(
    logits: List[torch.Tensor],  # noqa: UP006 (TorchScript scripts it from forward)
    costs: List[torch.Tensor],  # noqa: UP006
) -> tuple[torch.Tensor, torch.Tensor]:
    """The product of experts of (N, K, ...) class logits (the sum of their log-softmax
    over dim 1) and the mean of their (N, ...) costs."""
    log_p = torch.stack([torch.log_softmax(v, dim=1) for v in logits]).sum(0)
    return log_p, torch.stack(costs).mean(0)
