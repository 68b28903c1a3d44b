"""Scenario TOML schema: the bundled files, clear errors for bad files, CSV-source scenarios."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import pytest

from stewart_twin.cli import main as cli_main
from stewart_twin.core.errors import UserError
from stewart_twin.core.resources import SCENARIOS_DIR
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.csv_source import write_cues_csv
from stewart_twin.cues.scenario import (
    FAA_SCENARIOS,
    Scenario,
    list_scenarios,
    load_scenario,
    resolve_scenario,
    scenario_cues,
)

GOOD = """
name = "x"
upset = "nose_low"
duration_s = 45.0

[aircraft]
type = "737"
weight_lb = 130000.0
altitude_ft = 12000

[entry]
mode = "fly-in"
nz_g = 0.2
"""


def test_bundled_scenarios_are_the_faa_four_and_load():
    names = [p.stem for p in list_scenarios()]
    assert set(FAA_SCENARIOS) <= set(names)
    for p in list_scenarios():
        s = load_scenario(p)
        assert s.name == p.stem and s.source == "jsbsim"
        if p.stem in FAA_SCENARIOS:
            assert s.upset == p.stem and s.turbulence_model == "gusts"
        assert s.washout_rate_hz == 100.0 and 40.0 <= s.effective_duration_s <= 60.0
        assert s.aircraft == "737" and s.turbulence_seed > 0
        assert hash(s) == hash(load_scenario(p))  # frozen, hashable, deterministic


def test_bundled_turbulence_and_wake_scenarios():
    names = {p.stem for p in list_scenarios()}
    for level in ("light", "moderate", "severe"):
        s = load_scenario(SCENARIOS_DIR / f"turbulence_{level}.toml")
        assert s.upset == "level" and s.effective_duration_s == 60.0
        assert s.turbulence_model == "dryden" and s.turbulence_severity == level
        assert s.altitude_ft == 12000.0 and s.wake is None
    seeds = {load_scenario(SCENARIOS_DIR / f"turbulence_{v}.toml").turbulence_seed
             for v in ("light", "moderate", "severe")}  # fmt: skip
    assert len(seeds) == 3
    w = load_scenario(SCENARIOS_DIR / "wake_vortex.toml")
    assert "wake_vortex" in names and w.upset == "wake"
    assert 1500.0 <= w.altitude_ft <= 2500.0  # low altitude (the ground is at sea level)
    assert w.wake is not None and w.wake.roll_moment_ftlb > 0.0


LEVEL = """
duration_s = 30.0
upset = "level"

[aircraft]
altitude_ft = 12000

[turbulence]
model = "dryden"
severity = "moderate"
seed = 3
"""


@pytest.mark.parametrize(
    "edit, needle",
    [
        (('model = "dryden"', 'model = "karman"'), "turbulence.model = 'karman' is not one of"),
        (('model = "dryden"', 'model = "gusts"'), "turbulence.severity applies only to model"),
        (('severity = "moderate"', ""), "turbulence.severity is required for model = 'dryden'"),
        (('"moderate"', '"extreme"'), "turbulence.severity = 'extreme' is not one of light,"),
        (("seed = 3", "seed = 3\nsigma_fps = 4.0"), "turbulence.sigma_fps applies only to model"),
        (("seed = 3", "seed = 3\ntau_s = 2.0"), "turbulence.tau_s applies only to model = 'gusts'"),
        (("seed = 3", "seed = 0"), "turbulence.seed = 0 is out of range [1, 2147483646]"),
        (("seed = 3", "seed = 2147483647"), "out of range [1, 2147483646] for model = 'dryden'"),
        (("seed = 3", "seed = 3\nwind_20ft_kt = 80"), "turbulence.wind_20ft_kt = 80.0 is out of"),
        (("seed = 3", "seed = 3\nwind_20ft_kt = 'calm'"), "turbulence.wind_20ft_kt must be a num"),
        (("altitude_ft = 12000", "altitude_ft = 500"), "aircraft.altitude_ft = 500.0 is out of"),
        (("[aircraft]", "[wake]\nt_s = 5.0\n[aircraft]"), "wake.t_s applies only to upset = 'wa"),
        (("[aircraft]", "[entry]\nmode = 'direct'\n[aircraft]"), "'direct' needs an FAA upset"),
        (('upset = "level"', 'upset = "wake"\n[wake]\nfoo = 1\n'), "unknown key 'wake.foo'"),
        (('upset = "level"', 'upset = "wake"\n[wake]\nt_s = 29.5\n'), "must be before the end"),
        (('upset = "level"', 'upset = "wake"\n[wake]\nt_s = -1.0\n'), "wake.t_s = -1.0 is out of"),
        (('upset = "level"', 'upset = "wake"\n[wake]\nduration_s = 0.1\n'), "[0.5, 10]"),
        (
            ('upset = "level"', 'upset = "wake"\n[wake]\nroll_moment_ftlb = 6e6\n'),
            "wake.roll_moment_ftlb = 6000000.0 is out of range [-5e+06, 5e+06]",
        ),
        (('upset = "level"', 'upset = "wake"\n[wake]\ndownwash_fps = 50\n'), "[-40, 40]"),
    ],
)
def test_bad_turbulence_and_wake_fields(tmp_path, edit, needle):
    p = tmp_path / "bad.toml"
    p.write_text(LEVEL.replace(*edit))
    with pytest.raises(UserError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert "\n" not in msg and str(p) in msg
    assert needle in msg


def test_faa_upset_in_jsbsim_turbulence_needs_3000_ft(tmp_path):
    p = tmp_path / "faa.toml"
    p.write_text(LEVEL.replace('upset = "level"', 'upset = "nose_low"'))
    assert load_scenario(p).turbulence_model == "dryden"
    p.write_text(LEVEL.replace('upset = "level"', 'upset = "nose_low"').replace("12000", "2000"))
    with pytest.raises(UserError, match=r"altitude_ft = 2000 is out of range \[3000, 41000\] for"):
        load_scenario(p)


def test_wake_defaults_and_direct_entry_of_a_wake_is_a_user_error(tmp_path):
    from stewart_twin.cues.aircraft.disturbances import DEFAULT_WAKE
    from stewart_twin.cues.scenario import with_entry_mode

    p = tmp_path / "w.toml"
    p.write_text(LEVEL.replace('upset = "level"', 'upset = "wake"\n[wake]\nt_s = 4.0\n'))
    s = load_scenario(p)
    assert s.wake == dataclasses.replace(DEFAULT_WAKE, t_s=4.0)
    with pytest.raises(UserError, match="'direct' needs an FAA upset"):
        with_entry_mode(s, "direct")


def test_good_toml_with_defaults(tmp_path):
    p = tmp_path / "ok.toml"
    p.write_text(GOOD)
    s = load_scenario(p)
    assert s.altitude_ft == 12000.0 and isinstance(s.altitude_ft, float)  # int accepted
    assert s.entry_nz_g == 0.2 and s.speed_kcas == 250.0 and s.target_speed_kcas is None
    assert s.path == p.resolve()


@pytest.mark.parametrize(
    "edit, needle",
    [
        (("duration_s = 45.0", "duration_s = 45.0\nfoo = 1"), "unknown key 'foo'"),
        (("[entry]", "[entry]\nnzg = 1.0"), "unknown key 'entry.nzg'"),
        (("[aircraft]", "[engine]\nx = 1\n[aircraft]"), "unknown section [engine]"),
        (("weight_lb = 130000.0", 'weight_lb = "heavy"'), "aircraft.weight_lb must be a number"),
        (("duration_s = 45.0", "duration_s = true"), "duration_s must be a number"),
        (('mode = "fly-in"', 'mode = "teleport"'), "entry.mode = 'teleport' is not one of"),
        (('type = "737"', 'type = "747"'), "aircraft.type = '747' is not one of 737, A320"),
        (("altitude_ft = 12000", "altitude_ft = 60000"), "aircraft.altitude_ft = 60000.0 is out"),
        (("duration_s = 45.0", "duration_s = 2.0"), "duration_s = 2.0 is out of range [5, 600]"),
        (("weight_lb = 130000.0", "weight_lb = 160000.0"), "[107000, 139000] for the 737"),
        (('upset = "nose_low"', ""), "upset is required"),
        (('upset = "nose_low"', 'upset = "bank_nose_low"'), "entry.bank_deg = 0 must exceed 45"),
        (("nz_g = 0.2", "nz_g = 0.2\n[turbulence]\nseed = 1.5"), "turbulence.seed must be an int"),
        (("[entry]", "[source]\nkind = 'csv'\n[entry]"), "source.path is required"),
        (("[entry]", "[source]\npath = 'a.csv'\n[entry]"), "source.path is only allowed"),
        (("nz_g = 0.2", "nz_g = 0.2 0.3"), "invalid TOML"),
    ],
)
def test_bad_toml_is_a_clear_error_naming_file_and_field(tmp_path, edit, needle):
    p = tmp_path / "bad.toml"
    p.write_text(GOOD.replace(*edit))
    with pytest.raises(UserError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert "\n" not in msg
    assert str(p) in msg
    assert needle in msg


def test_missing_file_and_unknown_name():
    with pytest.raises(UserError, match="no such scenario file"):
        load_scenario("/nonexistent/x.toml")
    with pytest.raises(UserError, match="bundled: .*nose_low"):
        resolve_scenario("nose_lowish")
    assert resolve_scenario("nose_low").name == "nose_low"


def test_dataclass_validates_directly():
    with pytest.raises(ValueError, match="recovery.max_pull_g = 4.0 is out of range"):
        Scenario(name="x", upset="nose_low", max_pull_g=4.0)
    s = Scenario(name="x", upset="nose_high")
    with pytest.raises(ValueError, match="entry.mode"):
        dataclasses.replace(s, entry_mode="warp")


def _cues(n=50, dt=0.02, t0=3.0):
    t = t0 + dt * np.arange(n)
    f = np.column_stack([np.sin(t), 0.1 * np.cos(t), -9.81 + 0.5 * np.sin(2 * t)])
    w = np.column_stack([0.01 * t, -0.02 * t, np.zeros(n)])
    e = np.column_stack([0.1 * np.sin(t), 0.05 * t, 3.0 + 0.2 * t])
    return AircraftCues("c", t, f, w, e, {"alpha_rad": 0.05 + 0.0 * t}, tuple(["a"] * n))


def test_csv_source_scenario_toml_and_bare_csv(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    write_cues_csv(_cues(), data / "flight.csv")
    toml = tmp_path / "mine.toml"
    toml.write_text(
        'name = "mine"\nwashout_rate_hz = 50\n[source]\nkind = "csv"\npath = "data/flight.csv"\n'
    )
    s = load_scenario(toml)
    assert s.source == "csv" and s.csv_path == (data / "flight.csv").resolve()
    c = scenario_cues(s)
    assert c.name == "mine" and c.t_s[0] == 0.0
    np.testing.assert_allclose(np.diff(c.t_s), 0.02, atol=1e-12)
    bare = resolve_scenario(str(data / "flight.csv"))
    assert bare.source == "csv" and bare.name == "flight" and bare.washout_rate_hz == 100.0
    c100 = scenario_cues(bare)
    np.testing.assert_allclose(np.diff(c100.t_s), 0.01, atol=1e-12)
    assert c100.duration_s == pytest.approx(0.98)


def test_csv_scenario_with_a_missing_csv(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('[source]\nkind = "csv"\npath = "nothere.csv"\n')
    with pytest.raises(UserError, match=r"s\.toml: source\.path = nothere\.csv .* no such file"):
        load_scenario(toml)


def test_csv_scenario_with_a_bad_csv_names_the_csv(tmp_path):
    (tmp_path / "f.csv").write_text("t_s,fx_mps2\n0,1\n")
    toml = tmp_path / "s.toml"
    toml.write_text('[source]\nkind = "csv"\npath = "f.csv"\n')
    with pytest.raises(UserError, match=r"f\.csv: missing column 'fy_mps2'"):
        scenario_cues(load_scenario(toml))


def test_cli_reports_a_bad_scenario_in_one_line(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(GOOD.replace("nz_g = 0.2", "nz_g = 9.0"))
    assert cli_main(["fly", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "entry.nz_g = 9.0 is out of range [-0.5, 2.5]" in err


def test_cli_scenarios_lists_the_four(capsys):
    assert cli_main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in (*FAA_SCENARIOS, "turbulence_light", "turbulence_severe", "wake_vortex"):
        assert name in out


def test_pilot_defaults_have_one_source():
    """TOML schema, Scenario and PilotConfig agree on every pilot default (one source)."""
    from stewart_twin.cues.aircraft.pilot import PilotConfig
    from stewart_twin.cues.scenario import SCHEMA, Scenario, flight_setup

    pilot = {f.name: f.default for f in dataclasses.fields(PilotConfig)}
    scen = {f.name: f.default for f in dataclasses.fields(Scenario)}
    shared = 0
    for keys in SCHEMA.values():
        for field in keys.values():
            if field.attr in pilot and field.default is not None:
                assert field.default == pilot[field.attr] == scen[field.attr], field.attr
                shared += 1
    assert shared >= 12
    # and a scenario left at its defaults hands the pilot exactly PilotConfig's defaults
    cfg = flight_setup(Scenario(name="x", upset="nose_high", duration_s=30.0)).pilot
    assert cfg == PilotConfig(upset="nose_high", target_speed_kcas=cfg.target_speed_kcas)


def test_a_folder_named_like_a_bundled_scenario_does_not_hide_it(
    tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from stewart_twin.cues.scenario import resolve_scenario

    monkeypatch.chdir(tmp_path)
    (tmp_path / "nose_low").mkdir()  # e.g. a run's output folder
    assert resolve_scenario("nose_low").name == "nose_low"
    (tmp_path / "results").mkdir()
    with pytest.raises(UserError, match="is a folder"):
        resolve_scenario("results")
