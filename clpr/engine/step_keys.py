"""The key of a trained step: a hash of everything that fixes the weights and the memory after
step t, and nothing else, so that two runs with one key can share the step (``StepStore``).

* Every step: the machine's numerics (CPU model, flags, kernels, GPU, resolved precision:
  ``clpr.machine.NUMERICS``), since another CPU gives other weights from the same seed.
* Step 1: the config as far as step 1 reads it (``step_one_config``: backbone, seed, batches,
  loss, augmentation, step-1 schedule, precision, memory size; not the method, whose step 1 is
  the place loss alone), the place-loss kind (triplet or contrastive), the environments it trains
  and the content of their training data, and how the memory was chosen: ``random``, or the
  policy and its parameters (a random draw serves every policy, which chooses again from the
  taken weights; a policy's own choice serves only that policy).
* Step t > 1: the key of step t - 1, the config as far as training reads it (the method's
  parameters resolved to their values, evaluation-only ones such as KDF's fusion left out, a
  method that trains as another named as that one: ``Method.trains_as``), the number of steps,
  and the step's environments and their data.

Where the data lies (``prepared``), where a run takes steps from (``initial_from``,
``steps_from``), the device a config names and what only observes (learning curves, checkpoint
frequency) are not part of a key. The data enters by content (clouds, positives, thresholds),
not by path or file size, so regenerated data of the same shape gets new keys.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict

import numpy as np

from clpr.config import RunConfig, step_one_config
from clpr.engine.twin import training_config
from clpr.protocol import Protocol
from clpr.training.mixing import Environment

_NOT_WEIGHTS = ("prepared", "protocol", "initial_from", "steps_from", "checkpoint", "device")


def _sha(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def data_sha256(env: Environment) -> str:
    """The content of an environment's training data: its clouds, scan names, neighbours and
    thresholds (what batches are drawn from)."""
    ts = env.train
    digest = hashlib.sha256()
    digest.update(json.dumps([ts.env, ts.rel_paths, ts.run_names], default=str).encode())
    digest.update(json.dumps(asdict(ts.thresholds), sort_keys=True, default=str).encode())
    for array in (env.clouds, ts.positives.indptr, ts.positives.indices,
                  ts.non_negatives.indptr, ts.non_negatives.indices, ts.runs):  # fmt: skip
        a = np.ascontiguousarray(array)
        digest.update(f"{a.dtype}{a.shape}".encode())
        digest.update(a.view(np.uint8).reshape(-1).data)
    return digest.hexdigest()


def memory_choice(cfg: RunConfig) -> str | dict:
    """How step 1's memory is chosen: ``random``, or the policy with its parameters."""
    if cfg.memory.policy == "random":
        return "random"
    return {"policy": cfg.memory.policy, "params": cfg.memory.policy_params}


def step_one_inputs(cfg: RunConfig, place_kind: str, protocol: Protocol, data: dict, choice,
                    machine: dict):  # fmt: skip
    """What step 1's key hashes (``choice``: ``memory_choice`` of the run that chose it)."""
    config = json.loads(step_one_config(cfg))
    for key in _NOT_WEIGHTS:
        config.pop(key, None)
    train = protocol.steps[0].train
    return {"step": 1, "config": config, "place_kind": place_kind, "train": list(train),
            "data": {name: data[name] for name in train}, "memory": choice,
            "machine": machine}  # fmt: skip


def later_inputs(cfg: RunConfig, protocol: Protocol, t: int, previous: str, data: dict,
                 machine: dict) -> dict:  # fmt: skip
    """What step ``t``'s key (0-based, t > 0) hashes; ``previous``: step t - 1's key."""
    config = training_config(cfg)
    for key in _NOT_WEIGHTS:
        config.pop(key, None)
    train = protocol.steps[t].train
    return {"step": t + 1, "previous": previous, "config": config,
            "steps": len(protocol.steps), "train": list(train),
            "data": {name: data[name] for name in train}, "machine": machine}  # fmt: skip


def data_of(protocol: Protocol, envs: dict[str, Environment]) -> dict[str, str]:
    """``data_sha256`` of every environment ``protocol`` trains."""
    return {name: data_sha256(envs[name]) for name in protocol.trained_environments()}


def step_key(cfg: RunConfig, place_kind: str, protocol: Protocol, t: int, data: dict,
             machine: dict, *, previous: str | None = None) -> tuple[str, dict]:  # fmt: skip
    """(key, inputs) of step ``t`` (0-based) for the run ``cfg``; ``data``: each trained
    environment's ``data_sha256`` (``data_of``); ``machine``: ``clpr.machine.numerics_of`` of
    where the step trains; ``previous``: the key of the state the step starts from (t > 0)."""
    if t == 0:
        inputs = step_one_inputs(cfg, place_kind, protocol, data, memory_choice(cfg), machine)
    else:
        inputs = later_inputs(cfg, protocol, t, previous, data, machine)
    return _sha(inputs), inputs


def step_keys(cfg: RunConfig, place_kind: str, protocol: Protocol, data: dict,
              machines: dict | list[dict]) -> list[tuple]:  # fmt: skip
    """(key, inputs) of every step, each chained on the one before; ``machines``: where each
    step trains (one dict: every step on that machine)."""
    per_step = machines if isinstance(machines, list) else [machines] * len(protocol.steps)
    out = []
    for t in range(len(protocol.steps)):
        previous = out[-1][0] if out else None
        out.append(step_key(cfg, place_kind, protocol, t, data, per_step[t], previous=previous))
    return out


def random_step_one(inputs: dict) -> tuple[str, dict]:
    """Step 1's (key, inputs) had its memory been drawn at random (the entry a run with another
    policy can take and choose from again)."""
    drawn = {**inputs, "memory": "random"}
    return _sha(drawn), drawn
