"""A campaign as steps: plain ``urushi`` commands on files, each keyed by what it reads.

Per sample: one ``roughness`` step per scan; ``merge`` of its bracket (with the white
reference) into ``samples/<slug>/hdr.exr`` and ``fit-flat`` of that image; or ``fit-curved``.
A step's *key* is the SHA-256 of its command, its arguments and the contents of every file it
reads (including the output of the step it follows) and Urushi's version: the same key means
the same result, so a rerun skips it (:mod:`.run`).
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..calibration.library import sha256_file
from ..version import __version__
from .spec import CURVED_FILES, STEP_COMMANDS, CampaignSpec, SampleSpec


@dataclass(frozen=True)
class Step:
    """One command of a campaign.

    ``argv`` follows the command name (``urushi COMMAND ARGV... --json``); ``reads`` are the
    files whose contents key the step; ``after`` the ids of steps whose outputs it reads;
    ``writes`` the files the command itself writes; ``result`` where its JSON result is kept.
    """

    id: str
    sample: str
    kind: str
    argv: tuple[str, ...]
    reads: tuple[Path, ...]
    after: tuple[str, ...]
    writes: tuple[Path, ...]
    result: Path

    @property
    def command(self) -> str:
        return STEP_COMMANDS[self.kind]


def option_argv(options: dict[str, Any], skip: tuple[str, ...] = ()) -> list[str]:
    """Command-line arguments of step options: ``deg_per_px = 0.0246`` → ``--deg-per-px 0.0246``.

    ``true`` adds a flag, ``false`` leaves it out, a list gives several values; floats are
    written with ``repr`` so that the command reads exactly the number of the file.

    Examples
    --------
    >>> option_argv({"k": 6, "offset": True, "pitch_um": [2.0, 2.0], "register": False})
    ['--k', '6', '--offset', '--pitch-um', '2.0', '2.0']
    """
    out: list[str] = []
    for key, value in options.items():
        if key in skip or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            out.append(flag)
        else:
            out += [flag, *(repr(v) if isinstance(v, float) else str(v)
                            for v in (value if isinstance(value, list) else [value]))]
    return out


def slug(name: str) -> str:
    """A folder name for a sample: lower case letters, digits and ``_``."""
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or "sample"


def _sample_steps(s: SampleSpec, folder: Path) -> list[Step]:
    steps: list[Step] = []
    stems: dict[str, int] = {}
    for scan in s.scans:
        stem = slug(scan.stem)
        stems[stem] = stems.get(stem, 0) + 1
        label = stem if stems[stem] == 1 else f"{stem}_{stems[stem]}"
        steps.append(Step(f"{folder.name}/roughness/{label}", s.name, "roughness",
                          (str(scan), *option_argv(s.options.get("roughness", {}))), (scan,), (),
                          (), folder / "roughness" / f"{label}.json"))
    if s.bracket:
        hdr = folder / "hdr.exr"
        # merge writes hdr.variance.exr beside the image unless told not to; fit-flat reads it.
        written = (hdr,) if s.options.get("merge", {}).get("no_variance") else (hdr, folder / "hdr.variance.exr")
        white = ["--white", *map(str, s.white)] if s.white else []
        merge = Step(f"{folder.name}/merge", s.name, "merge",
                     (*map(str, s.bracket), "-o", str(hdr), *white, *option_argv(s.options.get("merge", {}))),
                     (*s.bracket, *s.white), (), written, folder / "merge.json")
        steps.append(merge)
        steps.append(Step(f"{folder.name}/fit_flat", s.name, "fit_flat",
                          (str(hdr), *option_argv(s.options.get("fit_flat", {}))), (), (merge.id,),
                          (), folder / "fit_flat.json"))
    curved = s.options.get("fit_curved")
    if curved is not None:
        reads = tuple(Path(curved[k]) for k in CURVED_FILES if isinstance(curved.get(k), str))
        steps.append(Step(f"{folder.name}/fit_curved", s.name, "fit_curved", tuple(option_argv(curved)),
                          reads, (), (), folder / "fit_curved.json"))
    return steps


def campaign_steps(spec: CampaignSpec, out: Path) -> list[Step]:
    """Every step of ``spec`` with its outputs under ``out/samples/<slug>/``."""
    steps: list[Step] = []
    used: set[str] = set()
    for s in spec.samples:
        name = slug(s.name)
        k = 2
        while name in used:  # "Lacquer A" and "lacquer-a" get different folders
            name, k = f"{slug(s.name)}_{k}", k + 1
        used.add(name)
        steps += _sample_steps(s, out / "samples" / name)
    return steps


def step_key(step: Step, upstream: dict[str, list[Path]]) -> str:
    """The SHA-256 that decides whether ``step`` must run again.

    ``upstream`` maps the ids in ``step.after`` to the files those steps wrote (read here).
    """
    files = [*step.reads, *(p for dep in step.after for p in upstream[dep])]
    payload = {"urushi": __version__, "command": step.command, "argv": list(step.argv),
               "files": [[str(p), sha256_file(p)] for p in files]}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()
