"""Hostile but realistic input through the CLI, drawn at random: every run ends in success (0), a refusal
naming the field (2) or a numerical blow-up naming the time and the node (3) — one line, never a traceback, never
a long wait.

Each draw runs the real command in-process on a short flight (``--t-end``), so a draw that is accepted is cheap
and a refusal is found before the integration starts.
"""

from __future__ import annotations

import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli_runs import assert_clean_ending, run_cli
from rtns.config.loading import preset_path

HOSTILE_VALUES = [
    "0", "-1", "1e300", "-1e300", "1e-300", "nan", "inf", "-inf", "true", '"4.0"', "[]", "{}", "1" + "0" * 300,
    "0.5", "1e9", "-0.0", '"wire_rope"', "[1, 2]",
]


def _numeric_paths(data, prefix="") -> list[str]:
    """Dotted paths (as --set takes them: sections by name) of every number in a configuration."""
    paths = []
    items = data.items() if isinstance(data, dict) else ((d.get("name", i), d) for i, d in enumerate(data))
    for key, value in items:
        path = f"{prefix}{key}"
        if isinstance(value, (dict, list)) and not (isinstance(value, list) and value and isinstance(value[0], str)):
            paths += _numeric_paths(value, path + ".")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            paths.append(path)
    return paths


PROTOTYPE = tomllib.loads(preset_path("prototype").read_text())
NUMERIC_PATHS = _numeric_paths(PROTOTYPE)


def _field_named(path: str, stderr: str) -> bool:
    leaf = path.rsplit(".", 1)[-1]
    return leaf in stderr


@pytest.mark.slow
@pytest.mark.parametrize("path", NUMERIC_PATHS)
def test_every_hostile_value_of_every_number_is_run_or_refused_naming_the_field(path):
    for value in HOSTILE_VALUES:
        code, stderr, seconds = run_cli(["simulate", "--preset", "prototype", "--set", f"{path}={value}"])
        assert_clean_ending(code, stderr, seconds)
        if code == 2 and "invalid configuration" in stderr:
            assert _field_named(path, stderr), stderr


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(changes=st.lists(st.tuples(st.sampled_from(NUMERIC_PATHS), st.sampled_from(HOSTILE_VALUES)),
                        min_size=1, max_size=4))
def test_several_hostile_values_at_once_are_run_or_refused(changes):
    overrides = [arg for path, value in changes for arg in ("--set", f"{path}={value}")]
    code, stderr, seconds = run_cli(["simulate", "--preset", "prototype", *overrides])
    assert_clean_ending(code, stderr, seconds)
    if code == 2 and "invalid configuration" in stderr:
        assert any(_field_named(path, stderr) for path, _ in changes), stderr


_CSV_ROW = st.one_of(
    st.tuples(st.floats(-1, 3) | st.just(float("nan")), st.floats(-10, 2000) | st.just(float("inf"))).map(
        lambda r: f"{r[0]},{r[1]}"
    ),
    st.sampled_from(["time_s,thrust_N", "", "# comment", "0;1176", "0\t1176", "1,2,3", "1", "x,y", "1.8,", ",5"]),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rows=st.lists(_CSV_ROW, max_size=6),
    encoding=st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "latin-1"]),
    suffix=st.sampled_from([".csv", ".eng"]),
)
def test_a_hostile_thrust_file_is_read_or_refused_naming_the_file(rows, encoding, suffix):
    folder = Path(tempfile.mkdtemp(prefix="rtns-thrust-"))
    motor = folder / f"motor{suffix}"
    motor.write_bytes("\n".join(["é"] * (encoding == "latin-1") + rows).encode(encoding))
    code, stderr, seconds = run_cli(
        ["simulate", "--preset", "prototype", "--set", f'thrust={{kind = "table", file = "{motor}"}}']
    )
    assert_clean_ending(code, stderr, seconds)
    if code == 2:
        assert str(motor) in stderr


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_an_edited_configuration_file_is_run_or_refused(data):
    """A TOML file a user broke by hand: a line dropped, doubled or given a hostile value or bytes."""
    lines = preset_path("prototype").read_text().splitlines()
    for _ in range(data.draw(st.integers(1, 3))):
        k = data.draw(st.integers(0, len(lines) - 1))
        edit = data.draw(st.sampled_from(["drop", "double", "value", "bytes"]))
        if edit == "drop":
            del lines[k]
        elif edit == "double":
            lines.insert(k, lines[k])
        elif edit == "value" and "=" in lines[k]:
            lines[k] = lines[k].split("=", 1)[0] + "= " + data.draw(st.sampled_from(HOSTILE_VALUES))
        elif edit == "bytes":
            lines[k] += data.draw(st.sampled_from(["\x00", "\ufeff", "[[", "\"", "= ="]))
    folder = Path(tempfile.mkdtemp(prefix="rtns-config-"))
    config = folder / "edited.toml"
    encoded = "\n".join(lines).encode("utf-8", "surrogateescape")
    config.write_bytes(encoded + data.draw(st.sampled_from([b"", b"\n\xe9\n", b"\xff\xfe"])))
    code, stderr, seconds = run_cli(["simulate", str(config)])
    assert_clean_ending(code, stderr, seconds)
