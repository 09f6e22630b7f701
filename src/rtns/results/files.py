"""Atomic writing: a result file, and a run's whole output folder, either appear complete or not at all."""

from __future__ import annotations

import ctypes
import errno
import os
import secrets
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterable, Iterator

from rtns.interrupts import signals_held


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes files private; results follow the umask
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


class OutputFolderError(OSError):
    """An output folder that cannot be written or must not be replaced; the message names it."""


def write_netcdf(dataset, path: Path) -> Path:
    """Write an xarray Dataset to ``path`` (netCDF4), atomically, with Ctrl-C and SIGTERM held until the file
    is closed (rtns.interrupts; a fraction of a second for a run's result): a signal that breaks into the
    netCDF and HDF5 libraries mid-write leaves an open file behind them (suspected in a run that, interrupted,
    did not exit within 120 s)."""
    with signals_held():
        return atomic_write(path, lambda tmp: dataset.to_netcdf(tmp, engine="netcdf4"))


def load_netcdf_writer() -> None:
    """Import what a first netCDF write imports, by writing a one-value dataset to a temporary file: netCDF4,
    and the dask and distributed modules that xarray looks for as it writes (some 480 modules, several of them
    C extensions). The command line calls it with signals held (rtns.interrupts): a Ctrl-C that lands while a
    C extension initialises kills the interpreter even where the error is handled."""
    import xarray as xr

    with tempfile.TemporaryDirectory() as folder:
        write_netcdf(xr.Dataset({"value": ("index", [0.0])}), Path(folder) / "probe.nc")


MARKER = ".rtns-result"  # in every folder rtns writes whole: what it may replace without asking
STAGING_TAG = ".rtns-staging-"


def _replaceable(out: Path, known: Iterable[str]) -> bool:
    names = {p.name for p in out.iterdir()}
    return not names or MARKER in names or names <= set(known) | {n for n in names if n.endswith(".partial")}


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one atomic step (Linux renameat2 RENAME_EXCHANGE); False where it is unavailable."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OutputFolderError(err, f"cannot move the new result into {b}: {os.strerror(err)}")


def _remove_stale_staging(out: Path) -> None:
    """Staging folders left by runs that were killed (their process is gone)."""
    for stale in out.parent.glob(f".{out.name}{STAGING_TAG}*"):
        pid = stale.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(stale, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        pass
    return True


@contextmanager
def staged_folder(out: Path, known: Iterable[str] = ()) -> Iterator[Path]:
    """Write a whole output folder or nothing: yield an empty staging folder beside ``out``; when the block
    ends normally, put it in place of ``out`` in one rename, so ``out`` holds its older result until then and
    the new one after, never a mixture. On any exception (Ctrl-C included) the staging folder is removed and
    ``out`` is left as it was. ``out`` may be absent, empty, or a folder rtns wrote (its marker, or only the
    ``known`` file names); anything else is refused rather than deleted."""
    out = Path(os.path.abspath(out))
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"output folder {out} is a file")
    if out.is_dir():
        if not _replaceable(out, known):
            raise OutputFolderError(f"output folder {out} holds files rtns did not write; choose another folder "
                                    "(rtns replaces a folder's whole content)")
        if not os.access(out, os.W_OK):
            raise OutputFolderError(f"output folder {out} is read-only")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale_staging(out)
        # the pid ends the name, so a later run knows whether this staging folder's writer still lives
        stage = out.parent / f".{out.name}{STAGING_TAG}{secrets.token_hex(4)}-{os.getpid()}"
        stage.mkdir()
    except OSError as err:
        raise OutputFolderError(f"cannot write the output folder {out}: {err.strerror}") from None
    try:
        yield stage
        (stage / MARKER).write_text("written whole by rtns\n")
        if not out.exists():
            os.rename(stage, out)
        elif _exchange(stage, out):
            shutil.rmtree(stage)  # now the older result
        else:  # no atomic exchange here: the old result moves aside for the instant of the second rename
            old = stage.with_name(stage.name + "-old")
            os.rename(out, old)
            os.rename(stage, out)
            shutil.rmtree(old)
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
