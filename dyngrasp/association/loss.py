"""The paper's training objective: supervised contrastive loss (Khosla et al. 2020) between
the grasps of two clouds, positives where the grasp distance is at most sigma."""

from __future__ import annotations

import torch


def correspondence(f1: torch.Tensor, f2: torch.Tensor) -> torch.Tensor:
    """(N1, N2) cosine similarities of two sets of feature rows."""
    f1 = torch.nn.functional.normalize(f1, dim=1)
    f2 = torch.nn.functional.normalize(f2, dim=1)
    return f1 @ f2.T


def supervised_contrastive(f1: torch.Tensor, f2: torch.Tensor, positive: torch.Tensor,
                           tau: float) -> torch.Tensor:
    """Mean over the anchors of cloud 1 that have a positive in cloud 2 of
    -1/|P(i)| sum_P log softmax_j(s_ij / tau); positive (N1, N2) bool. Zero with no anchors."""
    has = positive.any(dim=1)
    if not bool(has.any()):
        return f1.sum() * 0.0
    logits = correspondence(f1[has], f2) / tau
    logp = logits - torch.logsumexp(logits, dim=1, keepdim=True)
    pos = positive[has].float()
    return (-(logp * pos).sum(1) / pos.sum(1)).mean()
