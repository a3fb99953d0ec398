"""
Opening world files safely: regular files only, of bounded size, never blocking.

Every world file is read through :func:`read_regular` (or checked by :func:`check_regular`
where a library opens it by name, as octomap-python does): a device, a FIFO, a socket or a
directory is refused by its kind, without a byte read and without blocking, and a file
over ``max_bytes`` by its size.  The messages name the file and the problem, never what the
file holds.
"""

import os
import stat

from .spec import WorldError

# the most bytes a world file may have unless the caller says otherwise (the node's
# max_world_file_mb default): room for the biggest real maps (a 100 MB .3dmap)
MAX_FILE_BYTES = 512 * 2 ** 20


def _kind(mode) -> str:
    for test, name in ((stat.S_ISDIR, 'a directory'), (stat.S_ISFIFO, 'a FIFO'),
                       (stat.S_ISSOCK, 'a socket'), (stat.S_ISCHR, 'a character device'),
                       (stat.S_ISBLK, 'a block device')):
        if test(mode):
            return name
    return 'not a regular file'


def _check_stat(path, st, max_bytes, what):
    if not stat.S_ISREG(st.st_mode):
        raise WorldError(f'{path}: not a regular file ({_kind(st.st_mode)}); a {what} must be '
                         'a regular file')
    if st.st_size > max_bytes:
        raise WorldError(f'{path}: {st.st_size / 2 ** 20:,.1f} MiB, more than the '
                         f'{max_bytes / 2 ** 20:,.1f} MiB a {what} may have '
                         '(max_world_file_mb)')


def check_regular(path, max_bytes: int = MAX_FILE_BYTES, what: str = 'world file'):
    """
    Raise WorldError unless ``path`` is a regular file of at most ``max_bytes``.

    Only ``stat`` (symbolic links followed): it never opens the file, so a FIFO cannot block
    it.  The parameter check of the node's ``world_file`` and the readers that a library opens
    by name (OctoMap) use it.
    """
    try:
        st = os.stat(path)
    except OSError as exc:
        raise WorldError(f'{path}: cannot read the {what}: {exc.strerror or "error"}') from None
    _check_stat(path, st, max_bytes, what)


def read_regular(path, max_bytes: int = MAX_FILE_BYTES, what: str = 'world file') -> bytes:
    """
    Return the bytes of the regular file ``path``, of at most ``max_bytes``, or WorldError.

    The file is opened non-blocking (a FIFO opens at once and is then refused by its kind),
    checked by ``fstat`` on the open descriptor (no race between the check and the read), and
    read to at most ``max_bytes`` + 1 bytes, so that a file growing meanwhile is refused too.
    """
    flags = os.O_RDONLY | getattr(os, 'O_NONBLOCK', 0) | getattr(os, 'O_CLOEXEC', 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise WorldError(f'{path}: cannot read the {what}: {exc.strerror or "error"}') from None
    try:
        _check_stat(path, os.fstat(fd), max_bytes, what)
        chunks, got = [], 0
        while got <= max_bytes:
            chunk = os.read(fd, min(1 << 24, max_bytes + 1 - got))
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
    except OSError as exc:
        raise WorldError(f'{path}: cannot read the {what}: {exc.strerror or "error"}') from None
    finally:
        os.close(fd)
    if got > max_bytes:
        raise WorldError(f'{path}: more than the {max_bytes / 2 ** 20:,.1f} MiB a {what} may '
                         'have (max_world_file_mb)')
    return b''.join(chunks)
