"""The run as a value: a :class:`RunSpec` built in code or from a composed config, run by
:func:`run` into a :class:`Report` that saves itself.

    from neurosmc.run import from_overrides, run

    spec = from_overrides(["sim.num_seeds=8", "sim.duration=2"], config_name="reproduce")
    report = run(spec)
    print(report.tables())
    report.save("outputs/notebook")

The entry scripts in ``experiments/`` are this, with Hydra's command line, sweeps and exit codes
around it.
"""

from neurosmc.run.config import ConfigError, compose, from_config, from_overrides
from neurosmc.run.report import Report, SliceReport
from neurosmc.run.runner import check, run
from neurosmc.run.spec import RunSpec

__all__ = ["ConfigError", "Report", "RunSpec", "SliceReport", "check", "compose", "from_config", "from_overrides",
           "run"]
