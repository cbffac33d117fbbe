"""Matplotlib without a display, and PNGs written atomically (temporary file, rename)."""
from __future__ import annotations

import os

from verification.output.jsonio import OutputError, atomic_path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no screen needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig, path, dpi=100):
    """Write ``fig`` to ``path`` as PNG via a temporary sibling file, then close it."""
    tmp = atomic_path(path)
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        os.replace(tmp, path)
    except OSError as exc:  # a full disk, a file-size limit: name the file, leave no partial one
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
    finally:
        pyplot().close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
