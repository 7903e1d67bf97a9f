"""What a number was measured on: the CPU (model and the instruction sets that change speed and
rounding), torch's thread count and the device. Recorded with every result, because the same
seed gives slightly different numbers on an AVX-512 Xeon and an AVX2-only EPYC."""

from __future__ import annotations

import platform
from pathlib import Path

# The flags that select different matmul / convolution kernels (and so different rounding).
KERNEL_FLAGS = ("avx2", "fma", "avx512f", "avx512_vnni", "avx512_bf16", "amx_tile", "amx_bf16")


def cpu_model(cpuinfo: str | None = None) -> str:
    text = _cpuinfo() if cpuinfo is None else cpuinfo
    for line in text.splitlines():
        if line.lower().startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine() or "unknown"


def cpu_id(cpuinfo: str | None = None) -> str | None:
    """``family F model M stepping S`` of the first CPU (x86 /proc/cpuinfo), None elsewhere: a
    virtual machine may show only ``AMD EPYC`` as the model name, for two generations alike."""
    text = _cpuinfo() if cpuinfo is None else cpuinfo
    fields = {}
    for line in text.split("\n\n", 1)[0].splitlines():
        key, _, value = line.partition(":")
        fields[key.strip().lower()] = value.strip()
    parts = [(name, fields.get(key)) for name, key in
             (("family", "cpu family"), ("model", "model"), ("stepping", "stepping"))]  # fmt: skip
    if any(value is None for _, value in parts):
        return None
    return " ".join(f"{name} {value}" for name, value in parts)


def cpu_flags(cpuinfo: str | None = None) -> list[str]:
    """The ``KERNEL_FLAGS`` this CPU has, in that order."""
    text = _cpuinfo() if cpuinfo is None else cpuinfo
    for line in text.splitlines():
        if line.lower().startswith("flags"):
            have = set(line.split(":", 1)[1].split())
            return [f for f in KERNEL_FLAGS if f in have]
    return []


def _cpuinfo() -> str:
    try:
        return Path("/proc/cpuinfo").read_text()
    except OSError:  # not Linux
        return ""


def describe(device: str, *, precision: str | None = None) -> dict:
    """The machine as a record field: CPU model, kernel flags and the kernels torch uses, torch
    threads, device; with ``precision``, the resolved precision too (``precision: auto`` is bf16
    on one machine, fp32 on another, so a step's entry names it)."""
    import os

    import torch

    from clpr import allocator

    gpu = None
    if str(device).startswith("cuda") and torch.cuda.is_available():
        gpu = torch.cuda.get_device_name(torch.device(device))
    return {
        "cpu": cpu_model(),
        # not in NUMERICS: the flags and kernels decide the rounding (a second AVX-512 EPYC
        # repeated a step 1 to the bit, docs/sweeps.md); recorded to tell generations apart
        "cpu_id": cpu_id(),
        "cpu_flags": cpu_flags(),
        # the vectorised kernels torch dispatches to (ATEN_CPU_CAPABILITY can lower them)
        "kernels": torch.backends.cpu.get_cpu_capability(),
        "threads": torch.get_num_threads(),
        "device": str(device),
        "gpu": gpu,
        # which GPUs the process was given (a sweep worker's one; None: not restricted)
        "visible_devices": os.environ.get("CUDA_VISIBLE_DEVICES"),
        "torch": torch.__version__,
        "allocator": allocator.state(),  # changes speed, not numbers (clpr/allocator.py)
        **({"precision": precision} if precision is not None else {}),
    }


# What of a machine decides a run's numbers (the same seed gives other weights where one of
# these differs): threads, the allocator and the torch build's speed do not enter.
NUMERICS = ("cpu", "cpu_flags", "kernels", "gpu", "precision")


def numerics_of(entry: dict) -> dict:
    """The ``NUMERICS`` fields of a step-log entry (``describe`` plus ``precision``)."""
    return {key: entry.get(key) for key in NUMERICS}

