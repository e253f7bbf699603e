"""Make a release of the extension (``make release``, docs/packaging.md "Releasing").

    python tools/release.py --version 0.2.0          # bump, build, validate, checksum, notes
    python tools/release.py --draft                  # same version, no maintainer contact needed
    python tools/release.py --draft --no-wheels      # one source zip, nothing downloaded (tests)

Steps, each stopping the release with one ``release: error:`` line when it fails:

1. **Publishable?** A release that is not a draft needs a maintainer of the form
   ``Name <email>`` and a ``website`` in ``blender_manifest.toml`` (the one place they are
   set; never invent them). ``--draft`` builds without them and says so in the notes.
2. **Version in one place.** ``--version X.Y.Z`` writes the same version into
   ``core/version.py`` (``__version__``), ``blender_manifest.toml`` and ``pyproject.toml``, and
   turns CHANGELOG.md's ``## Unreleased`` section into ``## X.Y.Z — date``. Without it the three
   must already agree. If a later step fails, the files are put back as they were.
3. **Zips.** ``tools/build_extension.py`` builds one zip per platform (wheels for every Python
   the dependencies allow, size budget, Blender's tag list) into the output folder.
4. **Validated by Blender.** ``blender --command extension validate`` of the real Blender
   (``tools/blender_tree.sh``) on each zip; ``--no-blender`` leaves that to ``blender_ext.py``
   (the build already ran it) and says so.
5. **Checksums and notes.** ``SHA256SUMS`` (the format of ``sha256sum -c``) and
   ``RELEASE_NOTES.md``, made from this version's CHANGELOG section and the zips' table.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VERSION_RE = re.compile(r"^\d+\.\d+\.\d+$")
MAINTAINER_RE = re.compile(r"^[^<>@]+ <[^<>@\s]+@[^<>@\s]+\.[^<>@\s]+>$")
UNRELEASED = "## Unreleased"


class ReleaseError(Exception):
    """A release cannot go ahead; the message says what to change."""


def version_sources(root: Path) -> dict[str, str]:
    """The version written in each of the three places that carry it."""
    code = (root / "core" / "version.py").read_text(encoding="utf-8")
    match = re.search(r'^__version__ = "([^"]+)"$', code, re.M)
    return {"core/version.py": match.group(1) if match else "",
            "blender_manifest.toml": tomllib.loads((root / "blender_manifest.toml").read_text("utf-8"))["version"],
            "pyproject.toml": tomllib.loads((root / "pyproject.toml").read_text("utf-8"))["project"]["version"]}


def current_version(root: Path) -> str:
    """The one version of the tree, or :class:`ReleaseError` naming the files that disagree."""
    found = version_sources(root)
    if len(set(found.values())) != 1:
        raise ReleaseError("the version differs between files: "
                           + ", ".join(f"{k} {v!r}" for k, v in found.items())
                           + "; set it in one go with --version X.Y.Z")
    return next(iter(found.values()))


def publishable_problems(manifest: dict) -> list[str]:
    """What keeps the manifest from a publishable release (empty: nothing)."""
    problems = []
    if not MAINTAINER_RE.match(str(manifest.get("maintainer", ""))):
        problems.append(f"maintainer is {manifest.get('maintainer')!r}, not 'Name <email>'")
    if not re.match(r"^https?://\S+$", str(manifest.get("website", ""))):
        problems.append("no website")
    return problems


def changelog_section(text: str, heading: str) -> str:
    """The body of the CHANGELOG.md section whose heading starts with ``heading``."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("## ") and (line == heading or line.startswith(heading + " ")):
            body = []
            for nxt in lines[i + 1:]:
                if nxt.startswith("## "):
                    break
                body.append(nxt)
            return "\n".join(body).strip()
    raise ReleaseError(f"CHANGELOG.md has no section {heading!r}")


def bumped_files(root: Path, new: str, today: _dt.date) -> dict[Path, str]:
    """New contents of the files that carry the version, for version ``new`` (nothing written)."""
    old = current_version(root)
    if not VERSION_RE.match(new):
        raise ReleaseError(f"--version {new!r}: give MAJOR.MINOR.PATCH, for example 0.2.0")
    if tuple(map(int, new.split("."))) <= tuple(map(int, old.split("."))):
        raise ReleaseError(f"--version {new}: must be above the current {old}")
    changelog = (root / "CHANGELOG.md").read_text(encoding="utf-8")
    if not changelog_section(changelog, UNRELEASED):
        raise ReleaseError("CHANGELOG.md's '## Unreleased' section is empty: say what changed first")
    out: dict[Path, str] = {}
    for rel, pattern in (("core/version.py", r'^(__version__ = ")[^"]+(")$'),
                         ("blender_manifest.toml", r'^(version = ")[^"]+(")$'),
                         ("pyproject.toml", r'^(version = ")[^"]+(")$')):
        text = (root / rel).read_text(encoding="utf-8")
        text, n = re.subn(pattern, lambda m: m.group(1) + new + m.group(2), text, count=1, flags=re.M)
        if n != 1:
            raise ReleaseError(f"{rel}: no version line to bump")
        out[root / rel] = text
    out[root / "CHANGELOG.md"] = changelog.replace(
        UNRELEASED, f"{UNRELEASED}\n\n## {new} — {today.isoformat()}", 1)
    return out


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def release_notes(version: str, changes: str, zips: list[Path], draft: list[str], blender: str) -> str:
    """RELEASE_NOTES.md: the version's CHANGELOG section and a table of the zips."""
    rows = "\n".join(f"| `{z.name}` | {z.stat().st_size / 2**20:.1f} MiB | `{sha256(z)}` |" for z in zips)
    head = f"# Urushi {version}\n\n"
    if draft:
        head += ("> **Draft** — not publishable: " + "; ".join(draft)
                 + " (set them in blender_manifest.toml).\n\n")
    return (head + changes + "\n\n## Downloads\n\n| zip | size | SHA-256 |\n|---|---|---|\n" + rows
            + f"\n\nValidated by: {blender}.\nInstall: Blender ▸ Edit ▸ Preferences ▸ Get Extensions ▸ "
              "⌄ ▸ Install from Disk, or `blender --command extension install-file -r user_default -e ZIP`.\n")


def validate_with_blender(zips: list[Path]) -> str:
    """``blender --command extension validate`` on each zip, in the real Blender's tree."""
    tree = subprocess.run(["bash", str(ROOT / "tools" / "blender_tree.sh")], capture_output=True, text=True)
    if tree.returncode != 0:
        raise ReleaseError("the real Blender is not available (tools/blender_tree.sh failed): "
                           + (tree.stderr.strip().splitlines() or ["no message"])[-1])
    path = tree.stdout.strip().splitlines()[-1]
    version = ""
    for z in zips:
        proc = subprocess.run(["bash", str(ROOT / "tools" / "blender_run.sh"), path, "--",
                               "blender", "-q", "--command", "extension", "validate", str(z)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise ReleaseError(f"Blender refuses {z.name}: {(proc.stdout + proc.stderr).strip()}")
        version = (Path(path) / ".urushi-ready").read_text(encoding="utf-8").splitlines()[0]
    return f"`blender --command extension validate` ({version})"


def build(out: Path, no_wheels: bool) -> list[Path]:
    """The zips of tools/build_extension.py in ``out`` (an existing folder is refused)."""
    cmd = [sys.executable, str(ROOT / "tools" / "build_extension.py"), "--output-dir", str(out)]
    proc = subprocess.run(cmd + (["--no-wheels"] if no_wheels else []), capture_output=True, text=True)
    if proc.returncode != 0:
        raise ReleaseError("building the zips failed: " + (proc.stdout + proc.stderr).strip())
    return sorted(out.glob("*.zip"))


def release(args: argparse.Namespace, today: _dt.date) -> Path:
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text(encoding="utf-8"))
    problems = publishable_problems(manifest)
    if problems and not args.draft:
        raise ReleaseError("not publishable: " + "; ".join(problems)
                           + ". Set them in blender_manifest.toml, or build a draft (make release DRAFT=1)")
    originals: dict[Path, str] = {}
    created: Path | None = None
    if args.version:
        new = bumped_files(ROOT, args.version, today)
        originals = {p: p.read_text(encoding="utf-8") for p in new}
        for p, text in new.items():
            p.write_text(text, encoding="utf-8")
    try:
        version = current_version(ROOT)
        out = (args.output_dir or ROOT / "dist" / f"release-{version}").resolve()
        if out.exists():
            raise ReleaseError(f"{out} exists: a release never overwrites an earlier one; remove it first")
        out.mkdir(parents=True)
        created = out
        zips = build(out, args.no_wheels)
        checked = ("`blender_ext.py validate` of bpy only (--no-blender)" if args.no_blender
                   else validate_with_blender(zips))
        changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
        heading = f"## {version}" if f"\n## {version}" in changelog else UNRELEASED
        notes = release_notes(version, changelog_section(changelog, heading), zips, problems, checked)
        (out / "SHA256SUMS").write_text("".join(f"{sha256(z)}  {z.name}\n" for z in zips), encoding="utf-8")
        (out / "RELEASE_NOTES.md").write_text(notes, encoding="utf-8")
    except BaseException:  # a failed release leaves the tree and dist/ as they were
        for p, text in originals.items():
            p.write_text(text, encoding="utf-8")
        if created is not None:
            shutil.rmtree(created, ignore_errors=True)
        raise
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--version", help="the new version MAJOR.MINOR.PATCH (default: keep the current one)")
    parser.add_argument("--draft", action="store_true", help="build without a maintainer contact and website")
    parser.add_argument("--no-wheels", action="store_true", help="one source zip without wheels (tests)")
    parser.add_argument("--no-blender", action="store_true", help="skip the real Blender's validator")
    parser.add_argument("--output-dir", type=Path, help="where the release goes (default dist/release-VERSION)")
    args = parser.parse_args(argv)
    try:
        out = release(args, _dt.date.today())
    except ReleaseError as exc:
        print(f"release: error: {exc}", file=sys.stderr)
        return 2
    print(f"release: {out}" + ("  (DRAFT: not publishable)" if args.draft else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
