"""tools/release.py: one version in three files, publishable only with a real contact, notes
and checksums from the zips, and a failed release leaves nothing behind."""

from __future__ import annotations

import datetime as dt
import hashlib
import importlib.util
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"_urushi_{name}", ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


release = _load("release")


def _tree(tmp_path: Path) -> Path:
    """A copy of the files that carry the version."""
    for rel in ("core/version.py", "blender_manifest.toml", "pyproject.toml", "CHANGELOG.md"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, tmp_path / rel)
    return tmp_path


def test_the_three_version_sources_agree_with_the_package() -> None:
    from urushi import __version__

    found = release.version_sources(ROOT)
    assert set(found.values()) == {__version__}, found
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert f"\n## {__version__} — " in changelog  # every released version has its section


def test_a_disagreeing_version_is_refused_by_name(tmp_path: Path) -> None:
    root = _tree(tmp_path)
    p = root / "pyproject.toml"
    p.write_text(p.read_text().replace('version = "', 'version = "9', 1))
    with pytest.raises(release.ReleaseError, match=r"pyproject.toml '9"):
        release.current_version(root)


def test_bump_writes_one_version_everywhere_and_dates_the_changelog(tmp_path: Path) -> None:
    root = _tree(tmp_path)
    old = release.current_version(root)
    major, minor, patch = map(int, old.split("."))
    new = f"{major}.{minor + 1}.0"
    for path, text in release.bumped_files(root, new, dt.date(2027, 1, 2)).items():
        path.write_text(text, encoding="utf-8")
    assert release.current_version(root) == new
    changelog = (root / "CHANGELOG.md").read_text(encoding="utf-8")
    assert f"## Unreleased\n\n## {new} — 2027-01-02\n" in changelog
    assert release.changelog_section(changelog, f"## {new}")  # the old Unreleased entries moved
    assert release.changelog_section(changelog, "## Unreleased") == ""


@pytest.mark.parametrize("new, message", [("0.0.1", "must be above"), ("1.2", "MAJOR.MINOR.PATCH"),
                                          ("v1.0.0", "MAJOR.MINOR.PATCH")])
def test_bad_versions_are_refused(tmp_path: Path, new: str, message: str) -> None:
    with pytest.raises(release.ReleaseError, match=message):
        release.bumped_files(_tree(tmp_path), new, dt.date(2027, 1, 2))


def test_publishable_needs_a_contact_and_a_website() -> None:
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text(encoding="utf-8"))
    # The repository has no real contact yet, so only a draft can be built from it.
    assert release.publishable_problems(manifest)
    ok = dict(manifest, maintainer="Ada Lovelace <ada@example.org>", website="https://example.org/urushi")
    assert release.publishable_problems(ok) == []
    assert release.publishable_problems(dict(ok, maintainer="Ada <ada>")) != []


def test_a_publishable_release_is_refused_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "rel"
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "release.py"), "--no-wheels", "--no-blender",
                           "--output-dir", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("release: error: not publishable: maintainer")
    assert not out.exists()


def test_draft_release_has_checksums_that_match_and_notes(tmp_path: Path) -> None:
    out = tmp_path / "rel"
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "release.py"), "--draft", "--no-wheels",
                           "--no-blender", "--output-dir", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (zip_path,) = out.glob("*.zip")
    sums = (out / "SHA256SUMS").read_text().split()
    assert sums == [hashlib.sha256(zip_path.read_bytes()).hexdigest(), zip_path.name]
    notes = (out / "RELEASE_NOTES.md").read_text(encoding="utf-8")
    assert "**Draft**" in notes and sums[0] in notes and "## Downloads" in notes
    # A second release into the same folder never overwrites the first.
    again = subprocess.run([sys.executable, str(ROOT / "tools" / "release.py"), "--draft", "--no-wheels",
                            "--no-blender", "--output-dir", str(out)], capture_output=True, text=True)
    assert again.returncode == 2 and "never overwrites" in again.stderr
    assert (out / "SHA256SUMS").read_text().split() == sums
