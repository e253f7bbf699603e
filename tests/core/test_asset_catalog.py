"""core.export.asset_catalog and core.export.provenance: catalogs, tags and description text (no bpy)."""

from __future__ import annotations

import pytest

from urushi.core.export import asset_catalog as ac
from urushi.core.export import provenance


def test_merging_keeps_the_users_lines_and_uuids_and_adds_parents_once() -> None:
    mine = "VERSION 1\n\n11111111-1111-4111-8111-111111111111:Urushi Measured/Lacquer:Lacquer\n# note\n"
    text, ids = ac.merged_catalogs(mine, [ac.catalog_path("lacquer"), ac.catalog_path("plastic")])
    assert text.startswith(mine)                                   # nothing of the user's file changes
    assert ids["Urushi Measured/Lacquer"] == "11111111-1111-4111-8111-111111111111"
    assert ids["Urushi Measured/Plastic"] == ac.catalog_uuid("Urushi Measured/Plastic")
    assert ids["Urushi Measured"] == ac.catalog_uuid("Urushi Measured")
    again, _ = ac.merged_catalogs(text, [ac.catalog_path("plastic")])
    assert again == text                                           # republishing adds nothing
    assert ac.parse_catalogs(text) == ids


def test_a_new_file_has_blenders_header_and_version() -> None:
    text, ids = ac.merged_catalogs("", ["Urushi Measured/Paint"])
    assert "VERSION 1" in text and f"{ids['Urushi Measured/Paint']}:Urushi Measured/Paint:" in text
    assert ac.catalog_uuid("x") == ac.catalog_uuid("x") != ac.catalog_uuid("y")


@pytest.mark.parametrize("m, gloss, bin_", [
    (0.0005, "glossy", "m < 0.001"), (0.00287, "glossy", "m 0.001–0.003"), (0.011236, "semi-gloss", "m 0.01–0.03"),
    (0.03, "semi-gloss", "m 0.03–0.1"), (0.2, "matte", "m 0.1–0.3"), (1.0, "matte", "m 0.3–1")])
def test_tags_name_kind_source_gloss_and_the_m_bin(m, gloss, bin_) -> None:
    assert ac.tags_for(kind="lacquer", source="measured", m=m) == ["lacquer", "measured", gloss, bin_]
    assert ac.catalog_path("") == "Urushi Measured/Other" and ac.catalog_path("a/b") == "Urushi Measured/A-B"


def test_provenance_summary_has_the_numbers_and_the_warnings_last() -> None:
    text = provenance.summary({"m": 1e-5, "R": 0.01, "ior": 1.5, "export_roughness": 0.0035,
                               "calibration": "paper", "source_files": ["a.x3p"], "builder": None,
                               "warnings": ["eq. 13 clamped", "float32"]}, "\n")
    lines = text.split("\n")
    assert lines[0] == "Beckmann m = 1e-05" and "R = 0.01" in lines and "source: a.x3p" in lines
    assert lines[-2:] == ["WARNING: eq. 13 clamped", "WARNING: float32"]
    assert not any(line.startswith("builder") for line in lines)   # absent values are left out


def test_asset_metadata_leaves_out_what_blenders_asset_indexer_crashes_on() -> None:
    """NaN/inf floats and lists of strings in asset metadata segfault Blender 5.2.2's Asset Browser
    (core.export.provenance.asset_metadata); finite numbers, number lists and texts stay as they are."""
    meta = provenance.asset_metadata({
        "m": 0.01, "R": None, "ggx_k": float("nan"), "alpha": float("inf"), "n": 3, "sample": "cup",
        "warnings": ["eq. 13 clamped", "float32"], "source_files": [], "base_color": [0.1, 0.2, 0.3],
        "bad_color": [0.1, float("nan"), 0.3]})
    assert meta == {"m": 0.01, "n": 3, "sample": "cup", "warnings": "eq. 13 clamped\nfloat32", "source_files": "",
                    "base_color": [0.1, 0.2, 0.3]}
