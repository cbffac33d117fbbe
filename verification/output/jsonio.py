"""JSON output: full-precision floats (``repr``), NaN and infinity as null, atomic writes."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np


def plain(obj):
    """Convert numpy scalars/arrays, tuples and non-finite floats to JSON-ready values."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        if _finite_floats(obj):  # a profile's thousands of floats: as they are, not one call each
            return list(obj)
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "biu" or (obj.dtype.kind == "f" and np.isfinite(obj).all()):
            return obj.tolist()
        return plain(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def _finite_floats(seq) -> bool:
    """Whether ``seq`` holds only finite Python floats (a list of 3000 in ~0.1 ms)."""
    if not seq or not all(type(v) is float for v in seq):
        return False
    return bool(np.isfinite(np.fromiter(seq, float, len(seq))).all())


def dumps(obj, indent=2) -> str:
    return json.dumps(plain(obj), indent=indent, allow_nan=False)


class OutputError(ValueError):
    """An output path that cannot be written (reported as bad input, exit status 2)."""


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def check_output_path(path) -> Path:
    """``path`` as a :class:`Path` after checking that a regular file may be written there:
    an existing target must be a regular file (never a device, FIFO, folder or symlink,
    which a rename would replace), and its folder must exist or be creatable."""
    path = Path(path)
    if str(path) == "" or path.name in ("", ".", ".."):
        raise OutputError(f"{str(path)!r} is not a file name")
    if path.is_symlink():
        raise OutputError(f"{path}: is a symbolic link; give the path of a regular file")
    if path.exists() and not path.is_file():
        kind = "a folder" if path.is_dir() else "not a regular file (a device, FIFO or socket)"
        raise OutputError(f"{path}: is {kind}; refusing to replace it")
    ensure_folder(path.parent)
    return path


def ensure_folder(folder) -> Path:
    """Create ``folder`` (and parents) or raise :class:`OutputError` saying why not."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{folder}: exists and is not a folder") from None
    except OSError as exc:
        raise OutputError(f"{folder}: cannot create the folder ({exc.strerror or exc})") from None
    if not folder.is_dir():
        raise OutputError(f"{folder}: exists and is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{folder}: the folder is not writable")
    return folder


def _temp_sibling(path: Path) -> str:
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:100]}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
    os.close(fd)
    os.chmod(tmp, _umask_mode())  # the usual mode for new files, not mkstemp's 0600
    return tmp


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename
    (a reader never sees a partial file; see :func:`check_output_path` for the targets
    refused)."""
    path = check_output_path(path)
    tmp = _temp_sibling(path)
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_path(path):
    """A temporary sibling path to write into; ``os.replace(tmp, path)`` to publish it."""
    path = check_output_path(path)
    return Path(_temp_sibling(path))
