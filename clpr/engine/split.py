"""Memory-bounded training step: the backbone's backward pass for a batch in chunks.

A batch-all triplet loss needs every embedding of the batch at once, but the backbone's
activations for the backward pass need not be kept for all clouds together (PointNetVLAD keeps
~136 MB per 4096-point cloud: a batch of 256 needs ~36 GB). ``forward`` runs the backbone chunk
by chunk without a graph and hands out the embeddings as one leaf tensor; the losses are computed
and back-propagated to that leaf as usual; ``backward`` then runs each chunk again with a graph
and back-propagates the leaf's gradient through it (MinkLoc3D's ``batch_split_size``, the
"multistaged backprop" of MinkLoc3Dv2). The parameter gradients equal those of running the chunks
with a graph and concatenating; what changes against the whole batch is only that batch norm
normalises each chunk on its own. Recomputing costs one extra forward pass per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from clpr.models.output import ModelOutput


@dataclass
class SplitPass:
    """What ``backward`` needs: the module, the chunks, their RNG states and the leaf."""

    module: nn.Module
    chunks: tuple[torch.Tensor, ...]
    rng_states: list[torch.Tensor]
    buffers: dict[str, torch.Tensor]  # batch-norm statistics after the first pass
    embedding: torch.Tensor  # the leaf the losses were computed on


def forward(module: nn.Module, clouds: torch.Tensor, chunk: int) -> tuple[ModelOutput, SplitPass]:
    """``module`` on ``clouds`` in chunks of ``chunk`` clouds, without keeping activations."""
    chunks = torch.split(clouds, chunk)
    rng_states, parts = [], []
    with torch.no_grad():
        for part in chunks:
            rng_states.append(_rng_state(part.device))  # dropout draws again the same masks
            parts.append(module(part).embedding)
    buffers = {name: b.detach().clone() for name, b in module.named_buffers()}
    leaf = torch.cat(parts).requires_grad_(True)
    return ModelOutput(leaf), SplitPass(module, chunks, rng_states, buffers, leaf)


def backward(split: SplitPass) -> None:
    """After the losses' backward: the leaf's gradient through the backbone, chunk by chunk."""
    grad = split.embedding.grad
    if grad is None:  # no loss term used the embeddings
        return
    device = split.embedding.device
    after = _rng_state(device)  # draws made since the first pass (by the losses) stay made
    start = 0
    for part, state in zip(split.chunks, split.rng_states):
        _set_rng_state(state, part.device)
        out = split.module(part).embedding
        out.backward(grad[start : start + len(part)])
        start += len(part)
    with torch.no_grad():  # the second pass must not count in the running statistics again
        for name, b in split.module.named_buffers():
            b.copy_(split.buffers[name])
    _set_rng_state(after, device)


def _rng_state(device: torch.device):
    if device.type == "cuda":
        return torch.cuda.get_rng_state(device)
    return torch.get_rng_state()


def _set_rng_state(state, device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.set_rng_state(state, device)
    else:
        torch.set_rng_state(state)
