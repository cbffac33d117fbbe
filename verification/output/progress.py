"""A progress bar on stderr (tqdm), shown only on a terminal or when asked."""
from __future__ import annotations

import sys


class TimeBar:
    """Progress in simulated time from ``t0`` to ``t_end``; a no-op when disabled."""

    def __init__(self, t_end, desc="run", enabled=None, t0=0.0):
        if enabled is None:
            enabled = sys.stderr.isatty()
        self.bar = None
        self.t0, self.t_end = t0, t_end
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=1000, desc=desc, file=sys.stderr, leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| t={postfix} [{elapsed}<{remaining}]")
        self.last = 0

    def __call__(self, t):
        if self.bar is None:
            return
        k = int(1000 * (t - self.t0) / (self.t_end - self.t0))
        if k > self.last:
            self.bar.update(k - self.last)
            self.last = k
            self.bar.set_postfix_str(f"{t:.4g}", refresh=False)

    def close(self):
        if self.bar is not None:
            self.bar.close()
