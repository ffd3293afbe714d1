"""Writing files so that readers never see half of one: write to a temporary file next
to the target, then rename it into place. Each write gets its own temporary name, so
runs sharing a folder (a data cache, an evaluation cache) cannot trample each other, and
a failed write leaves neither a broken target nor a stray temporary file."""

import os
import tempfile


def write_atomically(path, write):
    """Call `write(tmp)` with a fresh temporary path that has `path`'s extension (numpy's
    savez appends .npz otherwise), then move it to `path`. The file gets ordinary
    permissions (mkstemp makes 0600)."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    base = os.path.basename(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=os.path.splitext(base)[1], dir=directory)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path
