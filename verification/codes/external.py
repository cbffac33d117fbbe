"""Run a compiled SPH code (SWIFT, Phantom, GADGET-4, ...) on a problem: write the
reference's initial conditions in the code's format, fill its parameter file and command
from the code's description, run it in a work directory with a timeout, and read its
snapshots back as the particle states the suite measures.

A code description is a small TOML file (read with :mod:`tomllib`; templates filled with
:class:`string.Template`)::

    name = "SWIFT SPHENIX"
    command = "$executable --hydro --threads=$threads params.yml"   # run in the work directory
    prepare = ""                      # optional, run first (Phantom's phantomsetup)
    ic_format = "swift"               # swift, gadget or plain (verification/codes/ic.py)
    ic_file = "ics.hdf5"
    snapshots = "output_*.hdf5"       # a glob in the work directory, in time order by name
    gamma = 1.6666667                 # optional: the adiabatic index the build fixes
    precision = "single"              # optional: the precision the code computes in (else
                                      # inferred from its snapshots' dtypes)
    cfl = 0.1                         # optional: the code's own CFL factor for the reference's
                                      # default 0.25; $cfl is then scaled from it
    boundaries = ["periodic"]         # optional: the domains its builds can run (GADGET-4 fixes
                                      # PERIODIC at build time); other problems are not run, the
                                      # report says why
    threads = 1
    timeout = 600                     # seconds per run in the quick tier
    timeout_full = 3600               # in the full tier (default: six times timeout)
    params_file = "params.yml"        # optional: written from params_template
    params_template = '''...$ic_file ... $t_end ... $delta_time ...'''

    [placeholders]                    # optional: the file's own $names, with their values
    eta = "1.2348"                    # (or per dimension: ngb = { 1 = "4", 2 = "18", 3 = "60" })
    [variants.eta15]                  # optional: a rerun of some problems with placeholders changed,
    problems = ["soundwave2d"]        # a row of its own ("eta15@NAME"), to demonstrate a cause, or
                                      # ["all"] (another build: executables may use $placeholders)
    placeholders = { eta = "1.5" }
    note = "resolution_eta 1.5"
    [causes]                          # optional: why a row of the code is not a pass, with its
    "soundwave2d/default" = "..."     # citation and the variant that shows it ("problem/label")

    [executable]                      # per dimension (SWIFT fixes it at build time);
    1 = "$SWIFT_DIR/swift-1d/swift"   # environment variables are expanded
    [env]                             # optional: added to the environment
    OMP_NUM_THREADS = "1"

A code that builds its own initial conditions (Phantom's ``phantomsetup`` from a
``.setup`` file) says ``setup = "own"`` and lists, per problem, the resolutions it runs
(``[resolutions]``, ``sod = [12, 16, 24]``, the code's own resolution parameter given as
``$n``): no initial conditions are written, and its snapshots are judged as ``sphverify
check`` judges a file, with the problem's parameters read from the file. ``[executable]``
may also be keyed by problem name (Phantom builds one executable per set-up), and a
``[problem.NAME]`` table overrides ``command``, ``prepare``, ``params_file``,
``params_template``, ``snapshots``, ``gamma``, ``threads`` or the timeouts for that
problem's runs (Phantom's Sedov set-up has its own files).

Placeholders: ``executable``, ``executable_dir`` (its folder), ``n`` (the run's resolution), ``ic_file``, ``t_end``, ``delta_time`` (between outputs),
``output_count``, ``gamma``, ``dim``, ``box`` (lengths, space-separated), ``box_x``,
``periodic`` (1 or 0), ``cfl`` (the code file's ``cfl`` times the run's CFL factor over the
reference's default, or the run's own factor where the file gives none), ``threads``, ``basename`` (``output``), ``workdir``,
``python`` (this interpreter). A run that crashes, times out, writes no snapshot, an
unreadable one or one at the wrong time raises :class:`ExternalRunError` with one line
naming the work directory and the code's last stderr line.
"""
from __future__ import annotations

import hashlib
import json
import os
import resource
import shlex
import string
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["CodeDescription", "ExternalRunError", "load_code", "run_code", "code_tag", "takes_cfl"]


class ExternalRunError(RuntimeError):
    """A run of an external code failed (the message names its work directory)."""


@dataclass(frozen=True)
class CodeDescription:
    path: str
    name: str
    executables: dict
    command: str
    ic_format: str = "swift"
    ic_file: str = "ics.hdf5"
    snapshots: str = "output_*.hdf5"
    prepare: str = ""
    params_file: str = ""
    params_template: str = ""
    gamma: float | None = None
    precision: str | None = None      # "single" or "double": what the code computes in (None: inferred)
    cfl: float | None = None          # the code's CFL factor for the reference's default one
    boundaries: tuple = ("periodic", "open", "walls")  # the domains its builds can run
    threads: int = 1
    timeout: float = 600.0
    timeout_full: float | None = None
    env: dict = field(default_factory=dict)
    setup: str = "ic"                 # "ic": ours, written in ic_format; "own": the code's set-up
    resolutions: dict = field(default_factory=dict)  # setup = "own": problem -> resolutions
    problem: dict = field(default_factory=dict)      # problem -> the keys its runs override
    placeholders: dict = field(default_factory=dict)  # the file's own $names -> values
    variants: dict = field(default_factory=dict)      # name -> {problems, placeholders, note}
    causes: dict = field(default_factory=dict)        # "problem/label" -> why that row is not a pass
    text: str = ""

    def for_variant(self, name) -> "CodeDescription":
        """The description as a variant's runs use it (its placeholders applied)."""
        from dataclasses import replace

        if not name:
            return self
        return replace(self, placeholders={**self.placeholders, **self.variants[name].get("placeholders", {})})

    def placeholders_for(self, dim) -> dict:
        """The file's own placeholders as a build of ``dim`` dimensions takes them (a table
        by dimension gives its entry); ExternalRunError where a table has none for ``dim``."""
        out = {}
        for k, v in self.placeholders.items():
            if isinstance(v, dict):
                if str(dim) not in v:
                    raise ExternalRunError(f"{self.name}: placeholder ${k} has no value for {dim}-D in {self.path}")
                v = v[str(dim)]
            out[k] = v
        return out

    def for_problem(self, name) -> "CodeDescription":
        """The description as it runs ``name`` (its ``[problem.NAME]`` table applied)."""
        from dataclasses import replace

        return replace(self, **self.problem.get(name, {})) if name in self.problem else self

    def missing(self, dims) -> list:
        """``(dim, executable)`` of the dimensions whose executable cannot be found."""
        import shutil

        out = []
        for d in dims:
            try:
                exe = self.executable(d)
            except ExternalRunError:
                out.append((d, None))
                continue
            if not (os.path.isfile(exe) if os.sep in exe else shutil.which(exe)):
                out.append((d, exe))
        return out

    def executable(self, dim, problem=None) -> str:
        exe = ((problem and self.executables.get(problem)) or self.executables.get(dim) or
               self.executables.get(str(dim)) or self.executables.get("all"))
        if not exe:
            raise ExternalRunError(f"{self.name}: no executable for {dim}-D in {self.path}")
        # the file's own placeholders first (a variant's build: gizmo-${mode}-1d), then the environment
        own = self.placeholders_for(dim)
        return os.path.expandvars(os.path.expanduser(string.Template(str(exe)).safe_substitute(own)))


_KEYS = {"name": str, "command": str, "ic_format": str, "ic_file": str, "snapshots": str, "prepare": str,
         "params_file": str, "params_template": str, "gamma": float, "precision": str, "cfl": float, "boundaries": list,
         "threads": int, "timeout": float,
         "timeout_full": float, "executable": (dict, str), "env": dict, "setup": str, "resolutions": dict,
         "problem": dict, "placeholders": dict, "variants": dict, "causes": dict}
# what a [problem.NAME] table may override
_PER_PROBLEM = ("command", "prepare", "params_file", "params_template", "snapshots", "gamma", "threads", "timeout",
                "timeout_full")


def _of_kind(key, value) -> bool:
    """Whether ``value`` has the type a code file's ``key`` takes (a float may be written as an integer)."""
    kind = _KEYS[key]
    return isinstance(value, (int, float) if kind is float else kind)


def load_code(path) -> CodeDescription:
    """Read and check a code description (ValueError, one line, on anything wrong)."""
    import tomllib

    from verification.codes.ic import FORMATS

    p = Path(path)
    try:
        text = p.read_text()
        doc = tomllib.loads(text)
    except FileNotFoundError:
        raise ValueError(f"--code {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"--code {path}: cannot be read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"--code {path}: not valid TOML ({exc})") from None
    unknown = sorted(set(doc) - set(_KEYS))
    if unknown:
        raise ValueError(f"--code {path}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(_KEYS))}")
    for key in ("name", "command", "executable"):
        if key not in doc:
            raise ValueError(f"--code {path}: missing '{key}'")
    for key in _KEYS:
        if key in doc and not _of_kind(key, doc[key]):
            raise ValueError(f"--code {path}: '{key}' has the wrong type ({type(doc[key]).__name__})")
    for name, table in (doc.get("problem") or {}).items():
        if not isinstance(table, dict):
            raise ValueError(f"--code {path}: [problem.{name}] must be a table")
        bad = sorted(set(table) - set(_PER_PROBLEM))
        if bad:
            raise ValueError(f"--code {path}: [problem.{name}] cannot set {', '.join(bad)}; it may set "
                             f"{', '.join(_PER_PROBLEM)}")
        for key, val in table.items():
            if not _of_kind(key, val):
                raise ValueError(f"--code {path}: [problem.{name}] '{key}' has the wrong type ({type(val).__name__})")
            if isinstance(val, str):
                try:
                    string.Template(val).substitute(_placeholders_probe(doc.get("placeholders")))
                except (KeyError, ValueError) as exc:
                    raise ValueError(f"--code {path}: [problem.{name}] '{key}' uses an unknown or malformed "
                                     f"placeholder ({exc})") from None
    exe = doc.pop("executable")
    exe = {"all": exe} if isinstance(exe, str) else {str(k): v for k, v in exe.items()}
    if doc.get("ic_format", "swift") not in FORMATS:
        raise ValueError(f"--code {path}: ic_format must be one of {', '.join(FORMATS)}")
    if "boundaries" in doc:
        kinds = doc["boundaries"]
        if not kinds or not all(k in ("periodic", "open", "walls") for k in kinds):
            raise ValueError(f"--code {path}: boundaries must list some of periodic, open, walls (the domains its "
                             "builds can run)")
        doc["boundaries"] = tuple(kinds)
    if doc.get("precision", "double") not in ("single", "double"):
        raise ValueError(f"--code {path}: precision must be 'single' or 'double' (what the code computes in)")
    if "cfl" in doc and isinstance(doc["cfl"], (int, float)) and not 0 < doc["cfl"] < 10:
        raise ValueError(f"--code {path}: 'cfl' must be the code's CFL factor, in (0, 10)")
    if doc.get("setup", "ic") not in ("ic", "own"):
        raise ValueError(f"--code {path}: setup must be 'ic' (ours, written for the code) or 'own' (the code's)")
    if doc.get("setup") == "own":
        from verification import problems

        res = doc.get("resolutions") or {}
        if not res:
            raise ValueError(f"--code {path}: setup = 'own' needs [resolutions]: the problems it runs and their "
                             "resolutions (e.g. sod = [12, 16, 24])")
        for name, ladder in res.items():
            if name not in problems.REGISTRY:
                raise ValueError(f"--code {path}: [resolutions] names an unknown problem {name!r}")
            if not (isinstance(ladder, list) and ladder and all(isinstance(v, int) and not isinstance(v, bool)
                                                                and 1 <= v <= 10**6 for v in ladder)):
                raise ValueError(f"--code {path}: [resolutions] {name} must be a list of positive integers")
    if doc.get("params_template") and not doc.get("params_file"):
        raise ValueError(f"--code {path}: params_template needs params_file (the name to write it to)")
    for where, table in [("", doc)] + [(f"[problem.{k}] ", t) for k, t in (doc.get("problem") or {}).items()
                                       if isinstance(t, dict)]:
        for key in ("threads", "timeout", "timeout_full"):
            if key in table and isinstance(table[key], (int, float)) and not table[key] > 0:
                raise ValueError(f"--code {path}: {where}'{key}' must be positive")
        if "gamma" in table and isinstance(table["gamma"], (int, float)) and not 1 < table["gamma"] < 1e6:
            raise ValueError(f"--code {path}: {where}'gamma' must be an adiabatic index above 1")
    _check_extras(path, doc)
    try:
        for tmpl in (doc["command"], doc.get("prepare", ""), doc.get("params_template", "")):
            string.Template(tmpl).substitute(_placeholders_probe(doc.get("placeholders")))
    except (KeyError, ValueError) as exc:
        raise ValueError(f"--code {path}: a template uses an unknown or malformed placeholder ({exc})") from None
    return CodeDescription(path=str(p.resolve()), executables=exe, text=text, **doc)


def _check_extras(path, doc):
    """The file's own placeholders, its variants and its causes, checked (ValueError, one line)."""
    from verification import problems

    own = doc.get("placeholders") or {}
    builtin = set(_placeholders_probe())
    for k, v in own.items():
        if k in builtin or not k.isidentifier():
            raise ValueError(f"--code {path}: [placeholders] {k!r} " + ("is a built-in placeholder" if k in builtin
                                                                       else "is not a name"))
        own[k] = _placeholder_value(path, k, v)
    doc["placeholders"] = own
    for name, var in (doc.get("variants") or {}).items():
        if not isinstance(var, dict) or not name.isidentifier() or name == "default":
            raise ValueError(f"--code {path}: [variants.{name}] must be a table named like a configuration")
        bad = sorted(set(var) - {"problems", "placeholders", "note"})
        if bad:
            raise ValueError(f"--code {path}: [variants.{name}] cannot set {', '.join(bad)}; it may set problems, "
                             "placeholders, note")
        names = var.get("problems")
        if not (isinstance(names, list) and names and (names == ["all"] or all(
                isinstance(n, str) and n in problems.REGISTRY for n in names))):
            raise ValueError(f"--code {path}: [variants.{name}] problems must list registered problems (or be "
                             "[\"all\"])")
        sets = var.get("placeholders") or {}
        unknown = sorted(set(sets) - set(own))
        if unknown or not isinstance(sets, dict):
            raise ValueError(f"--code {path}: [variants.{name}] sets placeholders the file does not declare: "
                             f"{', '.join(unknown)}")
        var["placeholders"] = {k: _placeholder_value(path, k, v) for k, v in sets.items()}
    for key, text in (doc.get("causes") or {}).items():
        prob = key.partition("/")[0]
        if prob not in problems.REGISTRY or not isinstance(text, str) or not text.strip():
            raise ValueError(f"--code {path}: [causes] {key!r} must name a registered problem (problem/label) and "
                             "say why in text")


def _placeholder_value(path, key, value):
    """A placeholder's value as text, or per dimension (a table keyed 1, 2, 3: the value a
    build of that dimension takes, such as its neighbour number)."""
    if isinstance(value, dict):
        bad = sorted(set(value) - {"1", "2", "3"})
        if bad or not value:
            raise ValueError(f"--code {path}: [placeholders] {key}: a table must be keyed by dimension (1, 2, 3)")
        return {d: _placeholder_value(path, key, v) for d, v in value.items()}
    if not isinstance(value, (str, int, float)) or isinstance(value, bool):
        raise ValueError(f"--code {path}: [placeholders] {key} must be a string, a number or a table by dimension")
    return str(value)


def _placeholders_probe(own=None):
    return {**{k: "x" for k in (own or {})}, **{k: "x" for k in ("executable", "executable_dir", "n", "ic_file", "t_end", "delta_time", "output_count", "gamma", "dim", "box",
                             "box_x", "periodic", "cfl", "threads", "basename", "workdir", "python")}}


def takes_cfl(code: CodeDescription) -> bool:
    """Whether the code's templates take the CFL factor (so a time-step ladder can be run)."""
    return "$cfl" in code.command + code.params_template + code.prepare


def code_tag(code: CodeDescription, dims=(1, 2, 3)) -> str:
    """What identifies a code's runs in the cache: its description (everything that
    changes a run: not its stated causes, which are what the report says of its rows) and
    the content of its executables (a rebuilt code is a new code)."""
    from dataclasses import asdict

    described = {k: v for k, v in asdict(code).items() if k not in ("text", "causes", "path")}
    h = hashlib.sha256(json.dumps(described, sort_keys=True, default=str).encode())
    builds = [code] + [code.for_variant(v) for v in code.variants]  # a variant may run builds of its own
    for d, build in ((d, b) for b in builds for d in dims):
        try:
            exe = build.executable(d)
        except ExternalRunError:
            continue
        target = Path(exe) if os.sep in exe else None
        if target is None:
            import shutil

            found = shutil.which(exe)
            target = Path(found) if found else None
        if target is not None and target.is_file():
            with open(target, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
    return f"code:{code.name}:{h.hexdigest()[:16]}"


def _last_line(path) -> str:
    try:
        lines = [ln.strip() for ln in Path(path).read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1][:300] if lines else ""


def run_code(code: CodeDescription, scene, workdir, *, outputs=1, cfl=0.25, tier="quick", ic=None, problem=None,
             resolution=None):
    """Run ``code`` on ``scene`` in ``workdir``: returns ``(snapshots, wall_s, cpu_s, meta)``,
    the snapshots read (in time order, particles in the scene's order, coordinates in the
    scene's frame) and the IC's parameters. A code with its own set-up is given the
    resolution ``n`` and the scene's end time and adiabatic index; its snapshots come back
    as the code wrote them (``meta`` then holds only what it was told)."""
    from reference.runner import DEFAULT_CFL
    from reference.scenes import end_time

    from verification.codes.ic import write_ic
    from verification.readers import read_snapshot

    code = code.for_problem(problem)
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    for old in work.glob(code.snapshots):
        old.unlink()
    t_end = end_time(scene)
    times = [t_end * k / outputs for k in range(outputs + 1)]
    own = code.setup == "own"
    if own:
        gamma = code.gamma if code.gamma is not None else float(scene.params()["gamma"])
        meta = {"gamma": gamma, "box": [0.0], "periodic": False, "t_end": t_end, "output_times": times}
    else:
        meta = write_ic(work / code.ic_file, scene, fmt=code.ic_format, output_times=times, t_end=t_end, ic=ic)
    exe = code.executable(scene.dim, problem)
    values = {"executable": exe, "executable_dir": os.path.dirname(exe) or ".",
              "n": str(int(round(resolution if resolution is not None else scene.n))),
              "ic_file": code.ic_file, "t_end": repr(t_end),
              "delta_time": repr(t_end / outputs), "output_count": str(outputs), "gamma": repr(meta["gamma"]),
              "dim": str(scene.dim), "box": " ".join(repr(b) for b in meta["box"]), "box_x": repr(meta["box"][0]),
              "periodic": "1" if meta["periodic"] else "0",
              "cfl": repr(cfl if code.cfl is None else code.cfl * cfl / DEFAULT_CFL), "threads": str(code.threads),
              "basename": "output", "workdir": str(work), "python": sys.executable}
    values = {**code.placeholders_for(scene.dim), **values}
    if code.params_file:
        (work / code.params_file).write_text(string.Template(code.params_template).substitute(values))
    env = {**os.environ, **{k: os.path.expandvars(str(v)) for k, v in code.env.items()}}
    timeout = (code.timeout_full or 6.0 * code.timeout) if tier == "full" else code.timeout
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    for step, tmpl in (("prepare", code.prepare), ("run", code.command)):
        if not tmpl:
            continue
        cmd = string.Template(tmpl).substitute(values)
        with open(work / f"{step}.stdout", "wb") as out, open(work / f"{step}.stderr", "wb") as err:
            try:
                proc = subprocess.run(shlex.split(cmd), cwd=work, env=env, stdout=out, stderr=err,
                                      stdin=subprocess.DEVNULL, timeout=timeout, start_new_session=True)
            except FileNotFoundError as exc:
                raise ExternalRunError(f"{code.name}: cannot start {exc.filename!r} (work directory {work})") from None
            except subprocess.TimeoutExpired:
                raise ExternalRunError(f"{code.name}: timed out after {timeout:g} s (work directory {work}); "
                                       f"last stderr line: {_last_line(work / f'{step}.stderr')!r}") from None
        if proc.returncode != 0:
            raise ExternalRunError(f"{code.name}: {step} exited with status {proc.returncode} (work directory "
                                   f"{work}); last stderr line: {_last_line(work / f'{step}.stderr')!r}")
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    files = sorted(work.glob(code.snapshots))
    if not files:
        raise ExternalRunError(f"{code.name}: wrote no snapshot matching {code.snapshots!r} (work directory {work}); "
                               f"last stderr line: {_last_line(work / 'run.stderr')!r}")
    snaps = []
    for f in files:
        try:
            snaps.append(read_snapshot(f) if own else _in_scene_frame(read_snapshot(f), meta))
        except ValueError as exc:
            raise ExternalRunError(f"{code.name}: {exc} (work directory {work})") from None
    snaps.sort(key=lambda s: s.time)
    last = snaps[-1].time
    if last is None or abs(last - t_end) > 1e-6 * t_end:
        raise ExternalRunError(f"{code.name}: the last snapshot is at t = {last}, not the end time {t_end:.6g} "
                               f"(work directory {work})")
    return snaps, wall, cpu, meta


def _in_scene_frame(snap, meta):
    """The snapshot's particles in the scene's order (by ParticleIDs, 1..N as written) and
    frame (the IC's shift undone)."""
    if snap.n != meta["particles"]:
        raise ValueError(f"{snap.path}: {snap.n} particles, the initial conditions had {meta['particles']}")
    if snap.ids is not None:
        order = np.argsort(np.asarray(snap.ids))
        for key in ("x", "v", "m", "rho", "u", "P", "h", "ids"):
            val = getattr(snap, key)
            if val is not None:
                setattr(snap, key, np.asarray(val)[order])
        # the other stored fields (entropies, sound speeds) follow the particles
        snap.extra = {k: (np.asarray(v)[order] if np.shape(v) == (snap.n,) else v) for k, v in snap.extra.items()}
    shift = np.asarray(meta["shift"], float)[: snap.dim]
    snap.x = snap.x - shift
    if snap.box_lower is not None:  # the box moves with the particles back to the scene's frame
        snap.box_lower = np.asarray(snap.box_lower, float) - shift
    return snap
