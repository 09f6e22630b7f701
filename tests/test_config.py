"""Configuration errors: one clear message naming the field, exit status 2, no result files."""

from __future__ import annotations

import pytest

import rtns
from rtns.cli import main
from rtns.config.loading import apply_overrides


def preset_error(*overrides: str) -> str:
    """The message of the preset with overrides, whether validation or assembly rejects it."""
    with pytest.raises(rtns.ConfigError) as err:
        rtns.build_system(rtns.load_config(preset="paper-prototype", overrides=list(overrides)))
    return str(err.value)


@pytest.mark.parametrize(
    ("override", "field", "reason"),
    [
        ("rocket.mass_kg=-4", "rocket.mass_kg", "≥ 0.001"),
        ("rocket.mass_kg=nan", "rocket.mass_kg", "finite"),
        ("sections.net.length_m=0", "sections.2.length_m", "≥ 1e-06"),
        ("sections.wire_rope.modulus_GPa=-1", "sections.0.modulus_GPa", "> 0"),
        ("sections.net.supporting_bar_mass_kg=-1", "sections.2.supporting_bar_mass_kg", "≥ 0"),
        ("rocket.launch_angle_deg=95", "rocket.launch_angle_deg", "< 90"),
        ("rocket.colour=1", "rocket.colour", "Extra inputs"),
        ("numerics.integrator=euler", "numerics.integrator", "rk4"),
        ("sections.net.tension_law.hysteresis_coefficient=1.5", "hysteresis_coefficient", "≤ 1"),
        ("release.held_sections=['nowhere']", "release.held_sections", "no section named"),
    ],
)
def test_bad_field_is_named(override, field, reason):
    message = preset_error(override)
    assert field in message and reason in message


def test_missing_field_is_named():
    data = rtns.config.loading.read_toml(rtns.config.loading.preset_path("paper-prototype"))
    del data["rocket"]["mass_kg"]
    with pytest.raises(rtns.ConfigError, match=r"rocket\.mass_kg: Field required"):
        rtns.load_config(data)


def test_impossible_layout_names_the_span():
    # a wire rope too short to reach the first bar from the launcher
    message = preset_error("sections.wire_rope.length_m=0.1", "sections.front_transition.length_m=0.1")
    assert "impossible layout" in message and "wire_rope" in message


def test_overrides_by_name_and_index():
    data = {"sections": [{"name": "a", "length_m": 1.0}, {"name": "b", "length_m": 2.0}]}
    out = apply_overrides(data, ["sections.b.length_m=3", "sections.0.length_m=4.5", "x.y=word"])
    assert out["sections"][1]["length_m"] == 3 and out["sections"][0]["length_m"] == 4.5
    assert out["x"]["y"] == "word" and data["sections"][1]["length_m"] == 2.0
    with pytest.raises(rtns.ConfigError, match="no entry named 'c'"):
        apply_overrides(data, ["sections.c.length_m=1"])


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--preset", "paper-prototype", "--set", "rocket.mass_kg=0"],
        ["simulate", "--preset", "no-such-preset"],
        ["simulate", "does-not-exist.toml"],
        ["simulate", "--preset", "paper-prototype", "--set", "nonsense"],
    ],
)
def test_cli_bad_input_exits_2_without_files(tmp_path, capsys, argv):
    out = tmp_path / "out"
    assert main(argv + ["--out", str(out), "--quiet"]) == 2
    assert "rtns:" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_bad_toml_file(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[rocket\nmass_kg = 4")
    assert main(["simulate", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_thrust_file_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,thrust_N\n0,100\n0.5,-3\n")
    with pytest.raises(rtns.ConfigError, match="must not be negative"):
        rtns.build_system(
            rtns.load_config(preset="paper-prototype", overrides=[f"thrust={{kind='table', file='{bad}'}}"])
        )
