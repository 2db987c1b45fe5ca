"""Atomic file output: write to a temporary file beside the target, then rename.

A crash, a kill or an exception never leaves a half-written output behind: either the
complete new file is in place or the target is untouched (``os.replace`` is atomic on
POSIX file systems). A process killed while writing (``SIGKILL``, power loss) leaves its
temporary file, ``.<name>.<host>.<pid>.<random><suffix>.tmp``; the next write of the same
target on that host removes those of processes that no longer run.
"""

from __future__ import annotations

import contextlib
import glob
import os
import socket
import tempfile
from pathlib import Path
from typing import Iterator

__all__ = ["atomic_path", "write_text_atomic"]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path; on success rename it to ``path``, on error delete it.

    Parameters
    ----------
    path : path-like
        The final output file. Its parent directory is created if needed.
    suffix : str, optional
        Suffix of the temporary file (some writers choose the format by suffix);
        defaults to the suffix of ``path``.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    owner = f".{target.name}.{_host()}."
    _remove_stale(target.parent, owner)
    fd, tmp = tempfile.mkstemp(
        prefix=f"{owner}{os.getpid()}.",
        suffix=(target.suffix if suffix is None else suffix) + ".tmp", dir=target.parent,
    )
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp creates 0600; outputs get the usual mode
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def _host() -> str:
    return socket.gethostname().replace(os.sep, "_") or "host"


def _pid_running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _remove_stale(directory: Path, owner: str) -> None:
    """Delete ``<owner><pid>.*.tmp`` files in ``directory`` whose process has ended."""
    for stale in directory.glob(glob.escape(owner) + "*.tmp"):
        pid = stale.name[len(owner):].split(".", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_running(int(pid)):
            with contextlib.suppress(FileNotFoundError):
                stale.unlink()


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
