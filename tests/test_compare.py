"""Comparison with flight tests: hand-computed tables on a synthetic run and campaign, the files, the report
page rendered by headless Chromium (every figure loads, the tables carry comparison.json's numbers), and the
CLI on a short flight."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from PIL import Image

import rtns
from rtns.analysis.campaign import read_campaign
from rtns.analysis.compare import RunOutput, compare, load_run, pearson, write_comparison
from rtns.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


# --- a synthetic run and campaign whose tables follow by hand --------------------------------------------------
# simulation on 0..2 s: v_x = 10 + 2t, v_y = 3 − 3t, pitch = 15 − 10t; x, y their integrals
# run A tracks v_x + 1 and the same v_y (correlation 1); run B a constant v_x and −v_y (correlation −1)


def _synthetic_dataset() -> xr.Dataset:
    t = np.linspace(0.0, 2.0, 2001)
    vx, vy = 10.0 + 2.0 * t, 3.0 - 3.0 * t
    data = {"rocket_x": 10.0 * t + t**2, "rocket_y": 3.0 * t - 1.5 * t**2, "rocket_vx": vx, "rocket_vy": vy,
            "rocket_speed": np.hypot(vx, vy), "rocket_pitch_deg": 15.0 - 10.0 * t}
    config = rtns.load_config(preset="prototype", overrides=["name=synthetic"])
    return xr.Dataset({k: ("time", v) for k, v in data.items()}, coords={"time": t},
                      attrs={"configuration_json": config.model_dump_json()})


SUMMARY = {"name": "synthetic", "stopped": "landed", "flight_time_s": 2.0, "range_m": 24.0, "apex_m": 1.5, "apex_x_m": 11.0, "apex_time_s": 1.0,
           "first_bar_release_s": 0.2, "first_unit_out_s": 0.45, "burnout_s": 1.8, "retaining_rope_taut_s": None}


def _write_series(path: Path, t, vx, vy, pitch) -> str:
    rows = np.column_stack([t * 1e3, vx, vy, pitch])
    np.savetxt(path, rows, delimiter=",", header="t_ms,v_x_mps,v_y_mps,pitch_deg", comments="")
    return path.name


@pytest.fixture
def synthetic(tmp_path):
    t = np.linspace(0.0, 2.0, 201)
    series = {"A": _write_series(tmp_path / "a.csv", t, 11.0 + 2.0 * t, 3.0 - 3.0 * t, 15.0 - 10.0 * t),
              "B": _write_series(tmp_path / "b.csv", t, np.full_like(t, 10.0), 3.0 * t - 3.0, 20.0 - 5.0 * t)}
    campaign = {"flight_tests": {"runs": ["A", "B"], "flight_time_s": [2.1, 1.9], "range_m": {"A": 25.0},
                                 "series": series},
                "characteristic_times_s": {"first_unit_out_s": 0.5},
                "paper_simulation_errors_vs_tests": {"Tf_s": [-0.02, 0.11]}}
    path = tmp_path / "campaign.json"
    path.write_text(json.dumps(campaign))
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    frames = [Image.new("RGB", (40, 30), colour) for colour in ("red", "blue")]
    frames[0].save(run_dir / "deployment.gif", save_all=True, append_images=frames[1:])
    return RunOutput(SUMMARY, _synthetic_dataset(), run_dir), read_campaign(path)


def test_factors_by_hand(synthetic):
    run, campaign = synthetic
    factors = compare(run.summary, run.dataset, campaign)["factors"]
    ft = factors["flight_time_s"]
    assert ft["simulation"] == 2.0 and ft["runs"] == {"A": 2.1, "B": 1.9}
    assert (ft["mean"], ft["min"], ft["max"]) == pytest.approx((2.0, 1.9, 2.1))
    assert ft["error_min"] == pytest.approx(-0.1) and ft["error_max"] == pytest.approx(0.1)
    assert ft["relative_error_min"] == pytest.approx(-0.1 / 2.1)
    assert ft["relative_error_max"] == pytest.approx(0.1 / 1.9)
    assert (ft["reference_error_min"], ft["reference_error_max"]) == (-0.02, 0.11)
    rng = factors["range_m"]  # measured in one run only
    assert rng["error_min"] == rng["error_max"] == pytest.approx(-1.0)
    t1 = factors["first_unit_out_s"]  # one value for the campaign
    assert t1["runs"] == {"all runs": 0.5} and t1["error_min"] == pytest.approx(-0.05)
    assert "apex_m" not in factors  # the campaign does not give it


def test_phase_averages_and_correlations_by_hand(synthetic):
    run, campaign = synthetic
    out = compare(run.summary, run.dataset, campaign, [0.0, 1.0, 2.0])
    vx = out["phase_averages"]["vx_mps"]
    assert [p["simulation"] for p in vx] == pytest.approx([11.0, 13.0])  # mean of 10 + 2t
    assert [p["runs"]["A"] for p in vx] == pytest.approx([12.0, 14.0])
    assert [p["runs"]["B"] for p in vx] == pytest.approx([10.0, 10.0])
    assert [p["error_min"] for p in vx] == pytest.approx([-1.0, -1.0])
    assert [p["error_max"] for p in vx] == pytest.approx([1.0, 3.0])
    assert vx[1]["relative_error_max"] == pytest.approx(0.3)
    pitch = out["phase_averages"]["pitch_deg"]
    assert [p["runs"]["B"] for p in pitch] == pytest.approx([17.5, 12.5])
    corr = out["correlations"]
    assert corr["vy_mps"]["A"] == pytest.approx([1.0, 1.0])
    assert corr["vy_mps"]["B"] == pytest.approx([-1.0, -1.0])
    assert corr["vx_mps"]["B"] == [None, None]  # a constant has no correlation
    assert corr["pitch_deg"]["B"] == pytest.approx([1.0, 1.0])


def test_default_phases_follow_the_simulation_when_the_campaign_has_none(synthetic):
    run, campaign = synthetic
    out = compare(run.summary, run.dataset, campaign)
    assert out["phase_averages"]["bounds_s"] == [0.0, 0.45, 1.8, None]
    assert out["phase_averages"]["vx_mps"][2]["simulation"] is None


def test_pearson_needs_the_phase_covered():
    t = np.linspace(0.0, 1.0, 11)
    assert pearson(t, t, t, 2 * t, 0.0, 1.0) == pytest.approx(1.0)
    assert pearson(t, t, t[:6], t[:6], 0.0, 1.0) is None  # the simulation stops at 0.5 s
    assert pearson(t, t, t, t, 0.0, 0.15) is None  # two samples only


def test_files_carry_the_numbers(synthetic, tmp_path):
    run, campaign = synthetic
    comparison = compare(run.summary, run.dataset, campaign, [0.0, 1.0, 2.0])
    written = {p.name for p in write_comparison(comparison, run, campaign, tmp_path / "out")}
    assert {"comparison.json", "comparison.md", "comparison.csv", "report.html", "compare_ballistic.png",
            "compare_vx.png", "compare_pitch.png"} <= written
    assert json.loads((tmp_path / "out" / "comparison.json").read_text()) == json.loads(json.dumps(comparison))
    rows = {(r["quantity"], r["phase_start_s"]): r
            for r in csv.DictReader((tmp_path / "out" / "comparison.csv").open())}
    relative = float(rows[("flight_time_s", "")]["relative_error_max"])
    assert relative == comparison["factors"]["flight_time_s"]["relative_error_max"]  # lossless
    assert relative == pytest.approx(0.1 / 1.9)
    assert float(rows[("vx_mps", "1.0")]["A"]) == pytest.approx(14.0)
    md = (tmp_path / "out" / "comparison.md").read_text()
    assert "| flight time (flight_time_s) | s | 2 | 2.1 | 1.9 |" in md


# --- the page in a browser ------------------------------------------------------------------------------------

CHECK_SCRIPT = """<script>
window.addEventListener("load", () => {
  const out = document.createElement("pre");
  out.id = "image-check";
  out.textContent = JSON.stringify([...document.images].map(i => [i.alt, i.complete, i.naturalWidth]));
  document.body.appendChild(out);
});
</script></body>"""


class _Cells(HTMLParser):
    """Each data-key cell's text, and the image check's text."""

    def __init__(self):
        super().__init__()
        self.cells, self.check, self._key = {}, None, None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self._key = attrs.get("data-key") if tag == "td" else ("#check" if attrs.get("id") == "image-check"
                                                               else None)

    def handle_data(self, data):
        if self._key == "#check":
            self.check = json.loads(data)
        elif self._key:
            self.cells[self._key] = data
        self._key = None


def render(page: Path, tmp_path: Path) -> _Cells:
    """The page's DOM after Chromium loaded it, with the image check written into it."""
    probe = tmp_path / "probe.html"
    probe.write_text(page.read_text(encoding="utf-8").replace("</body>", CHECK_SCRIPT), encoding="utf-8")
    dom = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000", "--dump-dom",
         probe.as_uri()], capture_output=True, text=True, timeout=120, check=True).stdout
    parsed = _Cells()
    parsed.feed(dom)
    return parsed


def _lookup(data, key: str):
    for part in key.split("."):
        data = data[int(part)] if isinstance(data, list) else data[part]
    return data


def _shown(text: str) -> float | None:
    if text == "—":
        return None
    return float(text.removesuffix(" %")) / (100.0 if text.endswith(" %") else 1.0)


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium (Debian's chromium package) is not installed")
def test_report_renders_every_figure_and_the_numbers(synthetic, tmp_path):
    run, campaign = synthetic
    comparison = compare(run.summary, run.dataset, campaign, [0.0, 1.0, 2.0])
    write_comparison(comparison, run, campaign, tmp_path / "out")
    parsed = render(tmp_path / "out" / "report.html", tmp_path)
    assert parsed.check is not None, "the check script did not run"
    assert len(parsed.check) >= 7  # ballistic, factors, four quantities, the animation
    assert all(complete and width > 0 for _, complete, width in parsed.check), parsed.check
    assert "deployment animation" in [alt for alt, _, _ in parsed.check]
    for name, row in comparison["factors"].items():  # every number of every factor is on the page
        keys = ["simulation", *(f"runs.{run}" for run in row["runs"]), "mean", "min", "max", "error_min",
                "error_max", "relative_error_min", "relative_error_max"]
        assert {f"factors.{name}.{k}" for k in keys} <= parsed.cells.keys()
    for quantity in ("speed_mps", "vx_mps", "vy_mps", "pitch_deg"):
        assert {f"phase_averages.{quantity}.{k}.simulation" for k in (0, 1)} <= parsed.cells.keys()
        assert {f"correlations.{quantity}.{run}.{k}" for run in "AB" for k in (0, 1)} <= parsed.cells.keys()
    for key, text in parsed.cells.items():
        value = _lookup(comparison, key)
        shown = _shown(text)
        if value is None:
            assert shown is None, key
        else:
            assert shown == pytest.approx(value, rel=5e-4, abs=1e-12), key


# --- the command line on a short flight ------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium (Debian's chromium package) is not installed")
def test_cli_simulate_report_then_compare(tmp_path, capsys):
    run_dir, out = tmp_path / "run", tmp_path / "cmp"
    overrides = ["mesh.segment_length_m=0.5", "sections.wire_rope.segment_length_m=0.5",
                 "mesh.bar_grading_levels=1", "numerics.t_end_s=0.3", "numerics.output_interval_s=0.005"]
    args = ["simulate", "--preset", "prototype", "--out", str(run_dir), "--quiet", "--report"]
    assert main(args + [a for o in overrides for a in ("--set", o)]) == 0
    parsed = render(run_dir / "report.html", tmp_path)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert all(complete and width > 0 for _, complete, width in parsed.check) and len(parsed.check) == 5
    assert _shown(parsed.cells["first_bar_release_s"]) == pytest.approx(summary["first_bar_release_s"], rel=5e-4)

    campaign = tmp_path / "c.json"
    campaign.write_text(json.dumps({"flight_tests": {"runs": ["1"], "first_bar_release_s": [0.2]}}))
    assert main(["compare", str(run_dir), "--tests", str(campaign), "--out", str(out), "--phases", "0,0.1,0.2"]) == 0
    comparison = json.loads((out / "comparison.json").read_text())
    assert comparison["factors"]["first_bar_release_s"]["error_min"] == pytest.approx(
        summary["first_bar_release_s"] - 0.2)
    assert load_run(run_dir).animation() is not None

    campaign.write_text(json.dumps({"flight_tests": {"runs": ["1"], "first_bar_release_s": [0.2, 0.3]}}))
    assert main(["compare", str(run_dir), "--tests", str(campaign), "--out", str(out)]) == 2
    assert "2 values for 1 runs" in capsys.readouterr().err
    assert main(["compare", str(tmp_path), "--tests", str(campaign), "--out", str(out)]) == 2
    assert main(["compare", str(run_dir), "--tests", str(campaign), "--out", str(out), "--phases", "0,2,1"]) == 2

