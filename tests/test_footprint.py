"""The activation-memory check before training: exact saved bytes, no trace, the warning."""

import pytest
import torch
from conftest import TINY_2STEP
from torch import nn

from clpr.engine import footprint
from clpr.errors import ClprWarning


class _LinearRelu(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.linear = nn.Linear(3, 8)

    def forward(self, x):
        return torch.relu(self.linear(x))


def test_saved_bytes_are_the_activations_per_cloud_without_the_weights():
    x = torch.rand(2, 50, 3)
    # Linear keeps its input, relu its output; the weight is the model's own and not counted
    expected = 50 * (3 + 8) * 4
    assert footprint.saved_bytes_per_cloud(_LinearRelu(), x) == expected


def test_a_tensor_saved_twice_counts_once():
    class ScaledSquare(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.scale = nn.Parameter(torch.ones(3, dtype=torch.float64))

        def forward(self, x):
            y = x * self.scale  # saves x (for the scale's gradient)
            return y * y  # saves y for both operands

    x = torch.rand(4, 10, 3, dtype=torch.float64)
    assert footprint.saved_bytes_per_cloud(ScaledSquare(), x) == 2 * 10 * 3 * 8


def test_the_probe_leaves_no_trace():
    model = nn.Sequential(nn.Linear(3, 16), nn.BatchNorm1d(5), nn.Dropout(0.5), nn.Linear(16, 4))
    model.eval()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    x = torch.rand(2, 5, 3)
    rng = torch.get_rng_state()
    assert footprint.saved_bytes_per_cloud(model, x) > 0
    assert not model.training  # its mode is given back
    for k, v in model.state_dict().items():
        assert torch.equal(v, before[k]), k  # running statistics and num_batches_tracked
    assert torch.equal(torch.get_rng_state(), rng)  # dropout's draws did not move the stream
    assert all(p.grad is None for p in model.parameters())


def test_the_warning_names_the_key_and_what_would_fit():
    mib, gib = 2**20, 2**30
    assert footprint.batch_memory_warning(100 * mib, 113, 0, 1, 20 * gib) is None
    message = footprint.batch_memory_warning(100 * mib, 256, 0, 1, 20 * gib)
    assert "'batch.max'" in message and "256 clouds" in message and "batch.split" in message
    assert "~157 clouds" in message  # 20 GiB / (1.3 x 100 MiB)
    assert "\n" not in message
    # a split bounds one pass; data parallel divides the batch between processes
    assert footprint.batch_memory_warning(100 * mib, 256, 32, 1, 20 * gib) is None
    assert footprint.batch_memory_warning(100 * mib, 256, 0, 2, 20 * gib) is None
    assert footprint.clouds_per_pass(256, 0, 3) == 86
    assert footprint.batch_memory_warning(100 * mib, 256, 0, 1, None) is None  # unknown: quiet


def test_a_container_or_batch_job_memory_limit_is_what_is_free(tmp_path):
    v2 = tmp_path / "v2"
    v2.mkdir()
    (v2 / "memory.max").write_text("8589934592\n")  # 8 GiB
    (v2 / "memory.current").write_text(str(5 * 2**30))
    (v2 / "memory.stat").write_text(f"anon 123\ninactive_file {2**30}\nactive_file 7\n")
    assert footprint.cgroup_available(v2) == 4 * 2**30  # 8 - 5 + 1 reclaimable
    (v2 / "memory.max").write_text("max\n")
    assert footprint.cgroup_available(v2) is None
    v1 = tmp_path / "v1" / "memory"
    v1.mkdir(parents=True)
    (v1 / "memory.limit_in_bytes").write_text("9223372036854771712\n")  # v1's "unlimited"
    (v1 / "memory.usage_in_bytes").write_text("100\n")
    (v1 / "memory.stat").write_text("total_inactive_file 0\n")
    assert footprint.cgroup_available(tmp_path / "v1") is None
    (v1 / "memory.limit_in_bytes").write_text(str(2**30))
    assert footprint.cgroup_available(tmp_path / "v1") == 2**30 - 100
    (v1 / "memory.usage_in_bytes").write_text("garbage")
    assert footprint.cgroup_available(tmp_path / "v1") is None  # unreadable: not a guess
    assert footprint.cgroup_available(tmp_path / "none") is None


def test_available_memory_is_read_on_this_machine():
    free = footprint.available_bytes(torch.device("cpu"))
    assert free is not None and free > 2**20


def test_a_run_warns_before_training_when_batch_max_cannot_fit(
    tiny_prepared, tmp_path, monkeypatch
):
    from clpr.config import load_config
    from clpr.engine.train import run_protocol
    from clpr.protocol import load_protocol

    # (No warning where memory suffices: pyproject makes a ClprWarning an error in every test,
    # so each engine test run checks that.)
    cfg = load_config(
        None, ["optim.epochs=1", "batch.initial=8", "memory.pairs=8", "eval.batch=64"]
    )
    protocol = load_protocol(TINY_2STEP)
    monkeypatch.setattr(footprint, "available_bytes", lambda device: 1000)
    with pytest.warns(ClprWarning, match="batch.max") as caught:
        run_protocol(cfg, protocol, tiny_prepared, tmp_path / "small", progress=False)
    messages = [str(w.message) for w in caught if w.category is ClprWarning]
    steps = [f"step {t + 1} ({'+'.join(s.train)})" for t, s in enumerate(protocol.steps)]
    assert [m.split(":")[0] for m in messages] == steps  # each step, on its own clouds


def test_the_cli_prints_a_clpr_warning_as_one_line(capsys):
    import warnings

    from clpr.errors import print_warnings_as_lines

    with warnings.catch_warnings():  # restores the hook afterwards
        print_warnings_as_lines()
        print_warnings_as_lines()  # idempotent: one line, not two
        warnings.simplefilter("always")
        warnings.warn("config key 'batch.max': too big", ClprWarning, stacklevel=1)
    assert capsys.readouterr().err == "warning: config key 'batch.max': too big\n"
