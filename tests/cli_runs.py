"""Running the command line in-process on a short flight, and what every ending of it must look like."""

from __future__ import annotations

import contextlib
import io
import re
import tempfile
import time
from pathlib import Path

from rtns.cli import main

SHORT_RUN = ["--t-end", "0.02", "--no-plots", "--quiet"]
TIME_CAP_S = 60.0  # a refusal comes before the integration; an accepted run is a 20 ms flight


def run_cli(args: list[str], *, short: bool = True) -> tuple[int, str, float]:
    """Exit status, stderr and wall time of ``rtns ARGS --out TMP`` (a 20 ms flight unless not ``short``)."""
    out = tempfile.mkdtemp(prefix="rtns-cli-")
    stderr, stdout = io.StringIO(), io.StringIO()
    started = time.perf_counter()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(stdout):
        code = main([*args, "--out", str(Path(out) / "run"), *(SHORT_RUN if short else ["--no-plots", "--quiet"])])
    return code, stderr.getvalue(), time.perf_counter() - started


def assert_clean_ending(code: int, stderr: str, seconds: float) -> None:
    assert code in (0, 2, 3), stderr
    assert "Traceback" not in stderr
    assert seconds < TIME_CAP_S
    if code:
        message = [line for line in stderr.splitlines() if not line.startswith("rtns: warning:")]
        # one line, or a list of fields (several invalid at once) each on its own indented line
        assert message[0].startswith("rtns: "), stderr
        assert all(line.startswith("  ") for line in message[1:]), stderr
        assert len(message[0]) < 600, "a message a person can read, not a dump"
        assert not re.search(r"\d{40}", stderr), "a number printed as hundreds of digits"
