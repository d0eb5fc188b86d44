"""Campaign files: the schema (from faults.KINDS), the shipped scenarios, and every class of bad
file getting one line naming the file, the line and the field, exit status 2, nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from faults.model import KINDS
from triplex.apps.cli import main
from triplex.campaign.plan import load_plan, run_inputs, run_seed
from triplex.campaign.schema import FAULT_MODELS, json_schema

ROOT = Path(__file__).resolve().parents[1]

GOOD = """\
name: t
duration: 1.0
faults:
  - {plane: sensor, channel: 2, kind: bias, at: 0.5, size: 5.0e-5}
  - {plane: actuator, channel: 3, kind: hardover, at: 0.7, polarity: 1}
sweep:
  seeds: 4
  grid: {faults.0.size: [5.0e-5, 1.0e-4]}
  random: {faults.1.at: {uniform: [0.6, 0.8]}}
expect:
  isolated: [sensor.2]
"""


def _check(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, want: str) -> str:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    out = tmp_path / "out"
    rc = main(["run", str(f), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err
    assert err.count("\n") == 1, err  # one line
    assert err.startswith(f"triplex: error: {f}:"), err
    assert want in err, err
    assert not out.exists()  # nothing written
    # validate gives the same message and status
    assert main(["validate", str(f)]) == 2
    assert want in capsys.readouterr().err
    return err


@pytest.mark.parametrize(
    ("old", "new", "want"),
    [
        # unknown key, at the top and inside a fault
        ("duration: 1.0", "durations: 1.0", ":2: durations: unknown key 'durations'"),
        (
            "size: 5.0e-5}",
            "siz: 5.0e-5}",
            ":4: faults.0.siz: unknown key 'siz'; known keys: plane, channel, kind, at, until, "
            "every, width, size",
        ),
        # wrong type (a string for a number; true for an integer)
        ("duration: 1.0", 'duration: "1.0"', ":2: duration: expected a number"),
        ("seeds: 4", "seeds: true", ":7: sweep.seeds: expected an integer, got True"),
        # channel 4
        ("channel: 2", "channel: 4", ":4: faults.0.channel: expected 1, 2 or 3, got 4"),
        # a fault after the end of the run (and exactly at it)
        (
            "at: 0.5, size",
            "at: 1.5, size",
            ":4: faults.0.at: case 0 (faults.0.size=5e-05): expected an onset before the end of "
            "the run (1.0 s), got 1.5",
        ),
        (
            "at: 0.5, size",
            "at: 1.0, size",
            "expected an onset before the end of the run (1.0 s), got 1.0",
        ),
        # an unknown kind, an unknown plane
        ("kind: bias", "kind: biass", ":4: faults.0.kind: unknown kind 'biass' for plane sensor"),
        ("plane: sensor", "plane: sensors", ":4: faults.0.plane: expected one of sensor,"),
        # a parameter out of its range (faults.KINDS), a required one missing
        ("polarity: 1}", "polarity: 2}", ":5: faults.1.polarity: expected less than or equal"),
        (", polarity: 1}", "}", ":5: faults.1.polarity: required field is missing"),
        # YAML syntax, a YAML tag
        ("seeds: 4", "seeds: [4", ":8: invalid YAML: expected ',' or ']'"),
        ("name: t", "name: !!python/object:os.system {}", ":1: name: YAML tag !!python/object"),
        # sweeps: a path naming nothing, a random range past the end, a bad grid value
        ("faults.0.size: [", "faults.5.size: [", ":8: sweep.grid.faults.5.size: expected a path"),
        (
            "uniform: [0.6, 0.8]",
            "uniform: [0.6, 1.2]",
            ":9: sweep.random.faults.1.at: expected onsets before the end of the run (1.0 s), "
            "the range reaches 1.2",
        ),
        (
            "[5.0e-5, 1.0e-4]",
            "[5.0e-5, 0.0]",
            ":8: faults.0.size: case 1 (faults.0.size=0.0): size expected a non-zero value (m)",
        ),
        (
            "uniform: [0.6, 0.8]",
            "normal: [0.6, 0.8]",
            ":9: sweep.random.faults.1.at: expected one of {uniform",
        ),
        # expect: a channel that does not exist
        (
            "[sensor.2]",
            "[sensor.4]",
            ":11: expect.isolated.0: expected plane.channel, e.g. sensor.2",
        ),
        # found by review: every value a choice can draw is checked, a whole-number field is
        # not drawn from a continuous range, a grid path one past the faults, a date, aliases,
        # NaN and infinity, a fault that is not a mapping, omega and frequency both
        (
            "random: {faults.1.at: {uniform: [0.6, 0.8]}}",
            "random: {faults.1.polarity: {choice: [-1, 0, 1]}}",
            ":9: sweep.random.faults.1.polarity: draws in [-1.0, 0.0, 1.0] would be invalid: "
            "polarity expected a non-zero value",
        ),
        (
            "random: {faults.1.at: {uniform: [0.6, 0.8]}}",
            "random: {faults.1.polarity: {uniform: [-1, 1]}}",
            ":9: sweep.random.faults.1.polarity: polarity is a whole number",
        ),
        ("faults.0.size: [", "faults.2.size: [", ":8: sweep.grid.faults.2.size: expected a path"),
        ("[5.0e-5, 1.0e-4]", "[5.0e-5, 2024-01-01]", ":8: case 1 (faults.0.size=2024-01-01): "),
        ("name: t", "description: &a [*a]\nname: t", ":1: description.0: YAML aliases"),
        ("name: t", "description: &a [x]\nnote: *a\nname: t", ":2: note: YAML aliases"),
        ("duration: 1.0", "duration: .inf", ":2: duration: expected a finite number"),
        ("size: 5.0e-5}", "size: .nan}", ":4: faults.0.size: expected a finite number"),
        (
            "faults:\n",
            "disturbance:\n  - {kind: harmonic, amplitude: 1.0, omega: 1.0, frequency: 2.0}\n"
            "faults:\n",
            ":4: disturbance.0: case 0 (faults.0.size=5e-05): give one of omega (rad/s) or "
            "frequency (Hz), not both",
        ),
        (
            "faults:\n",
            "disturbance:\n  - {kind: manoeuvre, g: .inf}\nfaults:\n",
            ":4: disturbance.0.g: expected a finite number",
        ),
        ("  - {plane: actuator", "  - 3\n  - {plane: actuator", ":5: faults.1: expected a fault"),
        # a duplicate key (YAML would keep the last one silently)
        ("duration: 1.0", "duration: 1.0\nduration: 2.0", ":3: duration: duplicate key"),
    ],
)
def test_a_bad_campaign_is_one_line_naming_file_line_and_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, want: str
) -> None:
    assert old in GOOD
    _check(tmp_path, capsys, GOOD.replace(old, new, 1), want)


def test_validate_checks_every_file_and_says_which_are_bad(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "a.yaml").write_text(GOOD)
    (tmp_path / "b.yaml").write_text(GOOD.replace("channel: 2", "channel: 4"))
    (tmp_path / "c.yaml").write_text(GOOD)
    assert main(["validate", *(str(tmp_path / f"{x}.yaml") for x in "abc")]) == 2
    out, err = capsys.readouterr()
    assert out.count(": ok: campaign t") == 2 and "b.yaml:4: faults.0.channel" in err


def test_the_schema_references_resolve() -> None:
    """Every $ref of `triplex schema` points at a definition of the document (the system file's
    definitions are merged into the root's)."""
    import re

    schema = json_schema()
    refs = set(re.findall(r'"\$ref": "#/\$defs/([^"]+)"', json.dumps(schema)))
    assert refs and refs <= set(schema["$defs"])
    assert "PlantOverrides" in refs and "SystemFile" in schema["$defs"]


def test_the_good_campaign_is_valid(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "good.yaml"
    f.write_text(GOOD)
    assert main(["validate", str(f)]) == 0
    assert "2 case(s) x 4 seeds = 8 runs" in capsys.readouterr().out


def test_a_missing_or_empty_file_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["validate", str(tmp_path / "none.yaml")]) == 2
    assert "cannot read the campaign file" in capsys.readouterr().err
    (tmp_path / "empty.yaml").write_text("# nothing\n")
    assert main(["validate", str(tmp_path / "empty.yaml")]) == 2
    assert "is empty" in capsys.readouterr().err


def test_the_schema_is_built_from_the_fault_catalogue(capsys: pytest.CaptureFixture[str]) -> None:
    """Every (plane, kind) of faults.KINDS is a model with exactly its parameters and ranges."""
    assert set(FAULT_MODELS) == {(p, k) for p, kinds in KINDS.items() for k in kinds}
    for (plane, kind), model in FAULT_MODELS.items():
        common = {"plane", "channel", "kind", "at", "until", "every", "width"}
        params = set(model.model_fields) - common
        assert params == set(KINDS[plane][kind])
        for name, spec in KINDS[plane][kind].items():
            field = model.model_fields[name]
            bounds = {type(m).__name__: m for m in field.metadata}
            if spec.lo is not None:
                assert bounds["Ge"].ge == spec.lo
            if spec.hi is not None:
                assert bounds["Le"].le == spec.hi
            assert field.is_required() == (spec.default is None)
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema == json_schema()
    titles = {d.get("title") for d in schema["$defs"].values()}
    assert {"SensorBiasFault", "ActuatorLossOfCommandFault", "ChannelKillFault"} <= titles
    assert schema["additionalProperties"] is False


def test_the_shipped_scenarios_are_valid_and_say_what_they_show(
    capsys: pytest.CaptureFixture[str],
) -> None:
    files = sorted((ROOT / "scenarios").glob("*.yaml"))
    assert len(files) >= 8
    assert main(["validate", *map(str, files)]) == 0
    for f in files:
        assert f.read_text().startswith("# "), f"{f.name} opens with no comment"
    names = {f.stem for f in files}
    assert {"quickstart", "nominal", "bitflip", "min-detectable"} <= names
    assert load_plan(ROOT / "scenarios" / "nominal.yaml").runs >= 1000


def test_seeds_and_random_draws_depend_only_on_case_and_run(tmp_path: Path) -> None:
    f = tmp_path / "good.yaml"
    f.write_text(GOOD)
    plan = load_plan(f)
    _, seeds, drawn = run_inputs(plan, [plan.run_id(1, r) for r in (0, 1, 2, 3)])
    _, seeds2, drawn2 = run_inputs(plan, [plan.run_id(1, 3), plan.run_id(1, 1)])
    assert seeds[3].spawn_key == (1, 3) and seeds[3].entropy == plan.entropy
    assert run_seed(plan.entropy, 1, 3).spawn_key == seeds2[0].spawn_key
    a = drawn["faults.1.at"]
    assert drawn2["faults.1.at"].tolist() == [a[3], a[1]]
    assert np.all((a >= 0.6) & (a < 0.8))
    assert len(set(a.tolist())) == 4
    faults, _, other = run_inputs(plan, [plan.run_id(0, r) for r in (0, 1, 2, 3)])
    assert other["faults.1.at"].tolist() != a.tolist()  # each case its own draws
    assert float(faults[0].params["size"]) == 5e-5
    # runs of two cases in one batch: each fault value per run, as its case has it
    mixed, _, _ = run_inputs(plan, [plan.run_id(0, 2), plan.run_id(1, 2)])
    assert mixed[0].params["size"].tolist() == [5e-5, 1e-4]
    assert plan.groups == ((0, 1),)


def test_a_system_file_overrides_the_reference_system_checked_the_same_way(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "sys.yaml").write_text(
        "system: paper\nvoter_threshold: 16.0\nmonitor:\n  persistence: 3\n"
    )
    f = tmp_path / "c.yaml"
    f.write_text(GOOD.replace("duration: 1.0", "system: sys.yaml\nduration: 1.0"))
    plan = load_plan(f)
    assert plan.system.voter_threshold == 16.0
    assert plan.system.monitor.persistence == 3
    base = load_plan(tmp_path / "c.yaml").campaign_hash
    (tmp_path / "sys.yaml").write_text("voter_threshold: 17.0\n")
    assert load_plan(f).campaign_hash != base  # the system is part of the campaign's identity
    for text, want in [
        (
            "monitor:\n  persistance: 3\n",
            "sys.yaml:2: monitor.persistance: unknown key 'persistance'",
        ),
        ("voter_threshold: -1.0\n", "sys.yaml:1: voter_threshold: expected a finite number > 0"),
        ("plant:\n  m_r: big\n", "sys.yaml:2: plant.m_r: expected a number"),
    ]:
        (tmp_path / "sys.yaml").write_text(text)
        assert main(["validate", str(f)]) == 2
        err = capsys.readouterr().err
        assert want in err, err
    (tmp_path / "sys.yaml").write_text("controller: {rate_hz: 4000.0}\n")
    f.write_text(GOOD.replace("duration: 1.0", "system: sys.yaml\nduration: 1.0"))
    plan = load_plan(f)  # the monitor and the servovalve follow the controller's rate
    assert plan.system.monitor.dt == plan.system.servo.dt == 1 / 4000.0
    f.write_text(GOOD.replace("duration: 1.0", "system: nothere.yaml\nduration: 1.0"))
    assert main(["validate", str(f)]) == 2
    assert ":2: system: expected paper or the path of a system YAML" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# physical ranges: each bound at, just inside and just beyond it


def _fault_text(plane: str, kind: str, param: str, value: float) -> str:
    extra = {"intermittent": {"size": 1e-4, "period": 0.1}}.get(kind, {})
    params = {**extra, param: value}
    body = ", ".join(f"{k}: {v!r}" for k, v in params.items())
    return (
        "name: b\nduration: 1.0\nfaults:\n"
        f"  - {{plane: {plane}, channel: 1, kind: {kind}, at: 0.5, {body}}}\n"
    )


def _bounds() -> list[tuple[str, str, str, float, str, bool]]:
    """(plane, kind, param, bound, side, the bound itself accepted) of every physical range."""
    from triplex.campaign.schema import PHYSICAL

    out = []
    for (plane, kind, param), (lo, hi, open_lo, _) in PHYSICAL.items():
        out.append((plane, kind, param, lo, "lo", not open_lo))
        if np.isfinite(hi):
            out.append((plane, kind, param, hi, "hi", True))
    return out


@pytest.mark.parametrize(("plane", "kind", "param", "bound", "side", "closed"), _bounds())
def test_each_fault_parameter_s_physical_bound_at_inside_and_beyond(
    plane: str, kind: str, param: str, bound: float, side: str, closed: bool
) -> None:
    from triplex.campaign.plan import plan_from_text
    from triplex.errors import ScenarioError

    integer = KINDS[plane][kind][param].integer
    inward = 1.0 if side == "lo" else -1.0
    step = (lambda v, d: v + d) if integer else (lambda v, d: float(np.nextafter(v, v + d)))
    inside, beyond = step(bound, inward), step(bound, -inward)
    plan_from_text(_fault_text(plane, kind, param, inside), "c.yaml")
    refused = [beyond] if closed else [beyond, bound]
    if closed:
        plan_from_text(_fault_text(plane, kind, param, bound), "c.yaml")
    for v in refused:
        with pytest.raises(ScenarioError) as info:
            plan_from_text(_fault_text(plane, kind, param, v), "c.yaml")
        msg = str(info.value)
        assert "\n" not in msg
        # pydantic shows a whole-valued bound without its ".0"; an open lower end of 0 also
        # keeps faults.KINDS' closed one (>= 0), which a negative value meets first
        shown = int(bound) if float(bound).is_integer() else bound
        what = "less than or equal to" if side == "hi" else "greater than or equal to"
        if side == "lo" and not closed and v == bound:
            what = "greater than"
        assert msg.startswith(f"c.yaml:4: faults.0.{param}: expected {what} {shown}, got "), msg


def test_the_named_examples_are_refused() -> None:
    """A 50 m sensor bias, a 1000 g manoeuvre, a noise of std 0, a sample rate of 1e9 Hz."""
    from triplex.campaign.plan import plan_from_text
    from triplex.errors import ScenarioError

    base = GOOD.replace("duration: 1.0", "duration: 1.0\nsample_rate: 1.0e9")
    cases = [
        (GOOD.replace("size: 5.0e-5}", "size: 50.0}"), ":4: faults.0.size: expected less than"),
        (
            GOOD.replace("faults:\n", "disturbance:\n  - {kind: manoeuvre, g: 1000.0}\nfaults:\n"),
            ":4: disturbance.0.g: expected less than or equal to 3.5, got 1000.0",
        ),
        (
            GOOD.replace("kind: bias, at: 0.5, size: 5.0e-5", "kind: noise, at: 0.5, std: 0.0"),
            ":4: faults.0.std: expected greater than 0, got 0.0",
        ),
        (base, ":3: sample_rate: expected less than or equal to 20000, got 1000000000.0"),
    ]
    for text, want in cases:
        with pytest.raises(ScenarioError) as info:
            plan_from_text(text, "c.yaml")
        assert want in str(info.value), str(info.value)


@pytest.mark.parametrize(
    ("field", "bound", "line"),
    [
        ("amplitude", "hi", "  - {kind: harmonic, omega: 135.72, amplitude: VALUE}"),
        ("g", "hi", "  - {kind: manoeuvre, g: VALUE}"),
        ("g", "lo", "  - {kind: manoeuvre, g: VALUE}"),
    ],
)
def test_the_disturbance_s_physical_bounds(field: str, bound: str, line: str) -> None:
    from triplex.campaign.plan import plan_from_text
    from triplex.campaign.schema import HARMONIC_MAX, LIMIT_LOAD_FACTOR
    from triplex.errors import ScenarioError

    top = HARMONIC_MAX if field == "amplitude" else LIMIT_LOAD_FACTOR
    edge = top if bound == "hi" else -top
    out = np.inf if bound == "hi" else -np.inf

    def text(v: float) -> str:
        return f"name: d\ndisturbance:\n{line.replace('VALUE', repr(v))}\n"

    plan_from_text(text(edge), "d.yaml")
    plan_from_text(text(float(np.nextafter(edge, 0.0))), "d.yaml")
    beyond = float(np.nextafter(edge, out))
    with pytest.raises(ScenarioError) as info:
        plan_from_text(text(beyond), "d.yaml")
    what = "less than or equal to" if bound == "hi" else "greater than or equal to"
    assert str(info.value) == (
        f"d.yaml:3: disturbance.0.{field}: expected {what} {edge}, got {beyond!r}"
    )
    assert 2000.0 <= HARMONIC_MAX < 2763.0  # the claims search draws up to 2000 N


def test_the_sample_rate_bound() -> None:
    from triplex.campaign.plan import plan_from_text
    from triplex.errors import ConfigError, ScenarioError
    from triplex.loop.config import MAX_RATE_HZ, ControllerConfig

    def text(v: float) -> str:
        return f"name: r\nduration: 0.01\nsample_rate: {v!r}\n"

    assert plan_from_text(text(MAX_RATE_HZ), "r.yaml").steps(0) == 200
    plan_from_text(text(float(np.nextafter(MAX_RATE_HZ, 0.0))), "r.yaml")
    beyond = float(np.nextafter(MAX_RATE_HZ, np.inf))
    with pytest.raises(ScenarioError) as info:
        plan_from_text(text(beyond), "r.yaml")
    assert str(info.value) == (
        f"r.yaml:3: sample_rate: expected less than or equal to 20000, got {beyond!r}"
    )
    # a system file's controller rate: the same bound, in the configuration
    assert ControllerConfig(rate_hz=MAX_RATE_HZ).rate_hz == MAX_RATE_HZ
    with pytest.raises(ConfigError, match=r"^controller\.rate_hz: expected at most 20000 Hz"):
        ControllerConfig(rate_hz=beyond)


def test_each_physical_bound_says_where_it_comes_from() -> None:
    from triplex.campaign.schema import PHYSICAL

    for (plane, kind, param), (*_, why) in PHYSICAL.items():
        desc = FAULT_MODELS[(plane, kind)].model_fields[param].description
        assert desc is not None and why in desc


# ---------------------------------------------------------------------------------------------
# the summary block


def test_the_summary_block_sets_the_plan_s_options_and_not_its_hash(tmp_path: Path) -> None:
    from triplex.campaign.options import SummaryOptions
    from triplex.campaign.plan import plan_from_text

    plain = plan_from_text(GOOD, "g.yaml")
    assert plain.summary == SummaryOptions()
    block = "summary: {confidence: 0.99, sided: lower, detect_target: 0.8, max_delay: 0.05}\n"
    plan = plan_from_text(GOOD + block, "g.yaml")
    assert plan.summary == SummaryOptions(0.99, "lower", 0.8, 0.05)
    assert plan.campaign_hash == plain.campaign_hash  # how figures are stated, not what ran
    assert plan_from_text(GOOD + "summary: {}\n", "g.yaml").summary == SummaryOptions()


@pytest.mark.parametrize(
    ("block", "want"),
    [
        ("{confidence: 0.0}", "summary.confidence: expected greater than 0, got 0.0"),
        ("{confidence: 1.0}", "summary.confidence: expected less than 1, got 1.0"),
        ("{detect_target: 0.0}", "summary.detect_target: expected greater than 0, got 0.0"),
        ("{detect_target: 1.0}", "summary.detect_target: expected less than 1, got 1.0"),
        ("{max_delay: 0.0}", "summary.max_delay: expected greater than 0, got 0.0"),
        ("{sided: both}", "summary.sided: expected 'two-sided', 'lower' or 'upper', got 'both'"),
        ("{level: 0.9}", "summary.level: unknown key 'level'; known keys: confidence, sided"),
    ],
)
def test_a_bad_summary_block_is_one_line(block: str, want: str) -> None:
    from triplex.campaign.plan import plan_from_text
    from triplex.errors import ScenarioError

    with pytest.raises(ScenarioError) as info:
        plan_from_text(GOOD + f"summary: {block}\n", "g.yaml")
    assert str(info.value).startswith(f"g.yaml:12: {want}"), str(info.value)


@pytest.mark.parametrize("field", ["confidence", "detect_target"])
def test_the_summary_s_open_unit_ranges_take_their_inner_neighbours(field: str) -> None:
    from triplex.campaign.plan import plan_from_text

    for v in (float(np.nextafter(0.0, 1.0)), float(np.nextafter(1.0, 0.0))):
        plan = plan_from_text(GOOD + f"summary: {{{field}: {v!r}}}\n", "g.yaml")
        assert getattr(plan.summary, field) == v
    tiny = float(np.nextafter(0.0, 1.0))
    assert (
        plan_from_text(GOOD + f"summary: {{max_delay: {tiny!r}}}\n", "g.yaml").summary.max_delay
        == tiny
    )
