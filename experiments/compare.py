"""Two jobs or cells of a sweep, compared seed by seed on the seeds both ran (as a study's
``comparisons:`` do at the sweep's end):

    python experiments/compare.py outputs/multirun/<time> 'controller=smc,controller.Ks=100' \\
        'controller=nsmc,controller.Ks=20' --names 'SMC, Ks = 100' 'neuro-SMC, Ks = 20'
    python experiments/compare.py outputs/multirun/<time> 0.2 3.1      # by job label (job.cell)

Each of A and B is a job label of the sweep's summary (``3``, a grid's cell ``3.2``, a
reproduction's half ``0.nsmc``) or ``key=value`` pairs, separated by commas, that its overrides must
all hold. Prints the paired table (the errors and each joint's chattering: means with 95% CIs,
ratios with bootstrap CIs, signed-rank p-values, Holm-adjusted over the table) and writes
compare_<name>.md / .csv into ``--out`` (default: the sweep directory). Bad input is one ``error:``
line and exit status 2, nothing written.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from neurosmc.metrics.compare import SelectionError, select, write_comparison
from neurosmc.metrics.sweep import collect_jobs, swept_keys


def _name(a: str, b: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{a}_vs_{b}").strip("_")[:80]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("sweep", help="a multirun directory (its job directories with metrics.json)")
    parser.add_argument("a", help="the baseline: a job label or key=value,... of its overrides")
    parser.add_argument("b", help="the other: the same kinds of selector")
    parser.add_argument("--names", nargs=2, metavar=("NAME_A", "NAME_B"), help="what the table calls them")
    parser.add_argument("--name", help="the files' name: compare_<name>.md / .csv (default from the selectors)")
    parser.add_argument("--out", help="the directory the files go to (default: the sweep directory)")
    args = parser.parse_args(argv)
    sweep = Path(args.sweep)
    if not sweep.is_dir():
        print(f"error: {sweep}: no such sweep directory", file=sys.stderr)
        return 2
    rows = collect_jobs(sweep)
    if not rows:
        print(f"error: {sweep}: no job directories (.hydra/overrides.yaml) in it", file=sys.stderr)
        return 2
    names = tuple(args.names) if args.names else (args.a, args.b)
    out = Path(args.out) if args.out else sweep
    try:
        a, b = select(rows, args.a), select(rows, args.b)
        out.mkdir(parents=True, exist_ok=True)
        text = write_comparison(out, args.name or _name(args.a, args.b), a, b, names, swept_keys(rows))
    except SelectionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: --out {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
