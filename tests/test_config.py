import pytest

from clpr.config import load_config, resolve_device
from clpr.errors import ClprError


def test_defaults_follow_the_paper():
    cfg = load_config()
    assert cfg.optim.lr == 1e-4 and cfg.optim.weight_decay == 1e-3 and cfg.optim.epochs == 60
    assert cfg.optim.milestones == [30] and cfg.memory.pairs == 256
    assert (cfg.batch.initial, cfg.batch.max, cfg.batch.expansion_rate) == (16, 256, 1.4)
    assert cfg.loss.margin == 0.2 and cfg.loss.swap and cfg.augment.enabled
    assert cfg.device == "auto"


def test_yaml_file_and_dotted_overrides(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text("optim: {lr: 0.001}\nbackbone: {name: pointnetvlad}\n")
    cfg = load_config(
        path,
        [
            "optim.epochs=12",
            "backbone.params.num_points=1024",
            "optim.milestones=[4, 8]",
            "augment.enabled=false",
        ],
    )
    assert cfg.optim.lr == 1e-3 and cfg.optim.epochs == 12 and cfg.optim.milestones == [4, 8]
    assert cfg.backbone.name == "pointnetvlad" and cfg.backbone.params == {"num_points": 1024}
    assert cfg.augment.enabled is False


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["optim.learning_rate=1"], "unknown config key 'optim.learning_rate'; valid here: lr"),
        (["optimizer.lr=1"], "unknown config key 'optimizer'; valid here: seed, device"),
        (["optim.epochs=many"], "config key 'optim.epochs'.*'many'"),
        (["optim.lr=-1"], "config key 'optim.lr'"),
        (["loss.mining=random"], "config key 'loss.mining'"),
        (["optim.lr"], "must look like key.sub=value"),
    ],
)
def test_bad_config_is_a_one_line_error_naming_the_key(overrides, message):
    with pytest.raises(ClprError, match=message) as info:
        load_config(None, overrides)
    assert "\n" not in str(info.value)


def test_bad_config_files(tmp_path):
    with pytest.raises(ClprError, match="config file not found"):
        load_config(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ClprError, match="must be a mapping"):
        load_config(tmp_path / "list.yaml")


def test_device_resolution_never_assumes_cuda():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type in ("cpu", "cuda")
    with pytest.raises(ClprError, match="unknown device 'tpu9'"):
        resolve_device("tpu9")
