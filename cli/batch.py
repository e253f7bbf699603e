"""``urushi batch``: a whole measurement campaign from one campaign file (docs/campaign.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..core.util.numbers import integer

NAME = "batch"
HELP = "run a measurement campaign (CAMPAIGN.toml) into a library, calibration and report; resumable"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("campaign", metavar="CAMPAIGN.toml", help="the campaign file (docs/campaign.md)")
    parser.add_argument("-o", "--out", required=True, type=Path, metavar="DIR",
                        help="output folder: new, or an earlier run's folder to resume it")
    parser.add_argument("--jobs", type=integer(1, 1024, what="a number of processes"), default=None, metavar="N",
                        help="steps at a time on this machine, each its own process (default: the cores)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run the steps on a Dask distributed cluster instead (same Urushi and paths "
                             "on every worker)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run again the steps that failed before with unchanged inputs")


def files(args: argparse.Namespace):
    """The campaign file; the output folder (a file there is refused before any step runs)."""
    from ..core.util.paths import Output

    return [("CAMPAIGN.toml", args.campaign)], [Output("-o", args.out, folder=True)]


def run(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    from ..core.campaign.batch import run_campaign

    if args.jobs is not None and args.scheduler:
        from ..core.util.errors import UrushiInputError

        raise UrushiInputError("give --jobs or --scheduler, not both (a cluster decides its own parallelism)")
    result = run_campaign(args.campaign, args.out, jobs=args.jobs, scheduler=args.scheduler,
                          retry_failed=args.retry_failed, progress=ctx.progress).to_dict()
    if result["failed"] or result["blocked"]:
        # The campaign went on past its failures; say so once and end with status 2.
        ctx.fail(f"{result['failed']} of {result['n_steps']} steps failed and {result['blocked']} were not run "
                 f"(errors in {Path(result['out']) / 'batch.json'}); fix them and rerun, or --retry-failed")
    return result
