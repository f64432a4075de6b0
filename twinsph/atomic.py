"""Files written whole or not at all: a reader never sees half of one.

Each file is written to a temporary file in the same folder, flushed to disk, given the mode
any other program's new file gets (0666 less the umask: 0644 under the usual umask 022, where
`tempfile.mkstemp` alone gives 0600) and renamed over the old one. A write that fails (a full
disk, a folder without write permission) removes the temporary file and raises `OSError`
naming the file it was writing.
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path


def default_file_mode() -> int:
    """0666 less the process's umask: the mode `open()` gives a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write `data` to `path` whole: a temporary file in the same folder, then a rename."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    except OSError as error:
        raise _naming(error, path) from error
    try:
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), default_file_mode())
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as error:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise _naming(error, path) from error
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """`atomic_write_bytes` of UTF-8 text."""
    atomic_write_bytes(path, text.encode())


def _naming(error: OSError, path: Path) -> OSError:
    """The same error with the file it concerns as its filename (a full disk's ENOSPC from
    write() names none)."""
    if error.filename is not None and error.errno != errno.ENOSPC:
        return error
    return type(error)(error.errno, error.strerror or str(error), str(path))
