"""Files written so that a crash, a full disk or Ctrl-C never leaves a half-written one behind."""
import os
import pathlib
import tempfile

import numpy as np


def write_npz_atomic(path, arrays):
    """`np.savez(path, **arrays)` through a temporary file in the same folder and `os.replace`."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        # Whatever went wrong (a full disk, Ctrl-C), the old file stays and no partial one is left.
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
