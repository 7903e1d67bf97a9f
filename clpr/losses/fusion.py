"""Distilling KDF's fused descriptor old (+) new into one model of the backbone's width
(``kdf-compact``).

The fused descriptor retrieves by d_f^2 = d_old^2 + d_new^2 (Euclidean on the concatenation).
Its target here is concat(old, new) / sqrt(2): the same ranking, distances on the scale of either
model, so a student of width D can match them. Two terms: KDF's soft-rank L_RKD against it (the
order each query's neighbours come in is what retrieval uses) and Park et al.'s relational
distance loss (RKD-D, CVPR 2019): pairwise distances, each divided by the batch's mean, Huber.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F


def fused_target(old: torch.Tensor, new: torch.Tensor) -> torch.Tensor:
    return torch.cat([old, new], dim=1).detach() / math.sqrt(2.0)


def _normalised_distances(emb: torch.Tensor) -> torch.Tensor:
    n = len(emb)
    off = ~torch.eye(n, dtype=torch.bool, device=emb.device)
    d = torch.cdist(emb, emb)[off]
    return d / d.mean().clamp_min(1e-12)


def relational_distance_loss(student: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    if len(student) < 2:
        return student.sum() * 0.0
    with torch.no_grad():
        goal = _normalised_distances(target.float())
    return F.smooth_l1_loss(_normalised_distances(student), goal)
