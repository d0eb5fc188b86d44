"""Configuration loading (YAML errors with file, field and line) and ``write_paper``."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import pytest

from triplex.apps.paper import paper_config, write_paper
from triplex.errors import ConfigError, ScenarioError, ThresholdError
from triplex.loop.config import (
    ControllerConfig,
    LoopConfig,
    PlantConfig,
    load_config,
    reference_config,
)


def test_shipped_yaml_is_the_reference_set() -> None:
    assert paper_config() == reference_config()
    p = reference_config().plant
    assert p.natural_frequency_hz == pytest.approx(10.0)
    assert p.damping_ratio == pytest.approx(0.05)
    assert round(p.k_p) == 88826 and round(p.c_p, 1) == 141.4


def test_overrides_from_yaml_and_mapping(tmp_path: Path) -> None:
    f = tmp_path / "c.yaml"
    f.write_text("system: paper\ncontroller:\n  k_u: 4.0e5\n  harmonics: [1]\nplant_substeps: 4\n")
    cfg = load_config(f)
    assert cfg.controller.k_u == 4.0e5 and cfg.controller.harmonics == (1,)
    assert cfg.plant_substeps == 4 and cfg.plant == PlantConfig()
    assert load_config({"sensors": {"noise_std": 0.0}}).sensors.noise_std == 0.0
    empty = tmp_path / "e.yaml"
    empty.write_text("")
    assert load_config(empty) == LoopConfig()


@pytest.mark.parametrize(
    ("text", "exc", "match"),
    [
        ("sytem: paper\n", ScenarioError, r"c\.yaml:1: unknown key 'sytem'; known keys: system"),
        ("system: other\n", ScenarioError, r"c\.yaml:1: system: unknown system 'other'.*paper"),
        (
            "plant:\n  m_r: 30\n  kp: 1\n",
            ScenarioError,
            r"c\.yaml:3: plant: unknown key 'kp'; known keys: m_r, m_f, k_p",
        ),
        ("plant:\n  m_r: heavy\n", ScenarioError, r"c\.yaml:2: plant\.m_r: expected a number"),
        ("plant:\n  tau: -1.0\n", ThresholdError, r"c\.yaml:2: plant\.tau: expected a finite"),
        (
            "controller:\n  rate_hz: 2000\n  harmonics: [1, 50]\n",
            ConfigError,
            r"c\.yaml:3: controller\.harmonics: .*Nyquist",
        ),
        ("controller:\n  cdc_through_bpf: 1\n", ScenarioError, r"c\.yaml:2: .*true or false"),
        ("converters:\n  adc_bits: 12.5\n", ScenarioError, r"c\.yaml:2: .*expected an integer"),
        ("plant_substeps: 0\n", ConfigError, r"c\.yaml:1: plant_substeps: expected an integer"),
        ("plant: [1, 2]\n", ScenarioError, r"c\.yaml:1: plant: expected a mapping"),
        ("plant:\n  m_r: [1\n", ScenarioError, r"c\.yaml:\d+: invalid YAML"),
        ("- 1\n- 2\n", ScenarioError, r"c\.yaml:1: expected a mapping"),
    ],
)
def test_bad_yaml_names_file_field_and_line(
    tmp_path: Path, text: str, exc: type[Exception], match: str
) -> None:
    f = tmp_path / "c.yaml"
    f.write_text(text)
    with pytest.raises(exc, match=match):
        load_config(f)


def test_missing_file_is_a_scenario_error(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        load_config(tmp_path / "nope.yaml")


def test_configs_are_frozen_and_checked() -> None:
    cfg = reference_config()
    with pytest.raises(AttributeError):
        cfg.controller.k_u = 1.0  # type: ignore[misc]
    with pytest.raises(ConfigError, match=r"controller\.harmonics"):
        ControllerConfig(harmonics=(1, 1))
    with pytest.raises(ThresholdError, match=r"plant\.m_f"):
        PlantConfig(m_f=0.0)


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("paper")
    return out, write_paper(out)


def test_write_paper_schema_and_files(paper: tuple[Path, dict[str, Any]]) -> None:
    out, result = paper
    on_disk = json.loads((out / "paper.json").read_text())
    assert set(on_disk) == set(result)
    for key in (
        "isolation_db",
        "isolation_db_with_noise",
        "steady_force_amplitude_n",
        "settle_time_s",
        "manoeuvre",
        "identification",
        "robustness",
        "stable",
        "closed_loop_poles",
    ):
        assert key in on_disk
    for table in ("isolation_db", "isolation_db_with_noise"):
        assert set(on_disk[table]) == {"bpf", "h1"}
        for row in on_disk[table].values():
            assert set(row) == {"passive", "float", "12bit"}
    assert set(on_disk["manoeuvre"]) >= {
        "peak_displacement_m",
        "recovery_time_s",
        "final_displacement_m",
    }
    assert set(on_disk["identification"]) >= {
        "k_op",
        "c_op",
        "optimum_k_op",
        "optimum_c_op",
        "convergence_time_s",
    }
    for entry in on_disk["robustness"]:
        assert set(entry) == {"harmonic", "omega", "inverse_sensitivity", "multiplicative_bound"}
    assert len(on_disk["figures"]) == 8
    for name in on_disk["figures"]:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert not list(out.glob(".*tmp*"))


def test_write_paper_meets_the_targets(paper: tuple[Path, dict[str, Any]]) -> None:
    _, r = paper
    for h in ("bpf", "h1"):
        assert r["isolation_db"][h]["float"] > 90.0
        assert r["isolation_db"][h]["12bit"] > 90.0
        assert r["isolation_db"][h]["passive"] < 30.0
    assert r["settle_time_s"] < 0.6
    assert r["steady_force_amplitude_n"] < 1.0
    m = r["manoeuvre"]
    assert abs(m["final_displacement_m"]) < 1e-3 * m["peak_displacement_m"]
    assert m["recovery_time_s"] < 0.6
    assert m["counter_case_final_displacement_m"] > 5e-3
    i = r["identification"]
    assert i["convergence_time_s"] < 1.5
    for k, k_opt in zip(i["k_op"], i["optimum_k_op"], strict=True):
        assert abs(k - k_opt) < 0.01 * abs(k_opt)
    assert r["stable"] is True
    assert r["notch"]["width_90db_hz"] < 1e-3  # the claim holds only at the design frequency
    for entry in r["robustness"]:
        # for SISO, 1/|T| = |1 + G| / |G|
        assert entry["multiplicative_bound"] > 0 and math.isfinite(entry["inverse_sensitivity"])


def test_duplicate_yaml_key_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "dup.yaml"
    path.write_text("plant:\n  m_r: 30\n  m_r: 40\n")
    with pytest.raises(
        ScenarioError, match=r"dup\.yaml:3: m_r: duplicate key \(first given on line 2\)"
    ):
        load_config(path)


def test_outputs_get_ordinary_file_permissions(tmp_path: Path) -> None:
    from triplex._io import atomic_write

    atomic_write(tmp_path / "x.json", b"{}")
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "x.json").stat().st_mode & 0o777 == 0o666 & ~mask
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]  # no temporary left behind
