"""Where a writer puts its output file.

Every writer of this package writes to a temporary file beside its output and renames it into
place when complete, so that a failed or interrupted write leaves no half-written file. A rename
replaces whatever the name points at: a symbolic link would be swapped for a regular file (its
target left unchanged), and a device or pipe (``/dev/null``, a FIFO another program reads) would
be removed. :func:`output_target` says which file to write instead, or refuses.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["output_target"]


def output_target(path: str | os.PathLike) -> Path:
    """The regular file to create or replace for the output ``path``.

    Parameters
    ----------
    path : str or path-like
        The output name as given.

    Returns
    -------
    Path
        ``path`` itself, or for a symbolic link its target (written there, the link kept).

    Raises
    ------
    IsADirectoryError
        When the path (or the link's target) is a directory.
    ValueError
        When it exists and is not a regular file (a device, a pipe, a socket), or it is a link
        that cannot be followed (a loop).
    """
    p = Path(path)
    if p.is_symlink():
        try:
            p = p.resolve(strict=False)
        except (OSError, RuntimeError) as exc:  # a link loop
            raise ValueError(f"{path}: a symbolic link that cannot be followed ({exc})") from None
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        return p
    except OSError as exc:
        raise ValueError(f"{path}: cannot be examined ({exc.strerror or exc})") from None
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(f"{path} is a directory; name a file to write")
    if not stat.S_ISREG(mode):
        raise ValueError(
            f"{path} exists and is not a regular file (a device, pipe or socket): the output is "
            "written to a temporary file and renamed into place, which would replace it; name a "
            "file to write"
        )
    return p
