"""A run interrupted at a random moment (Ctrl-C, SIGTERM, SIGKILL) leaves its output folder holding either the
older complete result or the new complete one, nothing else; the folder is written whole by one rename."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rtns.results.files import MARKER, OutputFolderError, staged_folder

RUN = ["--preset", "prototype", "--t-end", "0.2", "--quiet"]


def _command(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "rtns.cli", "simulate", *RUN, "--out", str(out), *extra]


def _snapshot(folder: Path) -> dict[str, bytes] | None:
    if not folder.exists():
        return None
    return {p.name: p.read_bytes() for p in folder.iterdir()}


@pytest.fixture(scope="module")
def older_result(tmp_path_factory) -> tuple[Path, float]:
    """A complete earlier result (a different flight, so it cannot be mistaken for the new one) and the wall
    time of one whole run, over which the interrupts are spread."""
    folder = tmp_path_factory.mktemp("older") / "run"
    started = time.perf_counter()
    subprocess.run(_command(folder, "--set", "rocket.launch_angle_deg=20"), check=True, capture_output=True)
    return folder, time.perf_counter() - started


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["INT", "TERM", "KILL"])
@pytest.mark.parametrize("start", ["empty", "older"])
def test_an_interrupted_run_leaves_the_older_result_or_the_new_one(signum, start, older_result, tmp_path):
    older, whole_run_s = older_result
    rng = np.random.default_rng([signum, start == "older"])
    for trial in range(2):
        out = tmp_path / f"trial{trial}" / "run"
        out.parent.mkdir()
        if start == "older":
            shutil.copytree(older, out)
        before = _snapshot(out)
        process = subprocess.Popen(_command(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(rng.uniform(0.2, 1.1) * whole_run_s)
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=120)
        after = _snapshot(out)
        finished = after is not None and after != before
        if finished:  # the new result, whole: every file, a summary of the new flight
            assert set(after) == set(os.listdir(older)), sorted(after)
            summary = json.loads(after["summary.json"])
            assert summary["stopped"] == "t_end"
        else:
            assert after == before
        if signum != signal.SIGKILL and not (finished and process.returncode == -signum):
            # a signal it could catch (and not one that came as the interpreter shut down after the run):
            # it cleans up and says so in one line
            assert process.returncode in (0, 130, 143), stderr
            if process.returncode:
                assert stderr.strip().splitlines() == [f"rtns: {'interrupted' if signum == signal.SIGINT else 'terminated'}"]
                assert "Traceback" not in stderr
            assert not [p for p in out.parent.iterdir() if p.name != "run"], "staging left behind"
    # a killed run's staging folder is removed by the next run into the same folder
    if signum == signal.SIGKILL:
        subprocess.run(_command(out), check=True, capture_output=True)
        assert [p.name for p in out.parent.iterdir()] == ["run"]


def test_a_folder_rtns_did_not_write_is_refused_not_replaced(tmp_path):
    (tmp_path / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputFolderError, match="did not write"):
        with staged_folder(tmp_path):
            pass
    assert (tmp_path / "thesis.tex").read_text() == "years of work"


def test_a_failing_block_leaves_the_older_result_and_no_staging(tmp_path):
    out = tmp_path / "run"
    with staged_folder(out) as stage:
        (stage / "summary.json").write_text("old")
    with pytest.raises(RuntimeError):
        with staged_folder(out) as stage:
            (stage / "summary.json").write_text("new")
            raise RuntimeError("blew up")
    assert (out / "summary.json").read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["run"]
    with staged_folder(out) as stage:
        (stage / "summary.json").write_text("new")
    assert (out / "summary.json").read_text() == "new"
    assert sorted(os.listdir(out)) == [MARKER, "summary.json"]


def test_an_output_folder_under_a_file_is_refused_before_the_run(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputFolderError, match="cannot write the output folder"):
        with staged_folder(tmp_path / "file" / "run"):
            pytest.fail("the block must not run")


def test_a_signal_that_lands_inside_an_extensions_import_ends_as_that_signal(monkeypatch, capsys):
    """Ctrl-C or SIGTERM during a C extension's initialisation surfaces as its ImportError, raised from the
    signal: still one line and 130 or 143, not a traceback."""
    import rtns.cli as cli

    for signal_exception, code in ((KeyboardInterrupt(), 130), (SystemExit(143), 143)):
        def broken_import(args, raised=signal_exception):
            try:
                raise raised
            except BaseException as err:
                raise ImportError("initialization failed") from err

        monkeypatch.setattr(cli, "_command", broken_import)
        assert cli.main(["presets"]) == code
        if code == 130:
            assert capsys.readouterr().err == "rtns: interrupted\n"


@pytest.mark.parametrize("signum, code, line", [(signal.SIGINT, 130, "rtns: interrupted"),
                                               (signal.SIGTERM, 143, "rtns: terminated")], ids=["INT", "TERM"])
def test_a_signal_an_extension_turns_into_its_own_error_still_ends_as_that_signal(signum, code, line, monkeypatch,
                                                                                capsys):
    """A signal whose exception a C extension replaces by its own, without the chain (matplotlib's Agg drawing
    gave 'ValueError: Invalid bounding box' for a SIGTERM): main's handler saw the signal, so the run still
    ends as it, in one line."""
    import rtns.cli as cli

    def drawing(args):
        lost = False
        try:
            os.kill(os.getpid(), signum)
            time.sleep(0.05)  # the handler runs between bytecodes: give it the chance to break in
        except BaseException:
            lost = True
        if lost:
            raise ValueError("Invalid bounding box")
        return 0

    monkeypatch.setattr(cli, "_command", drawing)
    assert cli.main(["presets"]) == code
    assert capsys.readouterr().err.splitlines() == [line]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # main's handlers are gone again


def test_an_ordinary_error_is_not_taken_for_an_interrupt(monkeypatch):
    import rtns.cli as cli

    def broken(args):
        raise ImportError("a real bug")

    monkeypatch.setattr(cli, "_command", broken)
    with pytest.raises(ImportError, match="a real bug"):
        cli.main(["presets"])


def test_a_signal_held_back_is_delivered_once_the_block_ends():
    """Ctrl-C inside signals_held does not break the block off; it arrives, once, when the block ends."""
    from rtns.interrupts import signals_held

    finished = []
    with pytest.raises(KeyboardInterrupt):
        with signals_held():
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs between bytecodes: give it the chance to break in
            finished.append(True)
    assert finished == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


PROBE = """
import sys
import rtns.cli as cli
argv = sys.argv[1:]
cli._load_libraries(cli._parser().parse_args(argv))
before = set(sys.modules)
assert cli.main(argv) == 0
late = sorted(m for m in set(sys.modules) - before if (getattr(sys.modules[m], "__file__", "") or "").endswith(".so"))
print(" ".join(late))
"""


@pytest.mark.slow
def test_a_run_initialises_no_c_extension_after_the_held_libraries(tmp_path):
    """Everything a run's C extensions need is imported while signals are held (cli._load_libraries): one that
    initialises later, as netCDF4 and dask's did on the first write, lets a Ctrl-C kill the interpreter (the
    run then ended with 'rtns: interrupted' but died of SIGINT, -2, in one of 491 tests)."""
    out = subprocess.run([sys.executable, "-c", PROBE, "simulate", *RUN, "--out", str(tmp_path / "run")],
                         capture_output=True, text=True, check=True).stdout
    assert out.splitlines()[-1].strip() == "", out.splitlines()[-1]
