"""Campaign files: the paper's flight_tests.json as it is, files of its shape, TOML with CSV series in other
units, and one clear message for each kind of bad file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rtns.analysis.campaign import ALL_RUNS, CampaignError, read_campaign, read_series

# the paper's flight tests, copied as they are from ../shared/reference/flight_tests.json
REFERENCE = Path(__file__).resolve().parent / "data" / "flight_tests.json"


def _write_json(path: Path, data) -> Path:
    path.write_text(json.dumps(data))
    return path


def _three_runs(**extra) -> dict:
    tests = {"runs": ["A", "B", "C"], "flight_time_Tf_s": [2.0, 2.2, None], "range_m": {"A": 30.0, "C": 31.5}}
    tests.update(extra)
    return {"units": "SI; angles in degrees", "flight_tests": tests,
            "characteristic_times_s": {"t_w": "a description", "t1_first_unit_out": 0.4}}


def test_reads_the_papers_flight_tests_as_they_are():
    raw = json.loads(REFERENCE.read_text())
    campaign = read_campaign(REFERENCE)
    tests = raw["flight_tests"]
    assert campaign.runs == tests["runs"]
    for paper_name, name in [("flight_time_Tf_s", "flight_time_s"), ("apex_Ymax_m", "apex_m"),
                             ("range_Xmax_m", "range_m"), ("first_bar_pullout_time_tw_s", "first_bar_release_s")]:
        assert campaign.factors[name] == dict(zip(tests["runs"], tests[paper_name]))
    times = raw["characteristic_times_s"]
    assert campaign.factors["first_unit_out_s"] == {ALL_RUNS: times["t1_first_unit_out"]}
    assert campaign.phase_bounds() == [0.0, times["t1_first_unit_out"], times["t2_burnout"],
                                       times["t3_retaining_rope_taut"]]
    assert campaign.reference_errors["range_m"] == tuple(raw["paper_simulation_errors_vs_tests"]["Xmax_m"])


def test_a_file_of_that_shape_with_other_runs(tmp_path):
    campaign = read_campaign(_write_json(tmp_path / "c.json", _three_runs()))
    assert campaign.runs == ["A", "B", "C"]
    assert campaign.factors["flight_time_s"] == {"A": 2.0, "B": 2.2}  # null: not measured
    assert campaign.factors["range_m"] == {"A": 30.0, "C": 31.5}
    assert campaign.factors["first_unit_out_s"] == {ALL_RUNS: 0.4}
    assert campaign.phase_bounds() is None  # t2 and t3 not given


def test_toml_with_series_in_other_units(tmp_path):
    (tmp_path / "a.csv").write_text("# tracked at 1 kHz\nt_ms,x_mm,v_x_mps,vy_mps,pitch_rad\n"
                                    "0,0,3,4,0\n10,30,3,4,0.1\n20,60,6,8,0.2\n")
    (tmp_path / "c.toml").write_text(
        'name = "trial"\n[flight_tests]\nruns = ["A"]\napex_m = [5.0]\nseries = { A = "a.csv" }\n'
        '[flight_tests.phase_averages]\nbounds_s = [0.0, 0.01, 0.02]\nspeed_mps = { A = [5.0, 7.5] }\n')
    campaign = read_campaign(tmp_path / "c.toml")
    assert campaign.name == "trial"
    series = campaign.series["A"]
    assert series.t_s == pytest.approx([0.0, 0.01, 0.02])
    assert series.values["x_m"] == pytest.approx([0.0, 0.03, 0.06])
    assert series.values["pitch_deg"] == pytest.approx(np.degrees([0.0, 0.1, 0.2]))
    assert series.values["speed_mps"] == pytest.approx([5.0, 5.0, 10.0])  # from v_x and v_y
    assert campaign.phase_bounds() == [0.0, 0.01, 0.02]


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: d.update(units="imperial"), ["units", "unknown units 'imperial'"]),
        (lambda d: d["flight_tests"].update(apex_m=[1.0, 2.0]), ["apex_m", "2 values for 3 runs"]),
        (lambda d: d["flight_tests"].update(apex_m={"D": 1.0}), ["apex_m", "['D'] not among runs"]),
        (lambda d: d["flight_tests"].update(series={"Z": "z.csv"}), ["series", "['Z'] not among runs"]),
        (lambda d: d["flight_tests"].update(apogee_m=[1, 2, 3]), ["apogee_m", "unknown factor"]),
        (lambda d: d["flight_tests"].update(apex_m=[1.0, "high", 3.0]), ["apex_m[1]", "finite number"]),
        (lambda d: d["flight_tests"].update(runs=["A", "A", "B"]), ["names repeat"]),
        (lambda d: d.pop("flight_tests"), ["flight_tests", "Field required"]),
        (lambda d: d.update(weather="fine"), ["weather", "Extra inputs are not permitted"]),
        (lambda d: d["characteristic_times_s"].update(t1_first_unit_out=math.nan), ["characteristic_times_s"]),
        (lambda d: d["characteristic_times_s"].update(flight_time_s=2.0), ["given per run", "give it once"]),
    ],
)
def test_bad_campaign_gets_one_message_naming_the_field(tmp_path, change, words):
    data = _three_runs()
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data, allow_nan=True))
    with pytest.raises(CampaignError) as err:
        read_campaign(path)
    message = str(err.value)
    assert str(path) in message
    for word in words:
        assert word in message


@pytest.mark.parametrize(
    "text, words",
    [
        ("x_m,y_m\n0,1\n1,2\n", ["missing the time column"]),
        ("t_s,x_m\n0,1\n0.2,2\n0.1,3\n", ["line 4", "time does not increase"]),
        ("t_s,x_furlong\n0,1\n1,2\n", ["x_furlong", "unknown unit 'furlong'"]),
        ("t,x_m\n0,1\n1,2\n", ["'t' names no unit", "t_s"]),
        ("t_s,height_m\n0,1\n1,2\n", ["unknown column 'height_m'"]),
        ("t_s,x_m\n0,1\n1\n", ["line 3", "1 values for 2 columns"]),
        ("t_s,x_m\n0,1\n1,abc\n", ["line 3", "not a number"]),
        ("t_s,x_m,x_mm\n0,1,2\n1,2,3\n", ["given twice"]),
        ("t_s,x_m\n0,1\n", ["fewer than two rows"]),
    ],
)
def test_bad_series_gets_one_message(tmp_path, text, words):
    path = tmp_path / "run.csv"
    path.write_text(text)
    with pytest.raises(CampaignError) as err:
        read_series(path)
    assert str(path) in str(err.value)
    for word in words:
        assert word in str(err.value)


def test_unreadable_files(tmp_path):
    with pytest.raises(CampaignError, match="campaign file not found"):
        read_campaign(tmp_path / "none.json")
    (tmp_path / "c.json").write_text("{not json")
    with pytest.raises(CampaignError, match="not valid JSON"):
        read_campaign(tmp_path / "c.json")
    (tmp_path / "c.yaml").write_text("a: 1")
    with pytest.raises(CampaignError, match=r"\.json or \.toml"):
        read_campaign(tmp_path / "c.yaml")
    data = _three_runs(series={"A": "missing.csv"})
    with pytest.raises(CampaignError, match="time series file not found"):
        read_campaign(_write_json(tmp_path / "d.json", data))


def test_campaign_files_are_read_as_the_configuration_is(tmp_path):
    """UTF-8 with or without a byte-order mark; anything else one message naming the file (not a traceback)."""
    bom = b"\xef\xbb\xbf"
    (tmp_path / "c.json").write_bytes(bom + json.dumps(_three_runs()).encode())
    assert read_campaign(tmp_path / "c.json").runs == ["A", "B", "C"]
    (tmp_path / "run.csv").write_bytes(bom + b"t_s,x_m\n0,1\n1,2\n")
    series = read_series(tmp_path / "run.csv")  # the mark is not part of the first header, t_s
    assert series.t_s.tolist() == [0.0, 1.0] and series.values["x_m"].tolist() == [1.0, 2.0]
    (tmp_path / "u.json").write_bytes(json.dumps(_three_runs()).encode("utf-16"))
    with pytest.raises(CampaignError, match="u.json: not UTF-8 text"):
        read_campaign(tmp_path / "u.json")
    (tmp_path / "u.csv").write_bytes("t_s,x_m\n0,1\n1,2\n".encode("utf-16"))
    with pytest.raises(CampaignError, match="u.csv: not UTF-8 text"):
        read_series(tmp_path / "u.csv")

