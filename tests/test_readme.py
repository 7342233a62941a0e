"""The README's worked example of a new network runs as printed, on the fused kernel."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def _section(title: str) -> str:
    text = README.read_text()
    return text.split(title, 1)[1].split("\n### ", 1)[0]


def test_the_worked_example_of_a_new_network_runs_fused():
    blocks = re.findall(r"```python\n(.*?)```", _section("### A new network, from the user's own code"), re.S)
    assert len(blocks) == 2 and "class GaussianRBF(nn.Module)" in blocks[0]
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        exec(compile("\n".join(blocks), str(README), "exec"), namespace)  # noqa: S102 - the README's own code
    out = namespace["out"]
    assert out.metrics["execution"]["path"] == "fused"
    assert "'path': 'fused'" in printed.getvalue()
    assert out.metrics["diverged"] == 0 and out.metrics["rms_cartesian_error"]["mean"] < 0.05
