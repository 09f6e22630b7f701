"""Figures and GIF of tiny runs: files appear, are valid images, and the GIF moves."""

from __future__ import annotations

import io
import math

import pytest
from PIL import Image

import rtns
from rtns.plots.figures import ballistic_curve, deployment_snapshots, save_all

ROCKET_PNGS = ["ballistic_curve.png", "rocket_states.png", "wire_rope_tension.png", "deployment.png"]


def _segments(n):
    return [{"ea_N": 2.0e4, "rest_length_m": 0.5} for _ in range(n)]


@pytest.fixture(scope="module")
def chain_result():
    config = rtns.load_config(
        {
            "name": "tiny-chain",
            "chain": {
                "nodes": [
                    {"mass_kg": 0.0, "x_m": 0.0, "y_m": 1.0, "fixed": True},
                    {"mass_kg": 0.2, "x_m": 0.5, "y_m": 1.0},
                    {"mass_kg": 0.2, "x_m": 1.0, "y_m": 1.0},
                ],
                "segments": _segments(2),
            },
            "numerics": {"t_end_s": 0.05},
        }
    )
    return rtns.simulate(config)


@pytest.fixture(scope="module")
def rocket_result():
    centroid, l0, pitch = (0.0, 1.0), 0.25, math.radians(20.0)
    tail = (centroid[0] - l0 * math.cos(pitch), centroid[1] - l0 * math.sin(pitch))
    config = rtns.load_config(
        {
            "name": "tiny-rocket",
            "rocket": {
                "mass_kg": 1.0,
                "moment_of_inertia_kg_m2": 0.02,
                "centroid_to_tail_m": l0,
                "launch_angle_deg": 20.0,
                "centroid_x_m": centroid[0],
                "centroid_y_m": centroid[1],
            },
            "thrust": {"kind": "constant", "thrust_N": 50.0, "burn_time_s": 0.02},
            "chain": {
                "attach_to_rocket": True,
                "nodes": [
                    {"mass_kg": 0.0, "x_m": tail[0], "y_m": tail[1]},
                    {"mass_kg": 0.1, "x_m": tail[0] - 0.5, "y_m": tail[1]},
                    {"mass_kg": 0.1, "x_m": tail[0] - 1.0, "y_m": tail[1]},
                ],
                "segments": _segments(2),
            },
            "numerics": {"t_end_s": 0.05},
        }
    )
    return rtns.simulate(config)


def _assert_png(path):
    assert path.stat().st_size > 0
    with Image.open(path) as image:
        assert image.format == "PNG"
        image.verify()


def test_chain_only_draws_the_deployment(chain_result, tmp_path):
    paths = save_all(chain_result, tmp_path, animate=True)
    assert [p.name for p in paths] == ["deployment.png", "deployment.gif"]
    _assert_png(tmp_path / "deployment.png")
    with Image.open(tmp_path / "deployment.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames > 1
    assert not list(tmp_path.glob("*.partial")), "temporary files left behind"


def test_rocket_run_writes_every_figure(rocket_result, tmp_path):
    paths = save_all(rocket_result, tmp_path, animate=True)
    assert [p.name for p in paths] == ROCKET_PNGS + ["deployment.gif"]
    for name in ROCKET_PNGS:
        _assert_png(tmp_path / name)
    with Image.open(tmp_path / "deployment.gif") as gif:
        assert gif.n_frames > 1
    assert not list(tmp_path.glob("*.partial")), "temporary files left behind"


def test_optional_views_render(rocket_result):
    tests = {"range_Xmax_m": [39.4, 40.0], "apex_Ymax_m": [11.0, 12.5]}
    t_end = float(rocket_result.dataset.time[-1])
    for fig in (
        ballistic_curve(rocket_result, tests=tests),
        deployment_snapshots(rocket_result, times=[0.0, t_end / 2, t_end], overlay=True),
        deployment_snapshots(rocket_result, times=[0.0, t_end]),
    ):
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png")
        assert buffer.getvalue().startswith(b"\x89PNG")
