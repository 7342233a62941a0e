"""Tuning: Hydra's Optuna sweeper tunes each study (an architecture, or a controller's gains) on
tuning seeds; the default and the tuned setting then run on held-out seeds, paired.

    python experiments/tune.py                  # rbf_like, gaussian_rbf, mlp: 20 trials each
    python experiments/tune.py trials=5 'studies=[rbf_like]' 'overrides=["sim.duration=2"]'
    python experiments/tune.py 'studies=[smc,super_twisting]' tuned_variants=baselines
    python experiments/tune.py 'studies=[smc]' trials=24 workers=4   # 4 searches at once, one study

A sweep cannot say "tune, then evaluate the winner elsewhere", so this script runs three commands
per study, each an ordinary ``run.py`` one: the search (``--multirun experiment=tuning/<study>``,
its trials and summary.csv under ``<out>/<study>/search``, Optuna's ``optimization_results.yaml``
there), then the default and the best setting on the held-out seeds (``<out>/<study>/default``,
``.../tuned``). Writes tuning.md, tuning.csv and tuning.png to its run directory
(``outputs/tune/<time>``) and prints the table; each study's best setting also as a variant file,
``<out>/<study>/tuned.yaml``, and with ``tuned_variants=<dir>`` as ``configs/variant/<dir>/<study>_tuned.yaml``
(on the study's own ``<dir>/<study>.yaml``: ``variant=<dir>/<study>_tuned`` runs it). Each command's
output goes to a ``.log`` beside its directory; a failed one is named in one line and the script
exits non-zero after the others.

With ``workers=N`` the search is N ``run.py --multirun`` searches at once, each its share of the
trials (``<out>/<study>/search/worker<i>``), on one Optuna study in a SQLite file
(``search/study.db``, Optuna's RDB storage: each search asks it for its next trial with every
other search's trials told, rather than Hydra's sweeper waiting on a whole batch of ``n_jobs``).
Worker i's sampler is seeded i (worker 0 as a single search), so their first, random trials
differ; the best over all of them is written to ``search/optimization_results.yaml``, as one search
writes it.
"""

from __future__ import annotations  # noqa: I001 (startup first, below)

import startup  # noqa: F401 - first: Ctrl-C while torch and Hydra load is one line
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from lifecycle import CONFIG_DIR, ConfigError, guarded, log, preflight, run_and_exit, run_dir
from neurosmc.files import copy_results, write_text
from neurosmc.metrics.tuning import write_tuning
from neurosmc.plots.tuning import figure_tuning
from neurosmc.run.config import override_value

RUN = Path(__file__).resolve().parent / "run.py"


def check(cfg: DictConfig) -> None:
    """One-line errors for a study that cannot run: an unknown study, trials or seeds below one, a
    variant directory without the studies' own variant files."""
    known = sorted(p.stem for p in (CONFIG_DIR / "experiment" / "tuning").glob("*.yaml")
                   if not p.stem.startswith("search"))
    unknown = [a for a in cfg.studies if a not in known]
    if not cfg.studies or unknown:
        raise ConfigError(f"studies: {unknown or 'none given'}; known: {', '.join(known)} "
                          "(configs/experiment/tuning/<name>.yaml)")
    if cfg.tuned_variants is not None:
        missing = [s for s in cfg.studies if not (CONFIG_DIR / "variant" / cfg.tuned_variants / f"{s}.yaml").is_file()]
        if missing:
            raise ConfigError(f"tuned_variants={cfg.tuned_variants}: no configs/variant/{cfg.tuned_variants}/"
                              f"<study>.yaml for {', '.join(missing)} (the tuned file is written on it)")
    if not 1 <= int(cfg.workers) <= int(cfg.trials):
        raise ConfigError(f"workers={cfg.workers}: from 1 to trials ({cfg.trials}) searches at once")
    if int(cfg.trials) < 1 or int(cfg.tuning_seeds) < 1 or int(cfg.held_out.num_seeds) < 2:
        raise ConfigError(f"trials and tuning_seeds must be at least 1 and held_out.num_seeds at least 2, got "
                          f"{cfg.trials}, {cfg.tuning_seeds} and {cfg.held_out.num_seeds}")
    seeded = [o for o in cfg.overrides if str(o).split("=", 1)[0].lstrip("+~") in ("seed", "sim.num_seeds")]
    if seeded:
        raise ConfigError(f"overrides {seeded}: the seeds are tuning_seeds and held_out's, not overrides")
    if int(cfg.held_out.seed) < int(cfg.tuning_seeds):
        raise ConfigError(f"held_out.seed={cfg.held_out.seed} overlaps the tuning seeds 0 .. "
                          f"{int(cfg.tuning_seeds) - 1}")


def run_py(args: list[str], log_path: Path) -> bool:
    """``run.py`` with ``args``, its output into ``log_path``; the trial lines shown as they come."""
    with open(log_path, "w") as out:
        process = subprocess.Popen([sys.executable, str(RUN), *args], stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        for line in process.stdout:
            out.write(line)
            if "[HYDRA] \t#" in line:  # a trial starting
                print("   ", line.split("\t", 1)[1].strip()[:140], flush=True)
        return process.wait() == 0


def search_in_parallel(cfg: DictConfig, study: str, args: list[str], search: Path) -> bool:
    """``cfg.workers`` searches of ``args`` at once on one study stored in ``search/study.db``, the
    trials split between them; the best of all their trials in ``search/optimization_results.yaml``."""
    import optuna

    search.mkdir(parents=True, exist_ok=True)
    storage = f"sqlite:///{(search / 'study.db').resolve()}"
    workers = int(cfg.workers)
    shares = [int(cfg.trials) // workers + (i < int(cfg.trials) % workers) for i in range(workers)]
    # the storage's tables and the study made here, once: searches that each made them would race
    optuna.create_study(study_name=study, storage=storage, direction="minimize", load_if_exists=True)  # (search.yaml's)
    processes = []
    for i, share in enumerate(shares):
        log_path = search.parent / f"search_worker{i}.log"
        with open(log_path, "w") as out:
            processes.append((log_path, subprocess.Popen(
                [sys.executable, str(RUN), *args, f"hydra.sweep.dir={search / f'worker{i}'}",
                 f"hydra.sweeper.n_trials={share}", f"hydra.sweeper.storage={override_value(storage)}",
                 f"hydra.sweeper.study_name={study}", f"hydra.sweeper.sampler.seed={i}"],
                stdout=out, stderr=subprocess.STDOUT, text=True)))
    print(f"    {workers} searches at once ({', '.join(map(str, shares))} trials) on {storage}", flush=True)
    failed = [str(path) for path, process in processes if process.wait() != 0]
    if failed:
        print(f"error: {study}: {len(failed)} of {workers} searches failed; see {', '.join(failed)}",
              file=sys.stderr)
        return False
    found = optuna.load_study(study_name=study, storage=storage)
    done = [t for t in found.trials if t.state == optuna.trial.TrialState.COMPLETE]
    print(f"    {len(done)} of {len(found.trials)} trials complete", flush=True)
    best = found.best_trial
    OmegaConf.save(OmegaConf.create({"name": "optuna", "best_params": best.params, "best_value": best.value,
                                     "trials": len(found.trials), "workers": workers}),
                   search / "optimization_results.yaml")
    return True


def setting(run_directory: Path, keys) -> dict:
    """The values a run used for the searched config ``keys``, from its resolved config."""
    cfg = OmegaConf.load(run_directory / ".hydra" / "config.yaml")
    return {key: OmegaConf.select(cfg, key) for key in keys}


def variant_text(study: str, best: dict, found, cfg: DictConfig, on: str | None) -> str:
    """A variant file of the best setting: ``# @package _global_``, the study's own variant file as
    its default (``on``: ``<dir>/<study>``, or none), and each searched key at its value."""
    nested: dict = {}
    for key, value in best.items():
        *path, last = key.split(".")
        node = nested
        for part in path:
            node = node.setdefault(part, {})
        node[last] = value
    head = ["# @package _global_",
            f"# {study} at the setting experiments/tune.py found: the best of {int(cfg.trials)} Optuna trials on the "
            f"tuning seeds 0-{int(cfg.tuning_seeds) - 1}",
            f"# (objective {float(found.best_value):.4g} m; overrides {list(cfg.overrides) or 'none'}). Written by "
            f"tune.py; rerun it to regenerate."]
    if on is not None:
        head += ["defaults:", f"  - {on}"]
    return "\n".join(head) + "\n" + OmegaConf.to_yaml(OmegaConf.create(nested))


def tune_one(cfg: DictConfig, architecture: str, out: Path) -> dict | None:
    """The search and the two held-out runs of one study (None where a command failed)."""
    here = out / architecture
    here.mkdir(parents=True, exist_ok=True)
    extra = list(cfg.overrides)
    started = time.perf_counter()
    print(f"{architecture}: searching, {cfg.trials} trials on {cfg.tuning_seeds} tuning seeds", flush=True)
    search = here / "search"
    args = ["--multirun", f"experiment=tuning/{architecture}", "seed=0", f"sim.num_seeds={int(cfg.tuning_seeds)}",
            *extra]
    if int(cfg.workers) > 1:
        if not search_in_parallel(cfg, architecture, args, search):
            return None
    elif not run_py([*args, f"hydra.sweep.dir={search}", f"hydra.sweeper.n_trials={int(cfg.trials)}"],
                    here / "search.log"):
        print(f"error: {architecture}: the search failed; see {here / 'search.log'}", file=sys.stderr)
        return None
    found = OmegaConf.load(search / "optimization_results.yaml")
    if not math.isfinite(float(found.best_value)):  # every trial lost a seed or failed: nothing to evaluate
        print(f"error: {architecture}: no trial kept every tuning seed (best objective {found.best_value}); see "
              f"{search / 'summary.md'}", file=sys.stderr)
        return None
    best = {str(k): v for k, v in found.best_params.items()}
    print(f"{architecture}: best {float(found.best_value):.3e} m ({', '.join(f'{k}={v}' for k, v in best.items())}), "
          f"{time.perf_counter() - started:.0f} s; held-out runs", flush=True)
    held = [f"experiment=tuning/{architecture}", f"seed={int(cfg.held_out.seed)}",
            f"sim.num_seeds={int(cfg.held_out.num_seeds)}", *extra]
    runs = {}
    for which, more in (("default", []), ("tuned", [f"{k}={v}" for k, v in best.items()])):
        directory = here / which
        if not run_py([*held, *more, f"hydra.run.dir={directory}"], here / f"{which}.log"):
            print(f"error: {architecture}: the {which} held-out run failed; see {here / f'{which}.log'}",
                  file=sys.stderr)
            return None
        runs[which] = {"setting": setting(directory, best),
                       "metrics": json.loads((directory / "metrics.json").read_text())}
    on = None if cfg.tuned_variants is None else f"{cfg.tuned_variants}/{architecture}"
    text = variant_text(architecture, best, found, cfg, on)
    write_text(here / "tuned.yaml", text)
    if on is not None:
        write_text(CONFIG_DIR / "variant" / cfg.tuned_variants / f"{architecture}_tuned.yaml", text)
    return {"study": architecture, **runs, "search": {"trials": int(cfg.trials), "best_value": float(found.best_value)}}


def tune(cfg: DictConfig) -> list[dict]:
    check(cfg)
    out = run_dir()
    log.info("tuning %s, %d trials each, output %s", ", ".join(cfg.studies), cfg.trials, out)
    studies, failed = [], []
    for architecture in cfg.studies:
        study = tune_one(cfg, architecture, out)
        (studies if study is not None else failed).append(study or architecture)
    if studies:
        print(write_tuning(out, studies))
        figure_tuning(studies, out / "tuning.png")
        print(f"Written to {out}")
        if cfg.findings:  # the docs' Findings page: its table and figure regenerated
            copy_results(out, cfg.findings)
    if failed:
        print(f"error: {len(failed)} of {len(cfg.studies)} studies failed: {', '.join(failed)}",
              file=sys.stderr)
        sys.exit(1)
    return studies


@hydra.main(version_base="1.3", config_path="../configs", config_name="tune")
def main(cfg: DictConfig) -> None:
    guarded(lambda: tune(cfg))


if __name__ == "__main__":
    preflight("tune")
    run_and_exit(main)
