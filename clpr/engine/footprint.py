"""Will the largest batch fit? The activation memory a backbone keeps for its backward pass.

Batch expansion grows the batch up to ``batch.max`` during training, and a backbone keeps its
activations for every cloud of a batch until the backward pass (PointNetVLAD: 103 MiB saved
per 4096-point cloud, ~136 MB of peak memory, so 256 clouds need ~35 GB). A run that passes the
machine's memory is killed hours in, so before each step's training the engine measures the
per-cloud footprint on two of the step's clouds and warns if ``batch.max`` cannot fit. The
measurement counts the tensors autograd saves for the backward pass
(``torch.autograd.graph.saved_tensors_hooks``), each storage once, without the model's own
parameters and buffers: exact, on any device, with no allocator statistics needed; the peak of
a training step is that times a measured factor (``PEAK_OVER_SAVED``).
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import torch
from torch import nn

from clpr.errors import ClprWarning

PROBE_CLOUDS = 2
# The backward pass needs more than the saved tensors (their gradients, temporaries): PointNetVLAD
# on the CPU peaked at 16.9 GB RSS at batch 113, 12.2 GB of it saved tensors (113 x 103 MiB):
# 1.39x, ~1.3x without the process's own memory (docs/benchmarks.md, "Training memory").
PEAK_OVER_SAVED = 1.3


def saved_bytes_per_cloud(model: nn.Module, clouds: torch.Tensor) -> int:
    """Bytes autograd keeps for the backward pass of ``model(clouds)``, per cloud.

    Runs one forward pass in training mode and leaves no trace: batch-norm statistics and the
    torch random streams are restored, and no gradient is computed."""
    own = {t.untyped_storage().data_ptr() for t in [*model.parameters(), *model.buffers()]}
    seen: dict[int, int] = {}

    def pack(t: torch.Tensor) -> torch.Tensor:
        storage = t.untyped_storage()
        if storage.data_ptr() not in own:
            seen[storage.data_ptr()] = storage.nbytes()
        return t

    buffers = {name: b.detach().clone() for name, b in model.named_buffers()}
    was_training = model.training
    devices = [clouds.device] if clouds.device.type == "cuda" else []
    try:
        model.train()
        with torch.random.fork_rng(devices=devices):
            with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
                model(clouds)
    finally:
        model.train(was_training)
        with torch.no_grad():
            for name, b in model.named_buffers():
                b.copy_(buffers[name])
    return math.ceil(sum(seen.values()) / max(len(clouds), 1))


def available_bytes(device: torch.device) -> int | None:
    """Memory free for this process on ``device`` (None where it cannot be read): on the CPU
    the machine's, or its container's / batch job's (cgroup) if that is less."""
    if device.type == "cuda":
        return int(torch.cuda.mem_get_info(device)[0])
    known = [b for b in (_meminfo_available(), cgroup_available()) if b is not None]
    return min(known) if known else None


def _meminfo_available(meminfo: Path = Path("/proc/meminfo")) -> int | None:
    try:  # MemAvailable counts reclaimable caches, unlike SC_AVPHYS_PAGES
        for line in meminfo.read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


# (limit, usage, stat, reclaimable-cache key) of cgroup v2 and v1, as Docker counts free memory
_CGROUPS = (
    ("memory.max", "memory.current", "memory.stat", "inactive_file"),
    (
        "memory/memory.limit_in_bytes",
        "memory/memory.usage_in_bytes",
        "memory/memory.stat",
        "total_inactive_file",
    ),
)


def cgroup_available(root: Path = Path("/sys/fs/cgroup")) -> int | None:
    """Limit minus usage (without reclaimable page cache) of this process's memory cgroup, the
    limit a container or a SLURM ``--mem`` job kills at; None when unlimited or unreadable."""
    for limit_name, usage_name, stat_name, cache_key in _CGROUPS:
        if not (root / limit_name).is_file():
            continue
        try:
            limit = (root / limit_name).read_text().strip()
            if limit == "max" or int(limit) >= 2**60:  # v1 writes "unlimited" as ~2^63
                return None
            usage = int((root / usage_name).read_text())
            stat = dict(
                line.split()[:2] for line in (root / stat_name).read_text().splitlines() if line
            )
            return max(int(limit) - usage + int(stat.get(cache_key, 0)), 0)
        except (OSError, ValueError):
            return None
    return None


def clouds_per_pass(batch_max: int, split: int, world_size: int) -> int:
    """The most clouds one backbone pass of one process holds activations for."""
    per_rank = math.ceil(batch_max / max(world_size, 1))
    return min(per_rank, split) if split else per_rank


def batch_memory_warning(
    per_cloud: int, batch_max: int, split: int, world_size: int, available: int | None
) -> str | None:
    """A one-line warning when the largest batch's activations exceed the free memory."""
    if available is None:
        return None
    clouds = clouds_per_pass(batch_max, split, world_size)
    needed = PEAK_OVER_SAVED * per_cloud * clouds
    if needed <= available:
        return None
    fits = int(available // (PEAK_OVER_SAVED * max(per_cloud, 1)))
    return (
        f"config key 'batch.max': a training pass of {clouds} clouds needs ~"
        f"{needed / 2**30:.1f} GiB ({per_cloud / 2**20:.0f} MiB of saved activations per cloud) "
        f"but {available / 2**30:.1f} GiB is free; batch expansion would run out of memory past "
        f"~{fits} clouds: lower batch.max or set batch.split (docs/scale-out.md)"
    )


def warn_if_cannot_fit(
    where: str, per_cloud: int, batch_max: int, split: int, world_size: int, device: torch.device
) -> None:
    """``batch_memory_warning`` against the free memory of ``device``, as a ``ClprWarning``
    that starts with ``where`` (e.g. the protocol step)."""
    message = batch_memory_warning(per_cloud, batch_max, split, world_size, available_bytes(device))
    if message:
        warnings.warn(f"{where}: {message}", ClprWarning, stacklevel=3)
