"""Memory policies inside runs: the policy's choice reaches the memory, and a run with a policy
started from a random-policy step 1 ends as if it had trained step 1 itself."""

import numpy as np
import pytest
import torch
from conftest import TINY_2STEP, tiny_config

from clpr.engine.train import run_protocol
from clpr.errors import ClprError
from clpr.protocol import load_protocol


def _two_step(tiny_prepared, run, *extra):
    cfg = tiny_config(*extra)
    return run_protocol(cfg, load_protocol(TINY_2STEP), tiny_prepared, run, progress=False)


def _memory(run):
    state = torch.load(run / "checkpoints" / "step_2.pt", weights_only=False)
    return state["memory"]["pairs"]


def test_a_policy_run_from_a_random_step_1_equals_the_run_trained_whole(
    trained_run, tiny_prepared, tmp_path
):
    random_run = trained_run("method.name=kdf")
    full = _two_step(
        tiny_prepared, tmp_path / "full", "method.name=kdf", "memory.policy=loss_aware"
    )
    shared = _two_step(
        tiny_prepared,
        tmp_path / "shared",
        "method.name=kdf",
        "memory.policy=loss_aware",
        f"initial_from={random_run}",
    )
    np.testing.assert_array_equal(full, shared)
    assert _memory(tmp_path / "full") == _memory(tmp_path / "shared")
    assert _memory(tmp_path / "full") != _memory(random_run)  # the policy did choose
    # a memory chosen by a policy is no random draw: a random-policy run refuses to start there
    with pytest.raises(ClprError, match="chose its memory with policy loss_aware"):
        _two_step(tiny_prepared, tmp_path / "r2", f"initial_from={tmp_path / 'full'}")


def test_coverage_runs_and_unknown_policies_are_named(tiny_prepared, tmp_path):
    _two_step(tiny_prepared, tmp_path / "cov", "memory.policy=coverage")
    pairs = _memory(tmp_path / "cov")
    assert len(pairs) == 8 and {env for env, _, _ in pairs} == {"urban", "campus"}
    with pytest.raises(ClprError, match="config key 'memory.policy': unknown memory policy 'x'"):
        _two_step(tiny_prepared, tmp_path / "bad", "memory.policy=x")
    assert not (tmp_path / "bad").exists()
