"""Data-parallel training on ``torch.distributed`` (``torchrun``), one code path for 1..N processes.

How a global batch is trained on W processes so that the result equals one process training it:

* every rank draws the same global batch (same seeds: sampler, augmentation) and runs the
  trainable model (wrapped in ``DistributedDataParallel``) on its contiguous shard only;
* the shards' embeddings are gathered into the global batch; the rank's own rows keep their
  gradient, the other rows are constants (``gather_rows``). Every rank then computes the same
  global loss (batch-hard mining, contrastive queues and KD terms see the whole batch);
* the gradient of the global loss w.r.t. the model is the *sum* over ranks of what flows through
  each rank's own rows. DDP averages, so the loss is scaled by W before backward; modules that
  only see gathered tensors (methods' projectors) get the full gradient on every rank already,
  so theirs is divided back by W;
* batch norm uses the statistics of the whole global batch (``DistBatchNorm1d``: an all-reduce of
  sums with autograd; torch's SyncBatchNorm is GPU-only);
* frozen models (teacher, momentum key encoder) run on the global batch on every rank (no
  gradient, identical results; redundant compute, kept simple); evaluation runs on every rank
  (identical); only rank 0 writes the run folder, other ranks write to a scratch folder.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist
from torch import nn

from clpr.models.norm import DistBatchNorm1d
from clpr.models.output import ModelOutput


@dataclass(frozen=True)
class World:
    rank: int = 0
    size: int = 1
    local_rank: int = 0

    @property
    def main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.size > 1


def world_from_env() -> World:
    """The process's place, as ``torchrun`` exports it (one process: rank 0 of 1)."""
    size = int(os.environ.get("WORLD_SIZE", "1"))
    if size <= 1:
        return World()
    return World(int(os.environ["RANK"]), size, int(os.environ.get("LOCAL_RANK", "0")))


def setup(world: World, device: torch.device) -> None:
    """Join the process group (NCCL on CUDA, gloo on CPU) once per process."""
    if world.distributed and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")


def barrier(world: World) -> None:
    if world.distributed:
        dist.barrier()


def shard(n: int, world: World) -> tuple[int, int]:
    """Contiguous [start, stop) rows of a global batch of n for this rank (sizes differ by <= 1)."""
    base, extra = divmod(n, world.size)
    start = world.rank * base + min(world.rank, extra)
    return start, start + base + (1 if world.rank < extra else 0)


def gather_rows(local: torch.Tensor, n: int, world: World) -> torch.Tensor:
    """The global (n, ...) tensor from every rank's shard; gradient flows to the local rows."""
    if not world.distributed:
        return local
    sizes = [shard(n, World(r, world.size)) for r in range(world.size)]
    width = max(stop - start for start, stop in sizes)
    padded = local.new_zeros((width,) + local.shape[1:])
    padded[: len(local)] = local.detach()
    parts = [torch.empty_like(padded) for _ in range(world.size)]
    dist.all_gather(parts, padded)
    rows = [p[: stop - start] for p, (start, stop) in zip(parts, sizes)]
    rows[world.rank] = local
    return torch.cat(rows)


def sharded_rows(fn, x: torch.Tensor, world: World) -> torch.Tensor:
    """``fn(x)`` for a row-wise ``fn`` (no gradient: descriptors of frozen or eval-mode models),
    each rank computing its shard; batches smaller than the world are computed by every rank."""
    if not world.distributed or len(x) < world.size:
        return fn(x)
    start, stop = shard(len(x), world)
    return gather_rows(fn(x[start:stop]), len(x), world)


def convert_batch_norm(module: nn.Module) -> nn.Module:
    """Plain ``nn.BatchNorm1d`` layers -> ``DistBatchNorm1d`` with the same state (in place)."""
    for name, child in module.named_children():
        if type(child) is nn.BatchNorm1d:
            new = DistBatchNorm1d(
                child.num_features,
                child.eps,
                child.momentum,
                child.affine,
                child.track_running_stats,
            )
            new.load_state_dict(child.state_dict())
            setattr(module, name, new)
        else:
            convert_batch_norm(child)
    return module


def sharded_forward(module: nn.Module, clouds: torch.Tensor, world: World) -> ModelOutput:
    """``module`` on the global batch: this rank's shard, embeddings gathered (one process:
    simply ``module(clouds)``)."""
    if not world.distributed:
        return module(clouds)
    start, stop = shard(len(clouds), world)
    local = module(clouds[start:stop]).embedding
    return ModelOutput(gather_rows(local, len(clouds), world))


def unscale_global_gradients(modules, world: World) -> None:
    """Modules applied to gathered tensors (methods' projectors) hold the complete gradient on
    every rank: undo the world-size loss scale that the sharded backbone needs."""
    if world.distributed:
        for module in modules:
            for p in module.parameters():
                if p.grad is not None:
                    p.grad.div_(world.size)


def wrap(model: nn.Module, world: World, device: torch.device) -> nn.Module:
    """The module the training loop calls: DDP over the model when distributed."""
    if not world.distributed:
        return model
    ids = [device.index] if device.type == "cuda" else None
    return nn.parallel.DistributedDataParallel(model, device_ids=ids, broadcast_buffers=False)
