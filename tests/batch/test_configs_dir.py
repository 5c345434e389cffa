"""The configs in configs/: they validate, and reference.yaml lists every key with its default."""

from __future__ import annotations

from pathlib import Path

from flatscan.batch.config import EXECUTOR_KEYS, ExecutorConfig, load_batch_config
from flatscan.config.loader import load_yaml
from flatscan.config.settings import Settings, settings_to_dict
from flatscan.sources.range.sidecar import KEYS as SIDECAR_KEYS
from flatscan.sources.range.sidecar import InvalidRules

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def key_paths(d: dict, prefix: str = "") -> set[str]:
    out = set()
    for k, v in d.items():
        out |= key_paths(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}"}
    return out


def test_reference_validates_and_its_defaults_are_the_defaults():
    cfg = load_batch_config(CONFIGS / "reference.yaml")
    raw = load_yaml(CONFIGS / "reference.yaml")
    assert cfg.defaults == Settings()
    assert key_paths(raw["defaults"]) == key_paths(settings_to_dict(Settings()))
    assert cfg.executor == ExecutorConfig() and list(raw["executor"]) == EXECUTOR_KEYS
    assert [j.name for j in cfg.scans] == ["cylinder", "face", "sinsin"]


def test_reference_shows_every_kind_of_scan_entry_and_every_sidecar_key():
    raw = load_yaml(CONFIGS / "reference.yaml")
    kinds = [type(e).__name__ if not isinstance(e, dict) else ("inline" if "sidecar" in e else "overrides")
             for e in raw["scans"]]
    assert kinds == ["str", "overrides", "inline"]
    inline = raw["scans"][2]["sidecar"]
    assert set(SIDECAR_KEYS) <= set(inline)
    assert set(inline["invalid"]) == {"zero", "min_depth", "max_depth"}
    sc = load_batch_config(CONFIGS / "reference.yaml").scans[2].source
    assert sc.invalid == InvalidRules() and sc.depth_scale == 1.0 and sc.depth_is == "z"


def test_samples_config_runs_every_sample_scan():
    cfg = load_batch_config(CONFIGS / "samples.yaml")
    assert [j.name for j in cfg.scans] == ["cylinder", "face", "sinsin"]
    assert cfg.out == (CONFIGS.parent / "out" / "samples") and cfg.executor.type == "processes"
    assert cfg.defaults.outputs == Settings().outputs


def test_every_config_in_configs_validates():
    shared = CONFIGS.parent.parent / "shared" / "scans"
    checked = 0
    for path in sorted(CONFIGS.glob("*.yaml")):
        if path.name == "real.yaml" and not shared.is_dir():
            continue  # describes ../shared/scans, absent from a fresh clone
        assert load_batch_config(path).scans, path
        checked += 1
    assert checked >= 2
