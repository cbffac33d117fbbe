"""The compiled backend: the same pair sums as :mod:`.density` and :mod:`.forces`, as numba
loops over the pair list, and the h iteration (every pass and Newton step) as one call.

The NumPy code is the reference and the documentation of every sum; this module repeats
them pair by pair (each unordered pair visited once, both ends updated: a serial
symmetric loop, so no scatter races and no per-chunk temporaries) and is verified
against it to round-off (``tests/solver/test_fast.py``: density, ``h``, ``f``, accelerations,
``du/dt`` in 1-3-D, periodic/open/walls, viscous/inviscid, every switch). The negative
controls (``fault``, ``antisymmetric=False``) exist only in the NumPy code, which runs
them whatever the backend.

``available()`` tells whether numba can be imported; :func:`resolve` turns ``"auto"``
into ``"numba"`` when it can, else ``"numpy"`` with a one-line notice on stderr. The
first call compiles (cached on disk by numba's ``cache=True``); :func:`warm_up` does it
ahead and returns the seconds it took, which benchmarks report apart from run time.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["available", "resolve", "warm_up", "density_sums", "h_iterate", "force_sums", "gradient_sums",
           "signed_sums", "pair_min", "touching", "release_buffers"]

BACKENDS = ("auto", "numpy", "numba")
# below this many particles the loops run serially whatever the thread count: starting the
# threads costs more than they save (measured: ~1e4 pairs per thread to break even)
THREADED_MIN_PARTICLES = 2000
_THREADS = {"n": 1, "workers": 1}  # the loops' thread count (set_threads), and numba's (Workers)
# a threaded loop is cut into this many slices per thread, handed out one at a time to
# whichever thread comes free (:func:`_take`), each summed into its own rows, the rows then
# added in slice order: a thread slowed by another process takes fewer slices, and the
# numbers depend on the thread count alone, never on which thread ran what. Measured (the
# force loop of a 3-D Sedov at 32^3 on two threads, 40 interleaved calls): 1, 2, 4 and 8
# slices per thread took 27.3, 24.9, 23.9 and 25.4 ms (medians); each slice's rows cost
# memory (10^6 particles in 3-D: a peak of 2.75 GiB with 2 per thread, 3.0 GiB with 4)
SLICES_PER_THREAD = 2
CELL_FRACTION = 1.0  # cell side over the median search radius (measured fastest of 0.5, 0.75, 1: Sedov 3-D 32^3)
_PAIRS_PER_PARTICLE = {}  # per dimension, from the last search: the next one's buffer size
_SLICE_PAIRS = {}  # per (dimension, slices): the last threaded search's pairs per particle of each slice
_NOTICE = {"shown": False}
try:
    _TICKS = os.sysconf("SC_CLK_TCK")  # /proc/stat's unit
except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
    _TICKS = 100


class _Recycled:
    """The search's large buffers, kept for the next searches and reused once nothing refers
    to them any more (no view of them is alive: their reference count is that of a buffer
    held here alone, measured at import in the same way).

    Memory new from the system is given page by page on first touch; on this project's
    machine that made a rebuild of a 32^3 list take 100-200 ms instead of 25 ms while its
    buffers (~60 MB, beyond ``malloc``'s reuse limit of 32 MB) were fresh. Two buffers of a
    kind are kept, as a list is built while the one it replaces is still in use; each is an
    eighth longer than asked for, as a list grows from build to build. A buffer is reused
    only for a request of at least half its size, so one large run's buffers are let go by
    the next smaller one."""

    KEEP = 2

    def __init__(self):
        self._held: dict[tuple, list[np.ndarray]] = {}
        self._free = self._references([np.empty(1)], 0)  # those of a buffer nothing else refers to

    @staticmethod
    def _references(held, k):
        return sys.getrefcount(held[k])

    def empty(self, kind: str, size: int, dtype) -> np.ndarray:
        """A 1-D buffer of at least ``size`` elements (its whole length: take a view)."""
        held = self._held.setdefault((kind, np.dtype(dtype)), [])
        size = int(size)
        for k in range(len(held)):
            if self._references(held, k) == self._free and size <= held[k].shape[0] <= 2 * size + 2048:
                held.append(held.pop(k))  # the most recently used last
                return held[-1]
        buf = np.empty(size + size // 8 + 1024, dtype)  # room for a list that grows
        held.append(buf)
        del held[:-self.KEEP]
        return buf

    def clear(self):
        self._held.clear()


_RECYCLED = _Recycled()


def release_buffers() -> None:
    """Let go of the search's kept buffers and the threaded sums' rows (a run's end: a list
    still alive keeps its own)."""
    _RECYCLED.clear()


@dataclass(frozen=True)
class CellIndex:
    """The compiled search's list by searching cell: each particle's cell at the build
    (``cell``); each cell's first pair (``first``, the list being grouped by the cell that
    searched, with one more entry: the list's length); each cell's largest radius; the
    grid (cell sides, cells per side, periodic lengths; 3-D, padded). A particle's pairs
    lie in the ranges of its own cell and of the cells whose search window holds its cell,
    so the scan for active pairs (:func:`touching`) skips the other cells' ranges."""

    cell: np.ndarray
    first: np.ndarray
    rcell: np.ndarray
    size: np.ndarray
    ncell: np.ndarray
    periodic: np.ndarray

# Threads that wait without spinning. Numba's OpenMP layer (GNU libgomp here) keeps an idle
# thread spinning for a while before it sleeps; beside a busy core that spin takes the CPU
# from the thread holding the work. Measured here, 3-D Sedov 24^3 to t = 0.05 as a whole
# process, another process keeping one of the two cores busy: 2 threads took 10.5 s of CPU
# and 9.1 s of wall (spinning) against 4.3 s and 4.7 s waiting passively (one thread: 4.2 s
# and 4.5 s); on an idle machine passive waiting costs a few per cent of wall
# (benchmarks/bench_threads.py measures both). Set before the OpenMP runtime loads (at
# numba's first parallel call); a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

try:  # numba is a core dependency; a platform without wheels falls back to NumPy
    import numba as _nb
    from numba.core import cgutils as _cgutils
    from numba.extending import intrinsic as _intrinsic
except ImportError:  # pragma: no cover - exercised only where numba cannot be installed
    _nb = None


def _registries_without_scipy() -> None:
    """Load numba's array implementations without its BLAS probe.

    At its first compilation or cache load numba imports ``numba.np.arraymath``, which asks
    once whether SciPy's BLAS can be imported and so imports ``scipy.linalg``: 0.21 s of CPU
    in every process (measured here, a 3-D Sedov 24^3 run of 3.4 s in all), although no loop
    here calls BLAS and nothing else in a run imports SciPy. The answer gates one thing only:
    whether ``np.convolve``/``np.correlate`` in compiled code use BLAS's inner product or a
    plain loop. So, while SciPy is not imported yet, the probe is told "no" for that one
    import and given back at once; ``np.dot`` and ``np.linalg`` in compiled code still ask
    the real probe when they are compiled. Where SciPy is already imported the probe costs
    nothing and is left alone."""
    if _nb is None or "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    try:
        from numba.np import linalg as nb_linalg
    except ImportError:  # pragma: no cover - a numba laid out otherwise: pay the probe
        return
    probe = getattr(nb_linalg, "ensure_blas", None)
    if probe is None:  # pragma: no cover
        return

    def no_blas():
        raise ImportError("not probed: the compiled loops make no BLAS call")

    nb_linalg.ensure_blas = no_blas
    try:
        from numba.np import arraymath  # (reads the probe once, at its import)
    finally:
        nb_linalg.ensure_blas = probe
    if getattr(arraymath, "ensure_blas", None) is no_blas:  # its own name for it, bound at import
        arraymath.ensure_blas = probe


_registries_without_scipy()


def available() -> bool:
    return _nb is not None


def resolve(backend: str) -> str:
    """``"auto"`` -> ``"numba"`` if importable, else ``"numpy"`` (with a notice, once)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "numpy":
        return "numpy"
    if _nb is None:
        if backend == "numba":
            raise ValueError("backend 'numba' asked for, but numba cannot be imported here: "
                             "pip install numba, or --backend numpy")
        if not _NOTICE["shown"]:
            print("sphverify: numba is not available; using the NumPy backend (slower)", file=sys.stderr)
            _NOTICE["shown"] = True
        return "numpy"
    return "numba"


def available_cpus() -> set:
    """The CPUs this process may run on (its CPU affinity, as ``taskset`` or a container
    sets it), not the machine's."""
    try:
        return os.sched_getaffinity(0)
    except (AttributeError, OSError):  # pragma: no cover - platforms without affinity
        return set(range(os.cpu_count() or 1))


def available_cores() -> int:
    """How many cores this process may run on (:func:`available_cpus`)."""
    return max(1, len(available_cpus()))


def set_threads(n: int | None) -> int:
    """The number of threads the compiled loops use from now on (None: every available
    core); 1 runs the serial loops. Returns the number set."""
    n = available_cores() if n is None else int(n)
    if n < 1:
        raise ValueError(f"threads must be at least 1, got {n}")
    if _nb is not None:
        n = min(n, _nb.config.NUMBA_NUM_THREADS)  # numba's pool is sized at start-up
    _THREADS["n"] = _THREADS["workers"] = 0  # so that use_threads sets numba's count as well
    use_threads(n)
    return n


def use_threads(n: int) -> None:
    """Switch to ``n`` threads already validated by :func:`set_threads` (cheap: called
    before every evaluation). ``n`` sets the loops' slices; how many of numba's threads
    take them follows the machine's load (:class:`Workers`)."""
    if _THREADS["n"] != n:
        _THREADS["n"] = n
        WORKERS.reset(n)
    if _nb is not None and n > 1:
        w = WORKERS.follow()
        if w != _THREADS["workers"]:
            _nb.set_num_threads(w)
            _THREADS["workers"] = w


def _cpu_idle(cpus) -> float | None:
    """Seconds the CPUs ``cpus`` have been idle since boot (``/proc/stat``), or None where
    the file cannot be read or parsed, or lists none of them (a container numbering its
    CPUs otherwise)."""
    try:
        with open("/proc/stat") as f:
            lines = f.read().splitlines()
        ticks, seen = 0, 0
        for line in lines:
            name, *fields = line.split() or ("",)
            if name.startswith("cpu") and name[3:].isdigit() and int(name[3:]) in cpus:
                ticks += int(fields[3])
                seen += 1
    except (OSError, ValueError, IndexError):
        return None
    return ticks / _TICKS if seen else None


def _run_queue_wait() -> float | None:
    """Seconds this process's threads have spent runnable but waiting for a CPU
    (``/proc/self/task/*/schedstat``, its second field), or None."""
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return None
    waited = 0
    for task in tasks:
        try:
            with open(f"/proc/self/task/{task}/schedstat") as f:
                waited += int(f.read().split()[1])
        except (OSError, IndexError, ValueError):  # a thread gone since the listing
            continue
    return waited * 1e-9


class Workers:
    """How many of numba's threads take a threaded loop's slices, following the load.

    A loop's slices are set by the thread count asked for, and its numbers by its slices
    alone (:data:`SLICES_PER_THREAD`), so the threads that take them may change at any
    evaluation without changing a bit. Beside a busy core, a second thread waits on that
    core's run queue, and every loop waits at its end for the slice that thread holds:
    measured here (3-D Sedov 24^3 on two threads, another process keeping one core busy),
    this process's threads spent 0.76 s a second waiting for a CPU, against 0.001 s on an
    idle machine and with one thread beside the busy core. So: every :data:`EVERY` seconds
    of wall, one worker fewer where the threads waited more than :data:`WAITING` seconds a
    second, and one more where the CPUs this process may use were idle more than
    :data:`IDLE` seconds a second. Where ``/proc`` cannot tell (not Linux), every thread
    works. ``SPHVERIFY_FOLLOW_LOAD=0`` turns it off."""

    EVERY = 0.2
    WAITING = 0.25
    IDLE = 0.6

    def __init__(self):
        self.on = os.environ.get("SPHVERIFY_FOLLOW_LOAD", "1") != "0"
        self.threads = self.workers = 1
        self.changes = 0  # how often the workers changed
        self.clock = time.perf_counter
        self._last = None

    def reset(self, threads: int) -> None:
        """Every thread works, from a first reading now."""
        self.threads = self.workers = threads
        self._last = self.read() if self.on and threads > 1 else None

    def read(self):
        """(wall, run-queue wait, idle CPU seconds) now, or None where ``/proc`` cannot tell."""
        waited = _run_queue_wait()
        idle = _cpu_idle(available_cpus())
        if waited is None or idle is None:
            return None
        return self.clock(), waited, idle

    def follow(self) -> int:
        """The workers for the next loops (at most one reading per :data:`EVERY` s)."""
        if not self.on or self.threads == 1:
            return self.threads
        if self._last is not None and self.clock() - self._last[0] < self.EVERY:
            return self.workers
        now = self.read()
        if now is None:  # /proc cannot tell: every thread works
            self.on = False
            self.workers = self.threads
            return self.threads
        if self._last is not None:
            wall = now[0] - self._last[0]
            waiting, idle = (now[1] - self._last[1]) / wall, (now[2] - self._last[2]) / wall
            if waiting > self.WAITING and self.workers > 1:
                self.workers -= 1
                self.changes += 1
            elif idle > self.IDLE and self.workers < self.threads:
                self.workers += 1
                self.changes += 1
        self._last = now
        return self.workers


WORKERS = Workers()


def _slabs(kind: str, slices: int, rows: int, width: int | None = None) -> np.ndarray:
    """Each slice's own rows of a threaded sum, ``(slices, rows, width)`` (or ``(slices,
    rows)``), not zeroed (the thread taking a slice zeroes its rows), in memory kept from
    the last call (:class:`_Recycled`): rows fresh from the system cost a page fault per
    4 kB at every call (a 3-D Sedov run at 32^3 on two threads with 8 slices had 30% more
    page faults than with 2 slices until its rows were kept)."""
    shape = (slices, rows) if width is None else (slices, rows, width)
    size = math.prod(shape)
    return _RECYCLED.empty("slabs-" + kind, size, float)[:size].reshape(shape)


def _slices(pairs_count: int) -> int:
    """The slices of a loop over ``pairs_count`` pairs: :data:`SLICES_PER_THREAD` per
    thread, or 1 (the serial loop) for a short loop or one thread."""
    T = _THREADS["n"]
    return T * SLICES_PER_THREAD if T > 1 and pairs_count >= 8 * THREADED_MIN_PARTICLES else 1


# The kernels written out in the loops (:func:`_shape`), by their pieces exactly as
# reference.physics.kernels tabulates them: M4, M6, and Wendland's C2, C4, C6 in their 1-D and
# 2-/3-D forms. A kernel not here runs from its table (:func:`_w_dw`).
_SHAPES = {
    ((1.0, 3, (1.0,)), (0.5, 3, (-4.0,))): 1,
    ((1.0, 5, (1.0,)), (2.0 / 3.0, 5, (-6.0,)), (1.0 / 3.0, 5, (15.0,))): 2,
    ((1.0, 3, (1.0, 3.0)),): 3,
    ((1.0, 4, (1.0, 4.0)),): 4,
    ((1.0, 5, (1.0, 5.0, 8.0)),): 5,
    ((1.0, 6, (1.0, 6.0, 35.0 / 3.0)),): 6,
    ((1.0, 7, (1.0, 7.0, 19.0, 21.0)),): 7,
    ((1.0, 8, (1.0, 8.0, 25.0, 32.0)),): 8,
}


def _kind(kernel) -> int:
    """The loops' written-out shape of ``kernel`` (:data:`_SHAPES`), or 0: its table."""
    return _SHAPES.get(tuple((b, n, tuple(p)) for b, n, p in kernel.pieces), 0)


_TABLES: dict = {}  # id(kernel) -> (kernel, its table and written-out shape): each loop call reads them


def _kernel_args(kernel):
    """``(b, n, coef, shape)`` of :func:`kernel_table` and :func:`_kind` for ``kernel``, made
    once per kernel object (it is kept alive here, so its id is not reused)."""
    held = _TABLES.get(id(kernel))
    if held is None or held[0] is not kernel:
        held = _TABLES[id(kernel)] = (kernel, (*kernel_table(kernel), _kind(kernel)))
    return held[1]


def kernel_table(kernel):
    """A kernel's truncated-power pieces as arrays for the compiled loops:
    ``b`` (k,), ``n`` (k,), ``coef`` (k, d) low-to-high polynomial coefficients (zero-padded)."""
    pieces = kernel.pieces
    deg = max(len(p[2]) for p in pieces)
    b = np.array([p[0] for p in pieces], float)
    n = np.array([p[1] for p in pieces], np.int64)
    coef = np.zeros((len(pieces), deg))
    for k, p in enumerate(pieces):
        coef[k, : len(p[2])] = p[2]
    return b, n, coef


if _nb is not None:
    _jit = _nb.njit(cache=True, fastmath=False, nogil=True)
    _pjit = _nb.njit(cache=True, fastmath=False, nogil=True, parallel=True)  # the threaded drivers

    @_intrinsic
    def _take(typingctx, ticket):
        """The next slice: ``ticket[0]`` before adding 1 to it, atomically (so that the
        threads of a ``prange`` share out the slices as each comes free, where ``prange``
        alone gives each thread a fixed share, which waits for the slowest)."""
        def codegen(context, builder, signature, args):
            ty = signature.args[0]
            arr = context.make_array(ty)(context, builder, args[0])
            ptr = _cgutils.get_item_pointer(context, builder, ty, arr, [context.get_constant(_nb.types.intp, 0)])
            return builder.atomic_rmw("add", ptr, context.get_constant(_nb.types.int64, 1), "monotonic")
        return _nb.types.int64(ticket), codegen

    @_jit
    def _w_dw(q, b, n, coef):
        """``w(q)`` and ``dw/dq``: per piece ``s = (b - q)_+``, ``w += s^n P(q)``,
        ``dw += s^(n-1) (s P'(q) - n P(q))`` (as ``Kernel.w_and_dw``)."""
        w = 0.0
        dw = 0.0
        for k in range(b.shape[0]):
            s = b[k] - q
            if s <= 0.0:
                continue
            nk = n[k]
            sn1 = 1.0
            for _ in range(nk - 1):
                sn1 *= s
            d = coef.shape[1]
            P = 0.0  # P(q) and P'(q) by Horner, coefficients low to high
            for c in range(d - 1, -1, -1):
                P = P * q + coef[k, c]
            dP = 0.0
            for c in range(d - 1, 0, -1):
                dP = dP * q + c * coef[k, c]
            w += sn1 * s * P
            dw += sn1 * (s * dP - nk * P)
        return w, dw

    @_nb.njit(inline="always")
    def _m4(q):
        """M4 written out, ``(1-q)_+^3 - 4 (1/2-q)_+^3``: the default kernel's shape inlined
        into the loops runs ~4x faster than the table (:func:`_w_dw`). Without a branch
        (a pair's ``q`` falls either side of 1/2 unpredictably); exactly 0 from ``q = 1``
        on, and the same numbers as adding the inner piece only below 1/2 (``x - 0 = x``)."""
        s1 = max(1.0 - q, 0.0)
        s2 = max(0.5 - q, 0.0)
        w = s1 * s1 * s1 - 4.0 * s2 * s2 * s2
        dw = -3.0 * s1 * s1 + 12.0 * s2 * s2
        return w, dw

    @_nb.njit(inline="always")
    def _shape(q, kind):
        """``w(q)`` and ``dw/dq`` of the kernel ``kind`` (:data:`_SHAPES`, 1-8) written out:
        constants the compiler folds, where the table's loops over pieces, powers and
        coefficients have lengths it cannot see (the Wendland C6 sums ran ~4x slower)."""
        if kind == 1:
            return _m4(q)
        if kind == 2:  # M6: (1-q)^5 - 6 (2/3-q)^5 + 15 (1/3-q)^5, each piece from 0 at its end
            s1 = max(1.0 - q, 0.0)
            s2 = max(2.0 / 3.0 - q, 0.0)
            s3 = max(1.0 / 3.0 - q, 0.0)
            p1, p2, p3 = (s1 * s1) * (s1 * s1), (s2 * s2) * (s2 * s2), (s3 * s3) * (s3 * s3)
            return p1 * s1 - 6.0 * (p2 * s2) + 15.0 * (p3 * s3), -5.0 * p1 + 30.0 * p2 - 75.0 * p3
        s = max(1.0 - q, 0.0)  # Wendland: (1-q)^n P(q); dw = (1-q)^(n-1) ((1-q) P' - n P)
        s2 = s * s
        if kind == 3:  # C2, 1-D
            P, dP, nk, sn1 = 1.0 + 3.0 * q, 3.0, 3.0, s2
        elif kind == 4:  # C2, 2-/3-D
            P, dP, nk, sn1 = 1.0 + 4.0 * q, 4.0, 4.0, s2 * s
        elif kind == 5:  # C4, 1-D
            P, dP, nk, sn1 = 1.0 + q * (5.0 + 8.0 * q), 5.0 + 16.0 * q, 5.0, s2 * s2
        elif kind == 6:  # C4, 2-/3-D
            P, dP, nk, sn1 = 1.0 + q * (6.0 + (35.0 / 3.0) * q), 6.0 + (70.0 / 3.0) * q, 6.0, s2 * s2 * s
        elif kind == 7:  # C6, 1-D
            P, dP, nk, sn1 = 1.0 + q * (7.0 + q * (19.0 + 21.0 * q)), 7.0 + q * (38.0 + 63.0 * q), 7.0, s2 * s2 * s2
        else:  # C6, 2-/3-D
            P, dP, nk, sn1 = (1.0 + q * (8.0 + q * (25.0 + 32.0 * q)), 8.0 + q * (50.0 + 96.0 * q), 8.0,
                              s2 * s2 * s2 * s)
        return sn1 * s * P, sn1 * (s * dP - nk * P)

    # Each pair sum is a loop body over a range of the pair list (``_*_range``, writing
    # into the arrays it is given) and two drivers: the serial one runs the whole range
    # into one set of sums; the threaded one (``threads`` > 1: the number of slices, taken
    # by the threads as they come free, :func:`_take`) gives each of the equal slices of
    # the list its own set and adds them in a fixed order, so a run is the same bit for
    # bit at the same thread count and equal to the serial sums to round-off (the additions
    # are grouped differently). Each loop writes the kernel choice
    # out (M4, else the table): an inlined helper taking the table's arrays made numba count
    # references to them at every pair, and the loops ran up to 4x slower (2026-12-20).

    @_jit
    def _density_range(k0, k1, i_arr, j_arr, r_arr, sel, masked, part, nu, gather, shape, b, n, coef, acc):
        """``part[p]``: ``m``, ``1/h``, ``sigma/h^nu`` of particle ``p``, and ``acc[p]`` its
        ``rho`` and ``-d rho/d h``, side by side: a pair's other particle is anywhere in
        memory, and one cache line then holds all it reads (20% faster than five arrays)."""
        for kk in range(k0, k1):
            k = sel[kk] if masked else kk  # individual steps: only the pairs touching active particles
            i = i_arr[k]
            j = j_arr[k]
            r = r_arr[k]
            inv_hi = part[i, 1]
            inv_hj = part[j, 1]
            qi = r * inv_hi
            qj = r * inv_hj
            if qi >= 1.0 and qj >= 1.0:
                continue  # a skin pair: outside both supports
            wi, dwi = _shape(qi, shape) if shape else (_w_dw(qi, b, n, coef) if qi < 1.0 else (0.0, 0.0))
            wj, dwj = _shape(qj, shape) if shape else (_w_dw(qj, b, n, coef) if qj < 1.0 else (0.0, 0.0))
            mi, mj, norm_i, norm_j = part[i, 0], part[j, 0], part[i, 2], part[j, 2]
            if gather:
                acc[i, 0] += mj * norm_i * wi
                acc[j, 0] += mi * norm_j * wj
                acc[i, 1] += mj * norm_i * inv_hi * (nu * wi + qi * dwi)
                acc[j, 1] += mi * norm_j * inv_hj * (nu * wj + qj * dwj)
            else:
                acc[i, 0] += mj * norm_j * wj
                acc[j, 0] += mi * norm_i * wi

    @_jit
    def _density_part(m, h, sigma, nu):
        """The particles' ``m``, ``1/h`` and ``sigma/h^nu`` as rows (:func:`_density_range`).
        Written as a loop, as the other per-particle helpers: numba's array expressions
        took 4 s of a first compilation here, the loop a tenth of it, with the same bits."""
        part = np.empty((m.shape[0], 4))
        for p in range(m.shape[0]):
            inv = 1.0 / h[p]
            part[p, 0] = m[p]
            part[p, 1] = inv
            part[p, 2] = sigma * inv**nu
            part[p, 3] = 0.0
        return part

    @_jit
    def _density(i_arr, j_arr, r_arr, sel, n_sel, m, h, sigma, nu, gather, shape, b, n, coef):
        masked = n_sel >= 0
        acc = np.zeros((m.shape[0], 2))
        K = n_sel if masked else i_arr.shape[0]
        _density_range(np.int64(0), K, i_arr, j_arr, r_arr, sel, masked, _density_part(m, h, sigma, nu), nu, gather, shape, b, n,
                       coef, acc)
        return acc[:, 0].copy(), acc[:, 1].copy()

    @_pjit
    def _density_threads(i_arr, j_arr, r_arr, sel, n_sel, m, h, sigma, nu, gather, shape, b, n, coef, acc_t):
        """``acc_t``: a slice's rows each (:func:`_slabs`), zeroed by the thread taking it."""
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        threads = acc_t.shape[0]
        part = _density_part(m, h, sigma, nu)
        none = np.empty(0, np.int64)
        rows = _rows_of(i_arr, j_arr, sel, K, m.shape[0], none) if masked else none
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                _clear(acc_t[t], rows, masked)
                _density_range(K * t // threads, K * (t + 1) // threads, i_arr, j_arr, r_arr, sel, masked, part, nu,
                               gather, shape, b, n, coef, acc_t[t])
                t = _take(ticket)
        acc = _add_rows(acc_t, rows, masked)
        return acc[:, 0].copy(), acc[:, 1].copy()

    @_pjit
    def _add_rows(parts, rows, masked):
        """``parts[0] + parts[1] + ...`` in that order, per element (threaded over elements):
        of every row, or (``masked``) of the rows ``rows`` only (:func:`_rows_of`), the others
        zero."""
        out = np.zeros(parts.shape[1:]) if masked else np.empty(parts.shape[1:])
        _sum_rows(parts, rows, masked, out)
        return out

    @_pjit
    def _sum_rows(parts, rows, masked, out):
        """:func:`_add_rows` into ``out`` (of its rows, only those summed are written)."""
        T, R = parts.shape[0], parts.shape[1]
        width = parts.size // (T * R) if T * R > 0 else 1
        flat_in = parts.reshape((T, R, width))
        flat_out = out.reshape((R, width))
        if masked:
            for q in _nb.prange(rows.shape[0]):
                _add_row(flat_in, flat_out, rows[q])
        else:
            for p in _nb.prange(R):
                _add_row(flat_in, flat_out, p)

    @_nb.njit(inline="always")
    def _add_row(flat_in, flat_out, p):
        for e in range(flat_out.shape[1]):
            s = 0.0
            for t in range(flat_in.shape[0]):
                s += flat_in[t, p, e]
            flat_out[p, e] = s

    @_jit
    def _rows_of(i_arr, j_arr, sel, count, n_rows, extra):
        """The rows a threaded sum over the pairs ``sel[:count]`` writes (both ends of each),
        and the rows ``extra``, ascending. A selection (individual time steps) touches a few of the rows, and its
        slices then clear and add only these: clearing every slice's rows of all particles
        cost more than the sums (3-D Sedov at 48^3 on two threads: 13 ms a force call, as
        on one)."""
        mark = np.zeros(n_rows, np.bool_)
        for kk in range(count):
            k = sel[kk]
            mark[i_arr[k]] = True
            mark[j_arr[k]] = True
        for q in range(extra.shape[0]):
            mark[extra[q]] = True
        return np.flatnonzero(mark)

    @_jit
    def _clear(slab, rows, masked):
        """A slice's rows set to zero: all of them, or (``masked``) the rows ``rows``."""
        if not masked:
            slab[:] = 0.0
            return
        for q in range(rows.shape[0]):
            slab[rows[q]] = 0.0

    @_jit
    def _forces_range(k0, k1, i_arr, j_arr, r_arr, sel, masked, x_ij, v_ext, parent, part, alpha_const, use_alpha,
                      use_bals, h, visc_form, beta, eps, viscous, alpha_u, u, P, shape, b, n, coef, acc):
        """``part[p]``: ``1/h``, ``dnorm``, ``f P/rho^2``, ``m``, ``c``, ``rho``, ``alpha`` and
        the Balsara factor of particle ``p`` side by side, and ``acc[i]`` its ``a`` (``dim``),
        ``du``, ``du`` of viscosity and ``v_sig`` (as :func:`_density_range`: one cache line
        for the other particle of a pair, wherever it is)."""
        dim = v_ext.shape[1]
        for kk in range(k0, k1):
            k = sel[kk] if masked else kk
            i = i_arr[k]
            j = j_arr[k]
            pi = parent[i]
            pj = parent[j]
            r = r_arr[k]
            qi = r * part[pi, 0]
            qj = r * part[pj, 0]
            if qi >= 1.0 and qj >= 1.0:
                continue  # a skin pair: no force, no signal speed, and its velocities and x_ij go unread
            inv_r = 1.0 / r if r > 0.0 else 1.0
            w = 0.0
            for d in range(dim):
                w += (v_ext[i, d] - v_ext[j, d]) * x_ij[d, k]
            w *= inv_r
            _, dwi = _shape(qi, shape) if shape else (_w_dw(qi, b, n, coef) if qi < 1.0 else (0.0, 0.0))
            _, dwj = _shape(qj, shape) if shape else (_w_dw(qj, b, n, coef) if qj < 1.0 else (0.0, 0.0))
            dWi = dwi * part[pi, 1]
            dWj = dwj * part[pj, 1]
            Ti = part[pi, 2] * dWi
            Tj = part[pj, 2] * dWj
            T = Ti + Tj
            mi, mj = part[pi, 3], part[pj, 3]
            ci, cj = part[pi, 4], part[pj, 4]
            if viscous:
                a_ij = 0.5 * (part[pi, 6] + part[pj, 6]) if use_alpha else alpha_const
                mu = w if w < 0.0 else 0.0
                rho_bar = 0.5 * (part[pi, 5] + part[pj, 5])
                vs = ci + cj - beta * mu
                if visc_form == 0:  # Monaghan (1997)
                    Pi_ij = -0.5 * a_ij * vs * mu / rho_bar
                else:  # Monaghan & Gingold (1983)
                    hbar = 0.25 * (h[pi] + h[pj])
                    mu_ab = hbar * mu * r / (r * r + eps * hbar * hbar)
                    Pi_ij = (-a_ij * 0.5 * (ci + cj) * mu_ab + beta * mu_ab * mu_ab) / rho_bar
                if use_bals:
                    Pi_ij *= 0.5 * (part[pi, 7] + part[pj, 7])
                V = 0.5 * Pi_ij * (dWi + dWj)
                T += V
                heat = 0.5 * V * w
                acc[i, dim + 1] += mj * heat
                acc[j, dim + 1] += mi * heat
            else:
                vs = ci + cj
            if alpha_u > 0.0:  # artificial conduction (Price 2008)
                rho_c = 0.5 * (part[pi, 5] + part[pj, 5])
                flow = alpha_u * np.sqrt(abs(P[pi] - P[pj]) / rho_c) * (u[pi] - u[pj]) / rho_c * 0.5 * (dWi + dWj)
                acc[i, dim + 1] += mj * flow
                acc[j, dim + 1] -= mi * flow
            si = mj * T * inv_r
            sj = mi * T * inv_r
            for d in range(dim):
                acc[i, d] -= si * x_ij[d, k]
                acc[j, d] += sj * x_ij[d, k]
            acc[i, dim] += mj * w * Ti
            acc[j, dim] += mi * w * Tj
            if qi < 1.0 or qj < 1.0:
                if vs > acc[i, dim + 2]:
                    acc[i, dim + 2] = vs
                if vs > acc[j, dim + 2]:
                    acc[j, dim + 2] = vs

    @_jit
    def _forces_part(need, some, h, f, P, rho, c, m, alpha, balsara, sigma, nu, grad_h, part):
        """The particles' rows of :func:`_forces_range` into ``part``: ``1/h``, ``sigma/h^(nu+1)``,
        ``f P/rho^2`` (``f`` = 1 without the grad-h term), ``m``, ``c``, ``rho``, ``alpha`` and
        Balsara's factor (0 where unused), of every particle or (``some``) of the particles
        ``need`` only (the others' rows are not read). The arithmetic of NumPy's
        ``sigma * (1/h)**(nu+1)`` and ``f * P / rho**2``, bit for bit: NumPy squares at the
        exponent 2, and takes libm's ``pow`` at 3 and 4, as numba's float power does."""
        use_alpha, use_bals = alpha.shape[0] > 0, balsara.shape[0] > 0
        for q in range(need.shape[0] if some else part.shape[0]):
            p = need[q] if some else q
            inv = 1.0 / h[p]
            part[p, 0] = inv
            part[p, 1] = sigma * (inv * inv if nu == 1 else inv ** float(nu + 1))
            part[p, 2] = (f[p] if grad_h else 1.0) * P[p] / rho[p] ** 2
            part[p, 3] = m[p]
            part[p, 4] = c[p]
            part[p, 5] = rho[p]
            part[p, 6] = alpha[p] if use_alpha else 0.0
            part[p, 7] = balsara[p] if use_bals else 0.0

    @_jit
    def _reached(i_arr, j_arr, sel, n_sel, parent, n_real, want, out_rows):
        """``(rows, need, some)``: for a selection of the list whose rows ``out_rows`` alone
        are wanted (``want``: an individual step's active particles), the extended rows its
        pairs reach and ``out_rows`` (a particle may have no pair: its sums are zero), and
        their real particles, each ascending, and ``some`` True; else every row (``some``
        False)."""
        none = np.empty(0, np.int64)
        if not want or n_sel < 0:
            return none, none, False
        n_ext = parent.shape[0]
        rows = _rows_of(i_arr, j_arr, sel, n_sel, n_ext, out_rows)
        if n_ext == n_real:
            return rows, rows, True
        real = np.zeros(n_real, np.bool_)
        for q in range(rows.shape[0]):
            real[parent[rows[q]]] = True
        return rows, np.flatnonzero(real), True

    @_jit
    def _forces_out(acc, dim, rows):
        """``a``, ``du``, ``du`` of viscosity and ``v_sig`` of the rows ``rows`` of
        :func:`_forces_range`'s sums, in that order."""
        count = rows.shape[0]
        a = np.empty((count, dim))
        du, du_visc, v_sig = np.empty(count), np.empty(count), np.empty(count)
        for q in range(count):
            p = rows[q]
            for d in range(dim):
                a[q, d] = acc[p, d]
            du[q] = acc[p, dim]
            du_visc[q] = acc[p, dim + 1]
            v_sig[q] = acc[p, dim + 2]
        return a, du, du_visc, v_sig

    @_jit
    def _forces(i_arr, j_arr, r_arr, sel, n_sel, x_ij, v_ext, parent, n_real, h, f, P, rho, c, m, alpha, balsara,
                sigma, nu, grad_h, alpha_const, visc_form, beta, eps, viscous, alpha_u, u, shape, b, n, coef, part, acc,
                out_rows, want):
        """The force sums into ``acc`` (kept memory), and :func:`_forces_out` of its rows
        ``out_rows``. ``want`` (a selection whose ``out_rows`` alone are wanted): only the
        rows its pairs reach are cleared, and only their particles' values read
        (:func:`_reached`), so that an individual step costs its pairs, not every particle."""
        dim = v_ext.shape[1]
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        ends, need, some = _reached(i_arr, j_arr, sel, n_sel, parent, n_real, want, out_rows)
        _forces_part(need, some, h, f, P, rho, c, m, alpha, balsara, sigma, nu, grad_h, part)
        _clear(acc, ends, some)
        _forces_range(np.int64(0), K, i_arr, j_arr, r_arr, sel, masked, x_ij, v_ext, parent, part, alpha_const,
                      alpha.shape[0] > 0, balsara.shape[0] > 0, h, visc_form, beta, eps, viscous, alpha_u, u, P, shape,
                      b, n, coef, acc)
        return _forces_out(acc, dim, out_rows)

    @_pjit
    def _forces_threads(i_arr, j_arr, r_arr, sel, n_sel, x_ij, v_ext, parent, n_real, h, f, P, rho, c, m, alpha,
                        balsara, sigma, nu, grad_h, alpha_const, visc_form, beta, eps, viscous, alpha_u, u, shape, b, n,
                        coef, part, acc, out_rows, want, acc_t):
        """:func:`_forces` in the slices of ``acc_t``, each clearing and the sums adding only
        the rows that :func:`_forces` clears."""
        n_ext, dim = v_ext.shape
        threads = acc_t.shape[0]
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        ends, need, some = _reached(i_arr, j_arr, sel, n_sel, parent, n_real, want, out_rows)
        _forces_part(need, some, h, f, P, rho, c, m, alpha, balsara, sigma, nu, grad_h, part)
        use_alpha, use_bals = alpha.shape[0] > 0, balsara.shape[0] > 0
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                _clear(acc_t[t], ends, some)
                _forces_range(K * t // threads, K * (t + 1) // threads, i_arr, j_arr, r_arr, sel, masked, x_ij, v_ext,
                              parent, part, alpha_const, use_alpha, use_bals, h, visc_form, beta, eps, viscous, alpha_u,
                              u, P, shape, b, n, coef, acc_t[t])
                t = _take(ticket)
        _sum_rows(acc_t, ends, some, acc)  # (the signal speeds' column: the largest, not the sum)
        if some:
            for q in _nb.prange(ends.shape[0]):
                _largest(acc_t, acc, ends[q], dim + 2)
        else:
            for p in _nb.prange(n_ext):
                _largest(acc_t, acc, p, dim + 2)
        return _forces_out(acc, dim, out_rows)

    @_nb.njit(inline="always")
    def _largest(acc_t, acc, p, col):
        s = 0.0
        for t in range(acc_t.shape[0]):
            s = max(s, acc_t[t, p, col])
        acc[p, col] = s

    @_jit
    def _gradients_range(k0, k1, i_arr, j_arr, r_arr, sel, masked, x_ij, v_ext, parent, m, h, sigma, nu, shape, b, n,
                         coef, grad):
        dim = v_ext.shape[1]
        for kk in range(k0, k1):
            k = sel[kk] if masked else kk
            i = i_arr[k]
            j = j_arr[k]
            pi = parent[i]
            pj = parent[j]
            r = r_arr[k]
            inv_r = 1.0 / r if r > 0.0 else 1.0
            qi = r / h[pi]
            qj = r / h[pj]
            if qi >= 1.0 and qj >= 1.0:
                continue
            _, dwi = _shape(qi, shape) if shape else (_w_dw(qi, b, n, coef) if qi < 1.0 else (0.0, 0.0))
            _, dwj = _shape(qj, shape) if shape else (_w_dw(qj, b, n, coef) if qj < 1.0 else (0.0, 0.0))
            wi = m[pj] * sigma / h[pi] ** (nu + 1) * dwi
            wj = m[pi] * sigma / h[pj] ** (nu + 1) * dwj
            for a_ in range(dim):
                va = v_ext[i, a_] - v_ext[j, a_]
                for b_ in range(dim):
                    o = va * x_ij[b_, k] * inv_r
                    grad[i, a_ * dim + b_] += o * wi
                    grad[j, a_ * dim + b_] += o * wj

    @_jit
    def _gradients(i_arr, j_arr, r_arr, sel, n_sel, x_ij, v_ext, parent, m, h, sigma, nu, shape, b, n, coef):
        n_ext, dim = v_ext.shape
        grad = np.zeros((n_ext, dim * dim))
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        _gradients_range(np.int64(0), K, i_arr, j_arr, r_arr, sel, masked, x_ij, v_ext, parent,
                         m, h, sigma, nu, shape, b, n, coef, grad)
        return grad

    @_pjit
    def _gradients_threads(i_arr, j_arr, r_arr, sel, n_sel, x_ij, v_ext, parent, m, h, sigma, nu, shape, b, n, coef,
                           grad_t):
        threads = grad_t.shape[0]
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        none = np.empty(0, np.int64)
        rows = _rows_of(i_arr, j_arr, sel, K, v_ext.shape[0], none) if masked else none
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                _clear(grad_t[t], rows, masked)
                _gradients_range(K * t // threads, K * (t + 1) // threads, i_arr, j_arr, r_arr, sel, masked, x_ij,
                                 v_ext, parent, m, h, sigma, nu, shape, b, n, coef, grad_t[t])
                t = _take(ticket)
        return _add_rows(grad_t, rows, masked)

    @_jit
    def _signed_range(k0, k1, i_arr, j_arr, r_arr, sel, masked, parent, sm, h, shape, b, n, coef, out):
        """``out[a] += sign_b m_b w(r/h_a)`` (``sm``: ``sign m`` per real particle): the pair
        parts of Cullen & Dehnen's R (:func:`reference.density.signed_density_ratio`)."""
        for kk in range(k0, k1):
            k = sel[kk] if masked else kk
            i = i_arr[k]
            j = j_arr[k]
            pi = parent[i]
            pj = parent[j]
            r = r_arr[k]
            qi = r / h[pi]
            qj = r / h[pj]
            if qi < 1.0:
                wi, _ = _shape(qi, shape) if shape else _w_dw(qi, b, n, coef)
                out[i] += sm[pj] * wi
            if qj < 1.0:
                wj, _ = _shape(qj, shape) if shape else _w_dw(qj, b, n, coef)
                out[j] += sm[pi] * wj

    @_jit
    def _signed(i_arr, j_arr, r_arr, sel, n_sel, parent, n_ext, sm, h, shape, b, n, coef):
        out = np.zeros(n_ext)
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        _signed_range(np.int64(0), K, i_arr, j_arr, r_arr, sel, masked, parent, sm, h, shape, b, n, coef, out)
        return out

    @_pjit
    def _signed_threads(i_arr, j_arr, r_arr, sel, n_sel, parent, n_ext, sm, h, shape, b, n, coef, out_t):
        threads = out_t.shape[0]
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        none = np.empty(0, np.int64)
        rows = _rows_of(i_arr, j_arr, sel, K, n_ext, none) if masked else none
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                _clear(out_t[t], rows, masked)
                _signed_range(K * t // threads, K * (t + 1) // threads, i_arr, j_arr, r_arr, sel, masked, parent, sm, h,
                              shape, b, n, coef, out_t[t])
                t = _take(ticket)
        return _add_rows(out_t, rows, masked)


if _nb is not None:
    @_jit
    def _cell_coords(x, lo, size, ncell):
        n = x.shape[0]
        cell = np.empty(n, np.int64)
        for p in range(n):
            c = 0
            for d in range(3):
                k = int((x[p, d] - lo[d]) / size[d])
                k = min(max(k, 0), ncell[d] - 1)
                c = c * ncell[d] + k
            cell[p] = c
        return cell

    @_jit
    def _cell_pairs(xs, rs, rcell, lo, periodic, size, ncell, start, order, out_a, out_b, out_x, out_r, first):
        """The pairs of every cell (:func:`_cell_pairs_range` over all of them)."""
        return _cell_pairs_range(np.int64(0), start.shape[0] - 1, xs, rs, rcell, lo, periodic, size, ncell, start, order, out_a,
                                 out_b, out_x, out_r, 0, out_a.shape[0], first)

    @_pjit
    def _cell_pairs_threads(xs, rs, rcell, lo, periodic, size, ncell, start, order, out_a, out_b, out_x, out_r, bounds,
                            offsets, caps, first):
        """:func:`_cell_pairs_range` for the cell ranges ``bounds[t]:bounds[t + 1]``, each
        into its own part ``offsets[t]``, ``caps[t]`` long, of the buffers (in parallel);
        the pairs found per range."""
        T = bounds.shape[0] - 1
        found = np.zeros(T, np.int64)
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(T):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < T:
                found[t] = _cell_pairs_range(bounds[t], bounds[t + 1], xs, rs, rcell, lo, periodic, size, ncell, start,
                                             order, out_a, out_b, out_x, out_r, offsets[t], caps[t], first)
                t = _take(ticket)
        return found

    @_pjit
    def _close_parts(offsets, found, out_a, out_b, out_x, out_r):
        """The parts (``found[t]`` pairs from ``offsets[t]``) moved down, in place, to follow
        each other. Part by part, in rounds of at most the gap between a part and its
        target, so that a round (copied in parallel) reads nothing another writes; a part
        whose gap is under an eighth of it is copied serially, front first."""
        dim = out_x.shape[0]
        dst = found[0]
        for t in range(1, offsets.shape[0]):
            src, count = offsets[t], found[t]
            gap = src - dst
            if gap > 0 and 8 * gap < count:
                for q in range(count):
                    out_a[dst + q] = out_a[src + q]
                    out_b[dst + q] = out_b[src + q]
                    out_r[dst + q] = out_r[src + q]
                    for d in range(dim):
                        out_x[d, dst + q] = out_x[d, src + q]
            elif gap > 0:
                for first in range(0, count, gap):
                    for q in _nb.prange(first, min(first + gap, count)):
                        out_a[dst + q] = out_a[src + q]
                        out_b[dst + q] = out_b[src + q]
                        out_r[dst + q] = out_r[src + q]
                        for d in range(dim):
                            out_x[d, dst + q] = out_x[d, src + q]
            dst += count

    @_jit
    def _search_window(A, RA, size, ncell, periodic, k, lo_c, hi_c, full):
        """Cell ``A``'s coordinates (into ``k``) and the cells its search visits, those
        within its largest radius ``RA``: ``lo_c[d]..hi_c[d]`` per dimension (past the box
        in a periodic one: images), or, ``full[d]``, every cell of a periodic dimension once
        where the reach spans the box (then the minimum image per pair)."""
        n1, n2 = ncell[1], ncell[2]
        k[0], k[1], k[2] = A // (n1 * n2), (A // n2) % n1, A % n2
        for d in range(3):
            reach = int(np.ceil(RA / size[d]))
            full[d] = periodic[d] > 0 and 2 * reach + 1 >= ncell[d]
            if full[d]:
                lo_c[d], hi_c[d] = 0, ncell[d] - 1
            else:
                lo_c[d], hi_c[d] = k[d] - reach, k[d] + reach
                if periodic[d] <= 0:
                    lo_c[d], hi_c[d] = max(lo_c[d], 0), min(hi_c[d], ncell[d] - 1)

    @_jit
    def _cell_pairs_range(A0, A1, xs, rs, rcell, lo, periodic, size, ncell, start, order, out_a, out_b, out_x, out_r,
                          offset, cap, first):
        """Pairs ``(a, b)`` of cell-sorted particles (``xs`` (3, N), padded with zeros below
        3-D) with ``r_ab < max(r_a, r_b)``, cell by cell for the cells ``A0 <= A < A1``:
        each cell ``A`` visits the cells within its largest radius ``rcell[A]`` (those whose
        box is nearer than the larger of the two cells' largest radii), and a pair of
        cells is searched once, by the cell of the larger largest radius (the lower index
        on a tie; a cell with itself, its pairs ``a < b``), with the periodic image shift of
        the visited cell (the minimum image per pair where the reach covers the whole
        periodic box). Written as the original indices ``order[a]``, ``order[b]``, lower
        first, with their separation ``x_i - x_j`` and distance, from ``offset`` on;
        returns the number found (written only while fewer than ``cap``), and each cell's
        first pair in ``first[A]`` (the list is grouped by searching cell)."""
        dim = out_x.shape[0]
        n1, n2 = ncell[1], ncell[2]
        k = np.empty(3, np.int64)
        lo_c = np.empty(3, np.int64)
        hi_c = np.empty(3, np.int64)
        most = 0  # the fullest cell: the candidates of one particle in one cell
        for c in range(start.shape[0] - 1):
            most = max(most, start[c + 1] - start[c])
        hits = np.empty(most, np.int64)
        full = np.zeros(3, np.bool_)
        L = periodic
        P = 0
        for A in range(A0, A1):
            first[A] = offset + P
            a_lo, a_hi = start[A], start[A + 1]
            if a_lo == a_hi:
                continue
            RA = rcell[A]
            _search_window(A, RA, size, ncell, L, k, lo_c, hi_c, full)
            any_full = full[0] or full[1] or full[2]
            f0, f1, f2 = full[0], full[1], full[2]
            L0, L1, L2 = L[0], L[1], L[2]
            for c0 in range(lo_c[0], hi_c[0] + 1):
                g0 = 0.0 if full[0] else max(abs(c0 - k[0]) - 1, 0) * size[0]
                s0 = 0.0 if full[0] or L[0] <= 0 else (c0 // ncell[0]) * L[0]
                for c1 in range(lo_c[1], hi_c[1] + 1):
                    g1 = 0.0 if full[1] else max(abs(c1 - k[1]) - 1, 0) * size[1]
                    s1 = 0.0 if full[1] or L[1] <= 0 else (c1 // ncell[1]) * L[1]
                    for c2 in range(lo_c[2], hi_c[2] + 1):
                        g2 = 0.0 if full[2] else max(abs(c2 - k[2]) - 1, 0) * size[2]
                        s2 = 0.0 if full[2] or L[2] <= 0 else (c2 // ncell[2]) * L[2]
                        B = ((c0 % ncell[0]) * n1 + c1 % n1) * n2 + c2 % n2
                        b_lo, b_hi = start[B], start[B + 1]
                        if b_lo == b_hi:
                            continue
                        RB = rcell[B]
                        if RB > RA or (RB == RA and B < A):
                            continue  # searched by B
                        if g0 * g0 + g1 * g1 + g2 * g2 >= RA * RA:
                            continue  # farther than either cell's largest radius (RA >= RB here)
                        # the visited cell's box (a hair wider: a particle's cell is
                        # rounded from its position), in the coordinates of its image
                        bl0 = lo[0] + (c0 % ncell[0]) * size[0] - 1e-9 * size[0]
                        bl1 = lo[1] + (c1 % n1) * size[1] - 1e-9 * size[1]
                        bl2 = lo[2] + (c2 % n2) * size[2] - 1e-9 * size[2]
                        bh0, bh1, bh2 = bl0 + 1.000000002 * size[0], bl1 + 1.000000002 * size[1], bl2 + 1.000000002 * size[2]
                        for a in range(a_lo, a_hi):
                            xa0, xa1, xa2 = xs[0, a] - s0, xs[1, a] - s1, xs[2, a] - s2
                            ra = rs[a]
                            if not any_full:
                                # the particle's distance to the visited cell's box: none
                                # of its particles is a neighbour if that exceeds both radii
                                e0 = max(bl0 - xa0, xa0 - bh0, 0.0)
                                e1 = max(bl1 - xa1, xa1 - bh1, 0.0)
                                e2 = max(bl2 - xa2, xa2 - bh2, 0.0)
                                far = max(ra, RB)
                                if e0 * e0 + e1 * e1 + e2 * e2 >= far * far:
                                    continue
                            # the candidates' distances without a branch (most are misses,
                            # unpredictably): each index is written and kept by advancing
                            # the count on a hit; then the hits' pairs
                            m = 0
                            b0 = a + 1 if B == A else b_lo
                            if any_full:
                                for b in range(b0, b_hi):
                                    d0 = _nearest(xa0 - xs[0, b], L0, f0)
                                    d1 = _nearest(xa1 - xs[1, b], L1, f1)
                                    d2 = _nearest(xa2 - xs[2, b], L2, f2)
                                    hits[m] = b
                                    m += d0 * d0 + d1 * d1 + d2 * d2 < max(ra, rs[b]) ** 2
                            else:  # (the common case: a loop the compiler vectorises)
                                for b in range(b0, b_hi):
                                    d0, d1, d2 = xa0 - xs[0, b], xa1 - xs[1, b], xa2 - xs[2, b]
                                    hits[m] = b
                                    m += d0 * d0 + d1 * d1 + d2 * d2 < max(ra, rs[b]) ** 2
                            for q in range(m):
                                if P < cap:
                                    b = hits[q]
                                    d0 = _nearest(xa0 - xs[0, b], L0, f0)
                                    d1 = _nearest(xa1 - xs[1, b], L1, f1)
                                    d2 = _nearest(xa2 - xs[2, b], L2, f2)
                                    oa, ob = order[a], order[b]
                                    w = offset + P
                                    out_a[w] = min(oa, ob)
                                    out_b[w] = max(oa, ob)
                                    sign = 1.0 if oa < ob else -1.0
                                    out_x[0, w] = sign * d0
                                    if dim > 1:
                                        out_x[1, w] = sign * d1
                                    if dim > 2:
                                        out_x[2, w] = sign * d2
                                    out_r[w] = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                                P += 1
        return P

    @_jit
    def _nearest(d, L, full):
        """``d`` or its image nearer zero where the reach spans the periodic box ``L``
        (``full``: then every cell is visited once, and the minimum image taken per pair)."""
        if full:
            if d > 0.5 * L:
                return d - L
            if d < -0.5 * L:
                return d + L
        return d

    @_jit
    def _cell_sort(x, radius, lo, size, ncell):
        """The particles sorted by cell (a counting sort, stable: by index within a cell):
        ``order`` (sorted -> original index), each cell's first sorted index ``start``
        (and the end, last), the sorted positions and radii, each cell's largest radius
        (0 for an empty one) and each particle's cell."""
        cell = _cell_coords(x, lo, size, ncell)
        n, n_cells = x.shape[0], ncell[0] * ncell[1] * ncell[2]
        start = np.zeros(n_cells + 1, np.int64)
        for p in range(n):
            start[cell[p] + 1] += 1
        for c in range(n_cells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        order = np.empty(n, np.int64)
        xs = np.empty((3, n))  # by coordinate: the candidates' loop reads each contiguously
        rs = np.empty(n)
        rcell = np.zeros(n_cells)
        for p in range(n):
            c = cell[p]
            a = fill[c]
            fill[c] += 1
            order[a] = p
            xs[0, a], xs[1, a], xs[2, a] = x[p, 0], x[p, 1], x[p, 2]
            rs[a] = radius[p]
            if radius[p] > rcell[c]:
                rcell[c] = radius[p]
        return order, start, xs, rs, rcell, cell

    @_jit
    def _separations(x, i_arr, j_arr, sel, n_sel, periodic, out_x, out_r):
        K = n_sel if n_sel >= 0 else i_arr.shape[0]
        masked = n_sel >= 0
        _separations_range(np.int64(0), K, x, i_arr, j_arr, sel, masked, periodic, out_x, out_r)

    @_pjit
    def _separations_threads(x, i_arr, j_arr, sel, n_sel, periodic, out_x, out_r, threads):
        K = n_sel if n_sel >= 0 else i_arr.shape[0]
        masked = n_sel >= 0
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # each pair's own entries: the same numbers as the serial loop
            t = _take(ticket)
            while t < threads:
                _separations_range(K * t // threads, K * (t + 1) // threads, x, i_arr, j_arr, sel, masked, periodic,
                                   out_x, out_r)
                t = _take(ticket)

    @_jit
    def _separations_range(k0, k1, x, i_arr, j_arr, sel, masked, periodic, out_x, out_r):
        dim = x.shape[1]
        for kk in range(k0, k1):
            k = sel[kk] if masked else kk  # the others are left as they were: nobody reads them
            i = i_arr[k]
            j = j_arr[k]
            r2 = 0.0
            for d in range(dim):
                dx = x[i, d] - x[j, d]
                L = periodic[d]
                if L > 0:
                    dx -= L * np.rint(dx / L)
                out_x[d, k] = dx
                r2 += dx * dx
            out_r[k] = np.sqrt(r2)


def _pair_buffers(size, itype, dim):
    """The search's output buffers for at least ``size`` pairs (recycled: :class:`_Recycled`):
    ``i``, ``j``, ``x_ij`` (dim, capacity) and ``r_ij``, and their common capacity."""
    buf = _RECYCLED.empty
    i, j, r_ij = buf("i", size, itype), buf("j", size, itype), buf("r", size, float)
    cap = min(i.shape[0], j.shape[0], r_ij.shape[0])
    return i, j, buf("x", dim * cap, float)[:dim * cap].reshape(dim, cap), r_ij, cap


def find_pairs(x, radius, periodic):
    """The pairs of :func:`reference.pairs.neighbours.find_pairs` (the same set, ``i < j``, grouped
    by cell instead of sorted by ``i``) from a cell list instead of a k-d tree."""
    from .pairs.neighbours import Pairs, _index_dtype

    x = np.ascontiguousarray(x, float)
    n, dim = x.shape
    radius = np.ascontiguousarray(radius, float)
    periodic = _lengths(periodic)
    if n == 0:
        empty = np.empty(0, _index_dtype(0))
        return Pairs(empty, empty, np.empty((dim, 0)), np.empty(0))
    # cells of about the median radius: each cell visits the cells within its own largest
    # radius, so a few large smoothing lengths (a blast's hot centre) do not make every
    # cell visit a large volume
    cell_r = max(CELL_FRACTION * float(np.median(radius)), 1e-300)
    lo = np.where(periodic > 0, 0.0, x.min(axis=0))
    extent = np.where(periodic > 0, periodic, x.max(axis=0) - lo)
    ncell = np.maximum(1, np.floor(extent / cell_r)).astype(np.int64)
    ncell = np.minimum(ncell, max(1, int(round(n ** (1.0 / dim))) * 4))  # no more cells than particles need
    size = np.where(extent > 0, extent / ncell, 1.0)
    pad = 3 - dim  # loops run in 3-D; lower dimensions get one cell of zero extent
    xw = np.zeros((n, 3))
    xw[:, :dim] = x
    for d in range(dim):
        if periodic[d] > 0:
            xw[:, d] = np.mod(xw[:, d], periodic[d])
    lo3, size3, per3 = (np.concatenate([v, fill]) for v, fill in
                        ((lo, np.zeros(pad)), (size, np.ones(pad)), (periodic, np.zeros(pad))))
    ncell3 = np.concatenate([ncell, np.ones(pad, np.int64)])
    order, start, xs, rs, rcell, cell = _cell_sort(xw, radius, lo3, size3, ncell3)
    first = np.empty(start.shape[0], np.int64)  # each searching cell's first pair
    # one pass into buffers sized from the last search's pairs per particle (a second
    # pass only when they do not fit)
    if dim in _PAIRS_PER_PARTICLE:
        per = _PAIRS_PER_PARTICLE[dim]
    else:  # half the mean number within each radius at the mean density (a uniform box)
        ball = math.pi ** (dim / 2) / math.gamma(dim / 2 + 1) * float(np.mean(radius**dim))
        per = 0.5 * n / float(np.prod(np.where(extent > 0, extent, 1.0))) * ball
    itype = _index_dtype(n)
    order = order.astype(itype)
    S = _slices(8 * n)  # (threaded from THREADED_MIN_PARTICLES particles, as the per-particle loops)
    if S == 1:
        cap = int(per * 1.25 * n) + 16
        while True:
            i, j, x_ij, r_ij, cap = _pair_buffers(cap, itype, dim)
            P = _cell_pairs(xs, rs, rcell, lo3, per3, size3, ncell3, start, order, i, j, x_ij, r_ij, first)
            if P <= cap:
                break
            cap = P
        _PAIRS_PER_PARTICLE[dim] = P / n
        first[-1] = P
        # views of the buffers (their unused tails, ~20%, stay allocated: cheaper than copies)
        return Pairs(i[:P], j[:P], x_ij[:, :P], r_ij[:P],
                     cells=CellIndex(cell, first, rcell, size3, ncell3, per3))
    # threaded: each slice is a range of cells holding an equal share of the particles,
    # searched into its own part of the buffers; the parts are then moved down to follow
    # each other, so the list is the serial search's, pair for pair and bit for bit
    # (in a periodic box the first slices find more pairs per particle than the last: a pair
    # is found from its lower cell, and the first cells' neighbours across the wrap come
    # last; so each slice's room follows what the last search found per particle there)
    bounds = np.searchsorted(start, (np.arange(S + 1) * n) // S).astype(np.int64)
    bounds[0], bounds[-1] = 0, start.shape[0] - 1
    held = np.diff(start[bounds])
    share = _SLICE_PAIRS.get((dim, S), np.full(S, per))
    want = (1.25 * share * held).astype(np.int64) + 16
    i, j, x_ij, r_ij, tot = _pair_buffers(int(want.sum()), itype, dim)
    while True:
        caps = want.copy()
        caps[-1] += tot - int(want.sum())  # the last part takes the buffers' room
        offsets = np.concatenate([[0], np.cumsum(caps)[:-1]]).astype(np.int64)
        found = _cell_pairs_threads(xs, rs, rcell, lo3, per3, size3, ncell3, start, order, i, j, x_ij, r_ij, bounds,
                                    offsets, caps, first)
        if np.all(found <= caps):
            break
        want = np.maximum(want, found)
        if want.sum() > tot:  # else again in the buffers in hand, parted otherwise
            i = j = x_ij = r_ij = None  # (theirs to recycle)
            i, j, x_ij, r_ij, tot = _pair_buffers(int(want.sum()), itype, dim)
    P = int(found.sum())
    _PAIRS_PER_PARTICLE[dim] = P / n
    _SLICE_PAIRS[(dim, S)] = found / np.maximum(held, 1)
    _close_parts(offsets, found, i, j, x_ij, r_ij)
    moved = offsets - np.concatenate([[0], np.cumsum(found)[:-1]])  # how far each part went down
    first[:-1] -= np.repeat(moved, np.diff(bounds))
    first[-1] = P
    return Pairs(i[:P], j[:P], x_ij[:, :P], r_ij[:P], cells=CellIndex(cell, first, rcell, size3, ncell3, per3))


_ALL = np.empty(0, np.int64)  # no selection: every pair (n_sel = -1)


def _sel(pairs):
    """The loops' (selection, count) arguments: all pairs, or those of ``pairs.sel``."""
    return (_ALL, -1) if pairs.sel is None else (pairs.sel, pairs.sel.shape[0])


def _whole(x_ij, output=False):
    """``x_ij`` as the loops take it, whatever view of the search's buffers it is: the
    whole ``(dim, capacity)`` buffer (a C array; its first columns are the pairs', the
    rest go unread), so that every call has one array type. Numba compiles a loop again
    for each layout and each writable flag it is given: a view of the first ``P`` of
    ``capacity`` columns is C-contiguous in 1-D and not in 2-D and 3-D, and those
    duplicates were 8 of the 37 s of a first compilation. An ``output`` (the loops write
    into it) is never copied."""
    if x_ij.flags.c_contiguous and x_ij.flags.writeable:
        return x_ij
    step = x_ij.strides[0] // x_ij.itemsize
    if x_ij.strides[1] == x_ij.itemsize and step >= x_ij.shape[1] and x_ij.strides[0] % x_ij.itemsize == 0 \
            and x_ij.flags.writeable:
        return np.lib.stride_tricks.as_strided(x_ij, shape=(x_ij.shape[0], step), strides=x_ij.strides)
    if output:  # a copy would take the loop's results away from the caller
        raise ValueError("the pair separations' output must be a writable array with rows of unit stride")
    return np.array(x_ij, dtype=float, order="C")


def _lengths(periodic):
    """The box lengths as the loops take them: a writable float array (a domain's are
    read-only, and numba compiles a loop again for a read-only array)."""
    return np.array(periodic, dtype=float)


def separations(x, i, j, periodic, out_x, out_r, sel=None):
    """Pair geometry in place; with ``sel`` (pair indices) only for those pairs."""
    args = (np.ascontiguousarray(x, float), i, j, *((_ALL, -1) if sel is None else (sel, sel.shape[0])),
            _lengths(periodic), _whole(out_x, output=True), out_r)
    S = _slices(i.shape[0] if sel is None else sel.shape[0])
    _separations(*args) if S == 1 else _separations_threads(*args, S)
    return out_x, out_r


if _nb is not None:
    @_jit
    def _touching(i_arr, j_arr, sel, n_sel, on):
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        out = np.empty(K, np.int64)
        return out[:_touching_range(np.int64(0), K, i_arr, j_arr, sel, masked, on, out)]

    @_pjit
    def _touching_threads(i_arr, j_arr, sel, n_sel, on, threads):
        """Each slice's hits into its own part of the output (one read of the list), then
        the parts moved together in order: the serial result."""
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        out = np.empty(K, np.int64)
        found = np.empty(threads, np.int64)
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                k0 = K * t // threads
                found[t] = _touching_range(k0, K * (t + 1) // threads, i_arr, j_arr, sel, masked, on, out[k0:])
                t = _take(ticket)
        return out[:_move_down(out, (np.arange(threads) * K) // threads, found)]

    @_jit
    def _move_down(out, starts, found):
        """Parts ``out[starts[t]:starts[t] + found[t]]`` (ascending starts, each at or past
        the end of the parts before it) moved down to follow each other, front first; the
        entries kept."""
        count = found[0]
        for t in range(1, starts.shape[0]):
            for q in range(found[t]):
                out[count + q] = out[starts[t] + q]
            count += found[t]
        return count

    @_jit
    def _touching_range(k0, k1, i_arr, j_arr, sel, masked, on, out):
        """The hits among pairs ``k0:k1`` into ``out`` (without a branch: each index is
        written, and kept by advancing the count on a hit); their number."""
        count = 0
        if masked:
            for s in range(k0, k1):
                k = sel[s]
                out[count] = k
                count += on[i_arr[k]] | on[j_arr[k]]
        else:
            for k in range(k0, k1):
                out[count] = k
                count += on[i_arr[k]] | on[j_arr[k]]
        return count


if _nb is not None:
    @_jit
    def _cells_to_scan(on, cell, first, rcell, size, ncell, periodic):
        """Per searching cell: whether its range of the list may hold a pair with an end
        where ``on``: an active particle is in the cell or in its search window (the
        window the search visited: :func:`_search_window`)."""
        n_cells = rcell.shape[0]
        mark = np.zeros(n_cells, np.bool_)
        for p in range(on.shape[0]):
            if on[p]:
                mark[cell[p]] = True
        n1, n2 = ncell[1], ncell[2]
        scan = np.zeros(n_cells, np.bool_)
        lo_c = np.empty(3, np.int64)
        hi_c = np.empty(3, np.int64)
        k = np.empty(3, np.int64)
        full = np.zeros(3, np.bool_)
        for A in range(n_cells):
            if first[A] == first[A + 1]:
                continue
            if mark[A]:
                scan[A] = True
                continue
            _search_window(A, rcell[A], size, ncell, periodic, k, lo_c, hi_c, full)
            hit = False
            for c0 in range(lo_c[0], hi_c[0] + 1):
                for c1 in range(lo_c[1], hi_c[1] + 1):
                    for c2 in range(lo_c[2], hi_c[2] + 1):
                        if mark[((c0 % ncell[0]) * n1 + c1 % n1) * n2 + c2 % n2]:
                            hit = True
                            break
                    if hit:
                        break
                if hit:
                    break
            scan[A] = hit
        return scan

    @_jit
    def _scanned_room(scan, first):
        """The scanned pairs before each cell (and in all, last)."""
        room = np.zeros(scan.shape[0] + 1, np.int64)
        for A in range(scan.shape[0]):
            room[A + 1] = room[A] + (first[A + 1] - first[A] if scan[A] else 0)
        return room

    @_jit
    def _touching_cells_range(A0, A1, i_arr, j_arr, on, scan, first, out, base):
        """The hits in the ranges of the scanned cells ``A0 <= A < A1`` into ``out`` from
        ``base`` on (without a branch, as :func:`_touching_range`); their number."""
        count = base
        for A in range(A0, A1):
            if scan[A]:
                for k in range(first[A], first[A + 1]):
                    out[count] = k
                    count += on[i_arr[k]] | on[j_arr[k]]
        return count - base

    @_jit
    def _touching_cells(i_arr, j_arr, on, scan, first):
        room = _scanned_room(scan, first)
        out = np.empty(room[-1], np.int64)
        return out[:_touching_cells_range(np.int64(0), scan.shape[0], i_arr, j_arr, on, scan, first, out, np.int64(0))]

    @_pjit
    def _touching_cells_threads(i_arr, j_arr, on, scan, first, threads):
        """Each slice of the scanned ranges into its own part of the output, the
        parts then moved down: the serial result."""
        n_cells = scan.shape[0]
        room = _scanned_room(scan, first)
        out = np.empty(room[n_cells], np.int64)
        bounds = np.searchsorted(room, (np.arange(threads + 1) * room[n_cells]) // threads)
        bounds[0], bounds[threads] = 0, n_cells
        found = np.zeros(threads, np.int64)
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                found[t] = _touching_cells_range(bounds[t], bounds[t + 1], i_arr, j_arr, on, scan, first, out,
                                                 room[bounds[t]])
                t = _take(ticket)
        return out[:_move_down(out, room[bounds[:threads]], found)]


if _nb is not None:
    @_jit
    def _clip(x, bound):
        """``np.clip(x, -bound, bound)``, NaN kept."""
        return x if x != x else min(max(x, -bound), bound)

    @_jit
    def _predict_range(p0, p1, now, t_a, unit, t0, t1, act, v_half, a, Q_half, dQ, rho, rho0, lnrho_rate, h0,
                       f, f0, lnf_rate, sign, predict_h, v, Q, rho_out, h_out, f_out):
        dim = v.shape[1]
        for p in range(p0, p1):
            since_mid = now - (t_a + 0.5 * (t0[p] + t1[p]) * unit)
            for k in range(dim):
                v[p, k] = v_half[p, k] + since_mid * a[p, k]
            Q[p] = Q_half[p] + since_mid * dQ[p]
            since = now - (t_a + t0[p] * unit)
            # a particle at rest among particles at rest (a blast's ambient gas) has rates of
            # exactly zero, and exp(0) = 1: its values are kept as they are, the same bits
            # without the exp (about 3 of every 4 particles of a 3-D Sedov run at 48^3)
            growth = sign * _clip(since * lnrho_rate[p], 0.5)
            rho_out[p] = rho[p] if act[p] else (rho0[p] * np.exp(growth) if growth != 0.0 else rho0[p])
            if predict_h:
                h_out[p] = h0[p] * np.exp(-growth / dim) if growth != 0.0 else h0[p]
            if act[p]:
                f_out[p] = f[p]
            else:
                lnf = _clip(since * lnf_rate[p], 0.5)
                f_out[p] = f0[p] * np.exp(lnf) if lnf != 0.0 else f0[p]

    @_jit
    def _predict(now, t_a, unit, t0, t1, act, v_half, a, Q_half, dQ, rho, rho0, lnrho_rate, h0, f, f0, lnf_rate,
                 sign, predict_h, v, Q, rho_out, h_out, f_out):
        _predict_range(np.int64(0), t0.shape[0], now, t_a, unit, t0, t1, act, v_half, a, Q_half, dQ, rho, rho0, lnrho_rate,
                       h0, f, f0, lnf_rate, sign, predict_h, v, Q, rho_out, h_out, f_out)

    @_pjit
    def _predict_threads(now, t_a, unit, t0, t1, act, v_half, a, Q_half, dQ, rho, rho0, lnrho_rate, h0, f, f0,
                         lnf_rate, sign, predict_h, v, Q, rho_out, h_out, f_out, threads):
        n = t0.shape[0]
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                _predict_range(n * t // threads, n * (t + 1) // threads, now, t_a, unit, t0, t1, act, v_half, a, Q_half,
                               dQ, rho, rho0, lnrho_rate, h0, f, f0, lnf_rate, sign, predict_h, v, Q, rho_out, h_out,
                               f_out)
                t = _take(ticket)


def predict(line, now, act, a, dQ, rho, h, f, sign, predict_h):
    """Individual steps: every particle's ``v``, ``Q`` (``A`` or ``u``), ``rho``, ``h`` and
    ``f`` predicted to the time ``now`` from its last kick, as the NumPy form in
    :meth:`reference.timebins.Timeline.predicted` computes them, in one compiled pass (the
    active particles keep ``rho`` and ``f``; ``h`` is ``h`` itself unless ``predict_h``).
    ``line``: the :class:`~reference.timebins.Timeline`. Returns ``(v, Q, rho, h, f)``, new
    arrays. Equal to the NumPy form to the last bit but for ``exp``, whose last bit the
    compiled loop's libm may round otherwise."""
    n = rho.shape[0]
    v, Q, rho_out, f_out = np.empty_like(line.v_half), np.empty(n), np.empty(n), np.empty(n)
    h_out = np.empty(n) if predict_h else h
    args = (float(now), line.t_a, line.unit, line.t0, line.t1, act, line.v_half, a, line.Q_half, dQ, rho,
            line.rho0, line.lnrho_rate, line.h0, f, line.f0, line.lnf_rate, float(sign), bool(predict_h),
            v, Q, rho_out, h_out, f_out)
    S = _slices(8 * n)
    if S == 1:
        _predict(*args)
    else:
        _predict_threads(*args, S)
    return v, Q, rho_out, h_out, f_out


if _nb is not None:
    @_jit
    def _distances_range(p0, p1, x, x_built, periodic, d):
        """``d[p] = |x_p - x_built_p|`` (minimum image) for ``p0 <= p < p1``; their largest."""
        dim = x.shape[1]
        most = 0.0
        for p in range(p0, p1):
            r2 = 0.0
            for k in range(dim):
                dx = x[p, k] - x_built[p, k]
                if periodic[k] > 0:
                    dx -= periodic[k] * np.rint(dx / periodic[k])
                r2 += dx * dx
            d[p] = np.sqrt(r2)
            most = max(most, d[p])
        return most

    @_jit
    def _safe_radius(x, x_built, periodic, reach):
        d = np.empty(x.shape[0])
        most = _distances_range(np.int64(0), x.shape[0], x, x_built, periodic, d)
        return reach - d - most

    @_pjit
    def _safe_radius_threads(x, x_built, periodic, reach, threads):
        """The serial numbers exactly: each slice's distances and largest, then the largest."""
        n = x.shape[0]
        d = np.empty(n)
        most = np.zeros(threads)
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                most[t] = _distances_range(n * t // threads, n * (t + 1) // threads, x, x_built, periodic, d)
                t = _take(ticket)
        safe = np.empty(n)
        m = most.max()
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                for p in range(n * t // threads, n * (t + 1) // threads):
                    safe[p] = reach[p] - d[p] - m
                t = _take(ticket)
        return safe


def safe_radius(x, x_built, periodic, reach):
    """:meth:`reference.density.NeighbourCache.safe_radius` without fences, in one pass:
    ``reach_i - |dx_i| - max |dx|`` with ``dx`` each particle's displacement (minimum image)."""
    args = (np.ascontiguousarray(x, float), x_built, _lengths(periodic), reach)
    S = _slices(8 * x.shape[0])
    return _safe_radius(*args) if S == 1 else _safe_radius_threads(*args, S)


def touching(pairs, on):
    """Indices of the pairs with an end where ``on`` (bool per extended particle) is set,
    ascending, by one scan of the list (of its selection, when ``pairs`` has one). A list
    from the cell search without a selection is scanned only in the ranges of the cells
    an active particle may have pairs in (:class:`CellIndex`: Sedov 3-D 48^3, 5.0 -> 1.6 s
    of scanning in a run), with the same result. Threaded,
    each slice is scanned into its own part of the output, and the parts are moved
    together (a count-then-write scan, reading the list twice, was measured slower than the
    serial scan: 4.1 against 3.2 ms for 1.3e6 pairs on 2 cores; so was gathering the active
    particles' own pairs from a per-particle index, Sedov 3-D 48^3)."""
    S = _slices(pairs.visited)
    cells = pairs.cells
    if pairs.sel is None and isinstance(cells, CellIndex):
        scan = _cells_to_scan(on, cells.cell, cells.first, cells.rcell, cells.size, cells.ncell, cells.periodic)
        if S == 1:
            return _touching_cells(pairs.i, pairs.j, on, scan, cells.first)
        return _touching_cells_threads(pairs.i, pairs.j, on, scan, cells.first, S)
    args = (pairs.i, pairs.j, *_sel(pairs), on)
    return _touching(*args) if S == 1 else _touching_threads(*args, S)


if _nb is not None:
    @_jit
    def _pair_min(i_arr, j_arr, r_arr, sel, n_sel, parent, values, src, out, out_all, h):
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        _pair_min_range(np.int64(0), K, i_arr, j_arr, r_arr, sel, masked, parent, values, src, out, out_all, h)

    @_pjit
    def _pair_min_threads(i_arr, j_arr, r_arr, sel, n_sel, parent, values, src, out, out_all, h, threads):
        """Each slice's minima apart, then the least of them (the serial result exactly)."""
        masked = n_sel >= 0
        K = n_sel if masked else i_arr.shape[0]
        both = out_all.shape[0] > 0
        parts = np.empty((threads, out.shape[0]), out.dtype)
        parts_all = np.empty((threads, out_all.shape[0]), out.dtype)
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                parts[t] = out  # (whole rows: a copy is cheaper than finding the few a selection reaches)
                parts_all[t] = out_all
                _pair_min_range(K * t // threads, K * (t + 1) // threads, i_arr, j_arr, r_arr, sel, masked, parent,
                                values, src, parts[t], parts_all[t], h)
                t = _take(ticket)
        for p in _nb.prange(out.shape[0]):
            for t in range(threads):
                out[p] = min(out[p], parts[t, p])
                if both:
                    out_all[p] = min(out_all[p], parts_all[t, p])

    @_jit
    def _pair_min_range(k0, k1, i_arr, j_arr, r_arr, sel, masked, parent, values, src, out, out_all, h):
        both = out_all.shape[0] > 0
        for kk in range(k0, k1):
            k = sel[kk] if masked else kk
            i = i_arr[k]
            j = j_arr[k]
            pi = parent[i]
            pj = parent[j]
            if r_arr[k] >= max(h[pi], h[pj]):
                continue  # a skin pair: not a neighbour
            if src[pj] and values[pj] < out[pi]:
                out[pi] = values[pj]
            if src[pi] and values[pi] < out[pj]:
                out[pj] = values[pi]
            if both:
                out_all[pi] = min(out_all[pi], values[pj])
                out_all[pj] = min(out_all[pj], values[pi])


def pair_min(pairs, parent, values, src, out, h, out_all=None):
    """``out[i] = min(out[i], values[j])`` over the pairs' neighbours ``j`` with ``src[j]``
    and ``r_ij < max(h_i, h_j)`` (real-particle arrays; ``parent`` maps extended
    indices), in place; in the same pass ``out_all[i] = min(out_all[i], values[j])`` over
    all of them, when ``out_all`` is given."""
    h = np.ascontiguousarray(h, float)
    out_all = np.empty(0, out.dtype) if out_all is None else out_all
    S = _slices(pairs.visited)
    if S == 1:
        _pair_min(pairs.i, pairs.j, pairs.r_ij, *_sel(pairs), parent, values, src, out, out_all, h)
    else:
        _pair_min_threads(pairs.i, pairs.j, pairs.r_ij, *_sel(pairs), parent, values, src, out, out_all, h, S)
    return out


def density_sums(kernel, pairs, m_ext, h_ext, gather=True):
    """Pair parts of ``rho`` and ``-d rho/d h`` (self terms added by the caller), as
    :func:`reference.density.density_sums`."""
    b, n, coef, shape = _kernel_args(kernel)
    args = (pairs.i, pairs.j, pairs.r_ij, *_sel(pairs), np.ascontiguousarray(m_ext, float),
            np.ascontiguousarray(h_ext, float), float(kernel.sigma), int(kernel.dim), bool(gather),
            shape, b, n, coef)
    S = _slices(pairs.visited)
    return _density(*args) if S == 1 else _density_threads(*args, _slabs("density", S, m_ext.shape[0], 2))


def force_sums(kernel, pairs, v_ext, parent, h, f, P, rho, c, m, alpha, alpha_const, balsara, viscosity,
               grad_h=True, conduction=0.0, u=None, rows=None):
    """Pair sums of :func:`reference.forces.compute_derivatives`, per extended particle, or of
    the real particles ``rows`` only (indices). ``h`` ... ``m``, ``alpha`` and ``balsara``:
    every real particle's. For a selection of the list (``pairs.sel``) with ``rows``, only
    the rows its pairs reach are read and cleared (individual time steps)."""
    b, n, coef, shape = _kernel_args(kernel)
    empty = np.empty(0)
    viscous = viscosity is not None
    form = 0 if (not viscous or viscosity.form == "monaghan97") else 1
    n_real = h.shape[0]
    n_ext, dim = v_ext.shape
    width = dim + 3
    part = _RECYCLED.empty("forces-part", 8 * n_real, float)[:8 * n_real].reshape(n_real, 8)
    acc = _RECYCLED.empty("forces-acc", width * n_ext, float)[:width * n_ext].reshape(n_ext, width)
    f64 = [np.ascontiguousarray(a, float) for a in (h, f, P, rho, c, m)]
    args = (pairs.i, pairs.j, pairs.r_ij, *_sel(pairs), _whole(pairs.x_ij), np.ascontiguousarray(v_ext, float), parent,
            n_real, *f64, empty if alpha is None else np.ascontiguousarray(alpha, float),
            empty if balsara is None else np.ascontiguousarray(balsara, float), float(kernel.sigma), int(kernel.dim),
            bool(grad_h), 0.0 if alpha_const is None else float(alpha_const), form,
            viscosity.beta if viscous else 0.0, viscosity.epsilon if viscous else 0.0, viscous, float(conduction),
            empty if not conduction else np.ascontiguousarray(u, float), shape, b, n, coef, part, acc,
            np.arange(n_ext, dtype=np.int64) if rows is None else np.ascontiguousarray(rows, np.int64),
            rows is not None)
    S = _slices(pairs.visited)
    if S == 1:
        return _forces(*args)
    return _forces_threads(*args, _slabs("forces", S, n_ext, width))


def gradient_sums(kernel, pairs, v_ext, parent, m, h):
    b, n, coef, shape = _kernel_args(kernel)
    args = (pairs.i, pairs.j, pairs.r_ij, *_sel(pairs), _whole(pairs.x_ij), np.ascontiguousarray(v_ext, float), parent,
            m, h, float(kernel.sigma), int(kernel.dim), shape, b, n, coef)
    S = _slices(pairs.visited)
    if S == 1:
        return _gradients(*args)
    return _gradients_threads(*args, _slabs("gradients", S, v_ext.shape[0], v_ext.shape[1] ** 2))


if _nb is not None:
    # The h iteration of :func:`reference.density.compute_density` as one compiled call:
    # each pass sums ``m_b w(r/h_a)`` and ``m_b (nu w + q dw)`` over the pairs for the
    # particles still iterating (a particle's sums read only its own h), then takes the
    # same safeguarded Newton step per particle, in the same arithmetic, as the NumPy loop.
    # The per-pass Python work (fancy indexing of the iterating particles, the narrowed
    # selections) was 5/6 of the density's time in a 1-D run of 3600 particles.
    _hjit = _nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")  # F/dF may be 0/0

    @_hjit
    def _h_pass_range(k0, k1, i_arr, j_arr, r_arr, cur, masked, parent, n_real, m, inv_h, going, nu, shape, b, n,
                      coef, acc):
        """One pass's pair parts, ``acc[a] += (m_b w, m_b (nu w + q dw))`` for the ends ``a``
        still iterating (``going``), over ``cur[k0:k1]`` (or pairs ``k0:k1``)."""
        for kk in range(k0, k1):
            k = cur[kk] if masked else kk
            i = i_arr[k]
            j = j_arr[k]
            r = r_arr[k]
            if i < n_real and going[i]:
                q = r * inv_h[i]
                if q < 1.0:
                    w, dw = _shape(q, shape) if shape else _w_dw(q, b, n, coef)
                    mb = m[parent[j]]
                    acc[i, 0] += mb * w
                    acc[i, 1] += mb * (nu * w + q * dw)
            if j < n_real and going[j]:
                q = r * inv_h[j]
                if q < 1.0:
                    w, dw = _shape(q, shape) if shape else _w_dw(q, b, n, coef)
                    ma = m[parent[i]]
                    acc[j, 0] += ma * w
                    acc[j, 1] += ma * (nu * w + q * dw)

    @_hjit
    def _h_narrow(i_arr, j_arr, cur, masked, count, parent, going):
        """The pairs of the current list with an end (its parent) still iterating, in order."""
        out = np.empty(count, np.int64)
        c = 0
        for kk in range(count):
            k = cur[kk] if masked else kk
            if going[parent[i_arr[k]]] or going[parent[j_arr[k]]]:
                out[c] = k
                c += 1
        return out[:c]

    @_hjit
    def _h_step(it, n_it, acc, m, h, target, lo, hi, safe, going, rho, drho, sigma, nu, w0, tol, round_off, past,
                regrow):
        """The sums of the iterating particles ``it[:n_it]`` to ``rho``, ``drho``, their
        brackets updated, and their Newton steps; returns the count still iterating
        (``it`` compacted in order), or -1 if a root lies past the search radius (``lo``
        above ``past`` times it: those particles' h set to ``regrow`` times it, nobody
        else's h moved; the caller searches again)."""
        out = False
        for a_ in range(n_it):
            a = it[a_]
            ha = h[a]
            norm = sigma / ha**nu
            mw0 = m[a] * w0
            rk = norm * (acc[a, 0] + mw0)
            drk = -(norm / ha) * (acc[a, 1] + nu * mw0)
            rho[a] = rk
            drho[a] = drk
            F = rk * ha**nu - target[a]
            if F < 0:
                lo[a] = max(lo[a], ha)
            if F > 0:
                hi[a] = min(hi[a], ha)
            if lo[a] >= safe[a] * past:
                out = True
        if out:
            for a_ in range(n_it):
                a = it[a_]
                if lo[a] >= safe[a] * past:
                    h[a] = regrow * safe[a]
            return -1
        c = 0
        for a_ in range(n_it):
            a = it[a_]
            ha = h[a]
            rk = rho[a]
            hk_nu = ha**nu
            F = rk * hk_nu - target[a]
            dF = drho[a] * hk_nu + nu * rk * ha ** (nu - 1)
            h_new = ha - F / dF
            lo_a, hi_a = lo[a], hi[a]
            if not (h_new >= lo_a and h_new <= hi_a and math.isfinite(h_new)):
                h_new = 0.5 * (lo_a + hi_a) if math.isfinite(hi_a) else 1.5 * ha
            h_new = min(h_new, safe[a])
            if abs(h_new - ha) <= tol * ha or abs(F) <= round_off * target[a]:
                going[a] = False  # converged: h kept as it is, so rho belongs to it exactly
            else:
                h[a] = h_new
                it[c] = a
                c += 1
        return c

    @_pjit
    def _h_pass_threads(count, i_arr, j_arr, r_arr, cur, masked, parent, n_real, m, inv_h, going, nu, shape, b, n,
                        coef, it, n_it, acc_t, acc):
        """One pass's pair parts in ``acc_t.shape[0]`` slices of the list, each into its own
        rows, added in a fixed order into ``acc`` for the particles ``it[:n_it]`` (as
        :func:`_density_threads`)."""
        threads = acc_t.shape[0]
        for a_ in range(n_it):
            for t in range(threads):
                acc_t[t, it[a_], 0] = 0.0
                acc_t[t, it[a_], 1] = 0.0
        ticket = np.zeros(1, np.int64)
        for _ in _nb.prange(threads):  # a thread's first turn takes slices till none is left
            t = _take(ticket)
            while t < threads:
                _h_pass_range(count * t // threads, count * (t + 1) // threads, i_arr, j_arr, r_arr, cur, masked,
                              parent, n_real, m, inv_h, going, nu, shape, b, n, coef, acc_t[t])
                t = _take(ticket)
        for a_ in range(n_it):
            a = it[a_]
            s0 = 0.0
            s1 = 0.0
            for t in range(threads):
                s0 += acc_t[t, a, 0]
                s1 += acc_t[t, a, 1]
            acc[a, 0] = s0
            acc[a, 1] = s1

    @_hjit
    def _h_iterate(i_arr, j_arr, r_arr, sel, n_sel, parent, n_real, m, h, target, lo, hi, safe, going, rho,
                   drho, sigma, nu, w0, tol, round_off, past, regrow, max_iter, narrow, shape, b, n, coef,
                   acc_t):
        """Up to ``max_iter`` passes, each summed serially (``acc_t`` None) or in the slices
        of ``acc_t`` (``(slices, n_real, 2)``, of which only the iterating particles' rows
        are written or read: :func:`_h_pass_threads`); returns (passes, pairs visited, still
        iterating or -1). A serial call types ``acc_t`` as None, which removes the threaded
        branch before compilation: a run on one thread never compiles the threaded pass
        (4 s of a first compilation)."""
        it = np.flatnonzero(going[:n_real])
        n_it = it.shape[0]
        width = n_it
        cur = sel
        masked = n_sel >= 0
        count = n_sel if masked else i_arr.shape[0]
        acc = np.zeros((n_real, 2))
        inv_h = np.empty(n_real)
        passes = 0
        visited = 0
        for _ in range(max_iter):
            passes += 1
            visited += count
            for a_ in range(n_it):
                inv_h[it[a_]] = 1.0 / h[it[a_]]
            if acc_t is not None:  # (writes acc's rows of the iterating particles)
                _h_pass_threads(count, i_arr, j_arr, r_arr, cur, masked, parent, n_real, m, inv_h, going, nu, shape,
                                b, n, coef, it, n_it, acc_t, acc)
            else:
                for a_ in range(n_it):
                    acc[it[a_], 0] = 0.0
                    acc[it[a_], 1] = 0.0
                _h_pass_range(np.int64(0), count, i_arr, j_arr, r_arr, cur, masked, parent, n_real, m, inv_h, going, nu,
                              shape, b, n, coef, acc)
            n_it = _h_step(it, n_it, acc, m, h, target, lo, hi, safe, going, rho, drho, sigma, nu, w0, tol,
                           round_off, past, regrow)
            if n_it <= 0:
                return passes, visited, n_it
            if narrow and 2 * n_it <= width:
                cur = _h_narrow(i_arr, j_arr, cur, masked, count, parent, going)
                masked, count, width = True, cur.shape[0], n_it
        return passes, visited, n_it


def h_iterate(kernel, pairs, parent, n_real, m, h, target, lo, hi, safe, going, rho, drho, tol, round_off, past,
              regrow, max_iter, narrow=True):
    """The h iteration of the particles with ``going`` set, in place on the real-particle
    arrays ``h``, ``lo``, ``hi``, ``going``, ``rho``, ``drho`` (:func:`reference.density.
    compute_density`'s loop, compiled). Returns (passes, pairs visited, state): state 0 when
    every one converged, -1 when a root lies past the search radius (search again), else
    the count left unconverged after ``max_iter`` passes. ``tol``, ``round_off``, ``past`` and
    ``regrow`` are the NumPy loop's convergence and regrowth constants. ``narrow``: once half the
    particles have converged, the passes sum only the pairs with an end still iterating (as
    NeighbourCache.narrow does; False only to show that it changes no number)."""
    b, n, coef, shape = _kernel_args(kernel)
    args = (pairs.i, pairs.j, pairs.r_ij, *_sel(pairs), parent, int(n_real), m, h, target, lo, hi, safe, going,
            rho, drho, float(kernel.sigma), int(kernel.dim), float(kernel.w0), float(tol), float(round_off),
            float(past), float(regrow), int(max_iter), bool(narrow), shape, b, n, coef)
    S = _slices(pairs.visited)
    acc_t = _slabs("h", S, int(n_real), 2) if S > 1 else None
    passes, visited, state = _h_iterate(*args, acc_t)
    return int(passes), int(visited), int(state)


def signed_sums(kernel, pairs, parent, n_ext, sign_m, h):
    """``sum_b sign_b m_b w(r_ab/h_a)`` per extended particle (the shape only: the caller
    multiplies by ``sigma/h_a^nu``), as :func:`reference.density.signed_density_ratio` sums."""
    b, n, coef, shape = _kernel_args(kernel)
    args = (pairs.i, pairs.j, pairs.r_ij, *_sel(pairs), parent, int(n_ext), np.ascontiguousarray(sign_m, float),
            np.ascontiguousarray(h, float), shape, b, n, coef)
    S = _slices(pairs.visited)
    return _signed(*args) if S == 1 else _signed_threads(*args, _slabs("signed", S, int(n_ext)))


# The loops in groups that processes started together compile at once, each a group
# (:func:`reference.runner.compile_loops`): the loops a group's warm-up calls from Python,
# whose compiled callees no other group's reach but those of "kernel", which every process
# warms first, one after the other. Numba does not guard a loop's cache against two
# processes writing it at once (numba issues 4807 and 10128), so no loop may be in two
# groups: tests/solver/test_fast.py checks that on the call graph of this module.
WARM_GROUPS = {
    "kernel": ("_w_dw", "_add_rows", "_sum_rows", "_rows_of", "_clear"),
    "search": ("_cell_sort", "_cell_pairs", "_cell_pairs_threads", "_close_parts", "_cells_to_scan",
               "_touching_cells", "_touching_cells_threads", "_touching", "_touching_threads"),
    "density": ("_density", "_density_threads", "_h_iterate", "_signed", "_signed_threads"),
    "forces": ("_forces", "_forces_threads", "_gradients", "_gradients_threads"),
    "steps": ("_separations", "_separations_threads", "_safe_radius", "_safe_radius_threads", "_pair_min",
              "_pair_min_threads", "_predict", "_predict_threads"),
}  # (in order of their cost: a process takes the next group free)


def warm_up(groups=tuple(WARM_GROUPS), threads: int = 1) -> float:
    """Compile (or load from numba's cache) the loops of ``groups`` (:data:`WARM_GROUPS`;
    every loop by default), the threaded drivers too when ``threads`` > 1; the seconds it
    took. The calls are small, with the argument types of a run's calls (a loop called
    with other types compiles again)."""
    if _nb is None:
        return 0.0
    from types import SimpleNamespace

    from .physics.kernels import get_kernel
    from .pairs.neighbours import find_pairs as tree_pairs
    from .physics.viscosity import Viscosity

    t0 = time.perf_counter()
    saved, saved_threads = THREADED_MIN_PARTICLES, _THREADS["n"]
    if threads > 1:  # so that these few particles take the threaded drivers
        globals()["THREADED_MIN_PARTICLES"] = 0
        set_threads(threads)
    try:
        k = get_kernel("cubic", 1)
        x = np.linspace(0.0, 1.0, 8)[:, None]
        ones = np.ones(8)
        on = np.ones(8, bool)
        parent = np.arange(8, dtype=np.int64)
        radius = np.full(8, 0.3)
        none = np.zeros(1)  # no periodic length
        if "kernel" in groups:
            b, n, coef, _ = _kernel_args(get_kernel("wendland2", 1))  # a kernel read from its table
            _w_dw(0.5, b, n, coef)
            rows, idx = np.arange(8, dtype=np.int64), np.arange(8, dtype=np.int32)
            _rows_of(idx, idx, rows, np.int64(8), np.int64(8), rows)  # the sums' rows, for every row
            for masked in (False, True):  # or a selection's
                _clear(np.zeros((2, 8, 2))[0], rows, masked)
                _clear(np.zeros((2, 8))[0], rows, masked)
                if threads > 1:
                    _add_rows(np.zeros((2, 8, 2)), rows, masked)
                    _add_rows(np.zeros((2, 8)), rows, masked)
        pairs = tree_pairs(x, radius, none)  # the k-d tree's list, as the NumPy search makes it
        if "search" in groups:
            cells = find_pairs(x, radius, none)  # the compiled search's, with its cell index
            touching(replace(cells, sel=touching(cells, on)), on)
        if "steps" in groups:
            sel = np.arange(len(pairs), dtype=np.int64)
            separations(x, pairs.i, pairs.j, none, pairs.x_ij, pairs.r_ij, sel=sel)
            safe_radius(x, x.copy(), none, radius)
            pair_min(pairs, parent, np.zeros(8, np.int64), on, np.zeros(8, np.int64), radius,
                     out_all=np.zeros(8, np.int64))
            ticks = np.zeros(8, np.int64)
            line = SimpleNamespace(t_a=0.0, unit=1.0, t0=ticks, t1=ticks + 1, v_half=np.zeros((8, 1)),
                                   Q_half=ones.copy(), rho0=ones.copy(), lnrho_rate=np.zeros(8), h0=ones.copy(),
                                   f0=ones.copy(), lnf_rate=np.zeros(8))
            predict(line, 0.5, on, np.zeros((8, 1)), np.zeros(8), ones, ones, ones, 1.0, True)
        if "density" in groups:
            density_sums(k, pairs, ones, ones * 0.3)
            h_iterate(k, pairs, parent, 8, ones / 8, ones * 0.3, ones * (k.eta / 8), np.zeros(8),
                      np.full(8, np.inf), ones * 0.3, np.ones(8, bool), np.zeros(8), np.zeros(8), 1e-10, 1e-15,
                      1.0 - 1e-12, 1.25, 100)
            signed_sums(k, pairs, parent, 8, ones, ones * 0.3)
        if "forces" in groups:
            for visc in (None, Viscosity()):
                force_sums(k, pairs, np.zeros((8, 1)), parent, ones, ones, ones, ones, ones, ones, None, 1.0, None,
                           visc)
            force_sums(k, pairs, np.zeros((8, 1)), parent, ones, ones, ones, ones, ones, ones, None, 1.0, None, None,
                       conduction=1.0, u=ones, rows=np.arange(4))
            gradient_sums(k, pairs, np.zeros((8, 1)), parent, ones, ones * 0.3)
    finally:
        globals()["THREADED_MIN_PARTICLES"] = saved
        if threads > 1:
            set_threads(saved_threads)
    return time.perf_counter() - t0

