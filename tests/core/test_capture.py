"""core.capture.description: the capture description, presets, intrinsics, JSON round trip, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from urushi.core.capture import description as capture
from urushi.core.util.errors import UrushiInputError


def test_presets_match_the_paper() -> None:
    sake = capture.preset("sake-cup")
    assert sake.camera_distance_mm == 500 and sake.camera_tilt_deg == 15
    assert sake.light_distance_mm == 1300 and sake.light_tilt_deg == 15
    t = math.radians(15)
    assert np.allclose(sake.camera_position_m(), 0.5 * np.array([math.sin(t), 0, math.cos(t)]))
    assert np.allclose(sake.light_position_m(), 1.3 * np.array([-math.sin(t), 0, math.cos(t)]))
    flat = capture.preset("flat")
    assert np.allclose(flat.camera_position_m(), flat.light_position_m())
    assert np.allclose(flat.camera_position_m(), [0, 0, 1.16])
    towel = capture.preset("towel-holder")
    assert (towel.camera_distance_mm, towel.light_distance_mm) == (300, 1160)


def test_intrinsics_from_deg_per_px_and_from_focal_length_agree() -> None:
    a = capture.Capture(deg_per_px=0.0246, width=512, height=512)
    f_px = 1.0 / math.tan(math.radians(0.0246))
    assert a.focal_px() == pytest.approx(f_px, rel=1e-12)
    assert a.fov_x_rad() == pytest.approx(2 * math.atan(256 / f_px), rel=1e-12)
    # 35.9 mm sensor, 512 px crop: the focal length that gives the same f_px
    b = capture.Capture(deg_per_px=None, focal_mm=f_px * 35.9 / 512, sensor_mm=35.9, width=512, height=512)
    assert b.focal_px() == pytest.approx(f_px, rel=1e-12)
    assert b.effective_deg_per_px() == pytest.approx(0.0246, rel=1e-9)


def test_json_round_trip(tmp_path) -> None:
    c = capture.preset("sake-cup", light_radius_mm=5.0, width=256, height=128)
    path = c.write(tmp_path / "capture.json")
    back = capture.Capture.read(path)
    assert back == c
    assert capture.Capture.from_dict(c.to_dict()) == c


@pytest.mark.parametrize("changes, words", [
    ({"camera_distance_mm": -1.0}, "positive"),
    ({"camera_tilt_deg": 95.0}, "between -90 and 90"),
    ({"light_radius_mm": -2.0}, "point light"),
    ({"light_radius_mm": 2000.0}, "not smaller"),
    ({"width": 0}, "whole number"),
    ({"deg_per_px": None}, "exactly one"),
    ({"focal_mm": 50.0}, "exactly one"),
    ({"deg_per_px": 5.0, "width": 4096}, "field of view"),
])
def test_validation_says_what_is_wrong(changes, words) -> None:
    base = dict(capture.preset("flat").to_dict())
    base.update(changes)
    with pytest.raises(UrushiInputError, match=words):
        capture.Capture.from_dict(base)


def test_unknown_keys_and_presets_are_errors(tmp_path) -> None:
    with pytest.raises(UrushiInputError, match="unknown capture keys"):
        capture.Capture.from_dict({"camera_distanse_mm": 3})
    with pytest.raises(UrushiInputError, match="unknown capture preset"):
        capture.preset("teapot")
    bad = tmp_path / "bad.json"
    bad.write_text("{nope")
    with pytest.raises(UrushiInputError, match="not valid JSON"):
        capture.Capture.read(bad)


def test_replace_switches_intrinsics() -> None:
    c = capture.preset("flat").replace(focal_mm=100.0, sensor_mm=36.0)
    assert c.deg_per_px is None and c.focal_px() == pytest.approx(100 / 36 * 512)
    d = c.replace(deg_per_px=0.05)
    assert d.focal_mm is None and d.sensor_mm is None
