"""The one result type every method returns.

A :class:`Solution` holds the discretised trajectory in canonical units (node times in TU
from departure, node states [r AU, v AU/TU] in ECLIPJ2000) and the control history, piecewise
constant per segment [t_k, t_k+1] in the RTN frame, as throttle kappa, pitch and clock
(radians). It can verify itself (:mod:`esail.verify`), write itself as JSON and CSV in user
units (days, km, km/s, degrees), be read back, and draw itself through the plotting layer
(:mod:`esail.plotting`; this core module does not import :mod:`esail.plots`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import notebook
from ._version import __version__
from .epochs import et_to_iso
from .errors import InputError
from .files import atomic_write, atomic_write_bytes, default_file_mode  # noqa: F401 (re-exported)
from .jsonsafe import to_jsonable
from .plotting import plotter
from .units import AU_KM, JULIAN_YEAR_DAYS, TU_DAYS, TU_S, VU_KM_S

SCHEMA_VERSION = 2
"""The solution.json format written (docs/solution-schema.md). Version 2 (issue 13) adds the
top-level ``boundaries`` record and the problem's boundary keys."""
READABLE_SCHEMA_VERSIONS = (1, 2)
"""Versions :meth:`Solution.from_dict` reads. A version-1 file predates the boundary kinds: its
problem has none of their keys, which then take their defaults (a zero-excess departure and a
rendezvous, no distance limit), and that is what it solved."""
CSV_COLUMNS = ["t_days", "x_km", "y_km", "z_km", "vx_km_s", "vy_km_s", "vz_km_s",
               "kappa", "pitch_deg", "clock_deg", "r_au"]


@dataclass
class Solution:
    problem: object
    method: dict
    converged: bool
    solver_status: str
    iterations: int
    t_nodes: np.ndarray
    x_nodes: np.ndarray
    kappa: np.ndarray
    pitch: np.ndarray
    clock: np.ndarray
    build_time_s: float = 0.0
    solve_time_s: float = 0.0
    kappa_raw: np.ndarray | None = None
    d_raw: np.ndarray | None = None
    verification: dict | None = None
    info: dict = field(default_factory=dict)
    nlp_point: dict | None = None
    """The solver's own final point, for an exact warm restart of the same NLP: the direct
    method's {"segments", "degree", "free_departure", "lifted_controls", "departure_et", "x",
    "lam_x", "lam_g"} (arrays of floats: variables and multipliers, canonical units). None for
    other methods."""

    # ---------------------------------------------------------------- notebook (esail.notebook)
    def __repr__(self) -> str:
        return notebook.solution_repr(self)  # (the dataclass's own ran to tens of kB of arrays)

    def _repr_html_(self) -> str:
        return notebook.solution_html(self)

    def to_dataframe(self):
        """The nodes as a pandas DataFrame in user units: trajectory.csv's columns plus the
        epochs (``epoch_tdb``, ``epoch_utc``), the position in AU, the speed and the thrust
        acceleration (:mod:`esail.notebook` lists them). Needs the ``notebook`` extra."""
        return notebook.solution_frame(self)

    # ---------------------------------------------------------------- derived
    @property
    def tf(self) -> float:
        """Flight time in TU."""
        return float(self.t_nodes[-1])

    @property
    def tf_days(self) -> float:
        return self.tf * TU_DAYS

    @property
    def departure_et(self) -> float:
        return float(self.problem.et0)

    @property
    def arrival_et(self) -> float:
        return self.departure_et + self.tf * TU_S

    @property
    def warnings(self) -> list[str]:
        """Cautions about the answer's inputs: orbital elements used far from their epoch over
        the flight (:func:`esail.ephemeris.drift.epoch_warning`); empty when there are none."""
        from .ephemeris.drift import epoch_warning

        if not np.isfinite(self.tf):
            return []
        bodies = (getattr(self.problem, "dep_body", None), getattr(self.problem, "tgt_body", None))
        texts = (epoch_warning(b, self.departure_et, self.arrival_et) for b in bodies if b is not None)
        return [t for t in texts if t]

    @property
    def sweep_revolutions(self) -> float:
        """Heliocentric azimuth swept in the ecliptic plane, in revolutions (from the nodes).

        Unlike ``info["revs"]`` (the revolution count of the initial guess that led here),
        this is what the solution itself flies.
        """
        x = np.asarray(self.x_nodes)
        theta = np.unwrap(np.arctan2(x[:, 1], x[:, 0]))
        return float((theta[-1] - theta[0]) / (2.0 * np.pi))

    @property
    def verified(self) -> bool:
        return bool(self.verification and self.verification.get("passed"))

    @property
    def rank(self) -> tuple:
        """Sort key, best first: converged and verified; verified only (a feasible trajectory
        the solver stopped on before proving it optimal); converged only; failed. Then the
        shorter flight."""
        grade = (0 if self.converged else 1) if self.verified else (2 if self.converged else 3)
        return grade, self.cost

    @property
    def cost(self) -> float:
        """The objective's value, smaller is better: the flight time (TU), or for a flyby that
        maximises its arrival speed, minus that speed (km/s; inf when not recorded)."""
        end = getattr(self.problem, "arrival_boundary", None)
        if end is not None and end.objective_kind == "max-vinf":
            speed = ((self.info.get("boundaries") or {}).get("arrival") or {}).get("vinf_speed_km_s")
            return -float(speed) if speed is not None else math.inf
        return self.tf

    def verify(self) -> dict:
        """Re-integrate the control history independently (DOP853) and store the figures."""
        from .verify import verify

        self.verification = verify(self, self.problem)
        return self.verification

    def verdict(self) -> str:
        if not self.converged:
            return f"NOT CONVERGED ({self.solver_status})"
        if self.verification is None:
            return "converged, not verified"
        v = self.verification
        if v["passed"]:
            return "VERIFIED: the re-integrated controls reach the target within tolerance"
        vel = v.get("velocity_miss_m_s")
        failed = [k[:-3].replace("_", " ") for k, ok in v.items() if k.endswith("_ok") and not ok
                  and k != "arrival_ok"]
        from .verify import POSITION_TOLERANCE_KM, VELOCITY_TOLERANCE_M_S

        if (v.get("arrival_ok") is False and v.get("position_miss_km", math.inf) <= POSITION_TOLERANCE_KM
                and (vel is None or vel <= VELOCITY_TOLERANCE_M_S)):
            failed.append("arrival v-infinity bound")  # (the misses are within tolerance)
        return (f"converged but FAILED verification (miss {v['position_miss_km']:.3g} km"
                + (f", {vel:.3g} m/s" if vel is not None else "")
                + f", control violation {v['max_control_violation']:.2g}"
                + (f"; {', '.join(failed)} not met" if failed else "") + ")")

    def boundary_record(self) -> dict:
        """The problem's boundary kinds and what the solve made of them, in user units: the
        ``boundaries`` of solution.json (schema 2; docs/solution-schema.md).

        ``{"departure": {"kind", "body", "posed", "solved"}, "arrival": {...}, "path": {...}}``:
        ``posed`` holds the bounds the problem set, ``solved`` the solved values
        (``info["boundaries"]``, without the canonical copies; the path's flown distances come
        from the verification's dense re-integration when there is one, else from the nodes).
        A solution read from a version-1 file gets the record of its (default) boundaries.
        """
        problem = self.problem
        values = (self.info or {}).get("boundaries") or {}
        return {"departure": _departure_record(problem.departure_boundary, values.get("departure")),
                "arrival": self._arrival_record(problem.arrival_boundary, values.get("arrival")),
                "path": self._path_record(problem.path_limits)}

    def _arrival_record(self, end, values: dict | None) -> dict:
        if not values and not end.variables:  # (a version-1 file: measured at the last node)
            values = end.values(np.zeros(0), np.asarray(self.x_nodes)[-1], self.arrival_et)
        solved = {k: v for k, v in (values or {}).items() if k != "shift_tu"}
        posed = {}
        if end.kind == "flyby":
            posed = {"vinf_min_km_s": end.vinf_min_km_s, "vinf_max_km_s": end.vinf_max_km_s,
                     "objective": end.objective_kind}
        elif end.kind == "orbit":
            lo, hi = end.shift_bounds
            posed = {"shift_bounds_days": [lo * TU_DAYS, hi * TU_DAYS]}
        return {"kind": end.kind, "body": end.source.name, "posed": posed, "solved": solved}

    def _path_record(self, limits) -> dict:
        v = self.verification or {}
        if "min_r_au" in v:
            solved = {"min_r_au": v["min_r_au"], "max_r_au": v["max_r_au"], "from": "verification"}
        else:
            r = np.linalg.norm(np.asarray(self.x_nodes)[:, :3], axis=1)
            solved = {"min_r_au": float(r.min()), "max_r_au": float(r.max()), "from": "nodes"}
        return {"kind": "distance-limits" if limits.active else "none", "posed": limits.to_dict(),
                "solved": solved}

    def trajectory(self) -> dict:
        """The node history in user units: the CSV's columns as arrays."""
        n = len(self.kappa)
        seg = np.minimum(np.arange(n + 1), n - 1)  # the last node repeats the last segment's control
        x = np.asarray(self.x_nodes)
        return {
            "t_days": np.asarray(self.t_nodes) * TU_DAYS,
            "x_km": x[:, 0] * AU_KM, "y_km": x[:, 1] * AU_KM, "z_km": x[:, 2] * AU_KM,
            "vx_km_s": x[:, 3] * VU_KM_S, "vy_km_s": x[:, 4] * VU_KM_S, "vz_km_s": x[:, 5] * VU_KM_S,
            "kappa": np.asarray(self.kappa)[seg],
            "pitch_deg": np.degrees(np.asarray(self.pitch))[seg],
            "clock_deg": np.degrees(np.asarray(self.clock))[seg],
            "r_au": np.linalg.norm(x[:, :3], axis=1),
        }

    def trajectory_csv(self) -> str:
        """:meth:`trajectory` as the text of trajectory.csv (``CSV_COLUMNS``)."""
        traj = self.trajectory()
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        for row in zip(*(traj[c] for c in CSV_COLUMNS)):
            writer.writerow([f"{v:.10g}" for v in row])
        return buf.getvalue()

    # ---------------------------------------------------------------- serialise
    def to_dict(self) -> dict:
        """The solution.json document (docs/solution-schema.md). A point-to-point problem has
        states but no epoch: its ``departure_tdb`` and ``arrival_tdb`` are None."""
        dated = getattr(self.problem, "kind", None) != "point_to_point"
        return to_jsonable({
            "schema_version": SCHEMA_VERSION,
            "esail_version": __version__,
            "problem": self.problem.to_dict(),
            "method": self.method,
            "converged": self.converged,
            "solver_status": self.solver_status,
            "iterations": self.iterations,
            "build_time_s": self.build_time_s,
            "solve_time_s": self.solve_time_s,
            "tf_days": self.tf_days,
            "tf_years": self.tf_days / JULIAN_YEAR_DAYS,
            "sweep_revolutions": self.sweep_revolutions,
            "departure_tdb": et_to_iso(self.departure_et) if dated else None,
            "arrival_tdb": et_to_iso(self.arrival_et) if dated else None,
            "frame": "ECLIPJ2000",
            "units": {"t": "days from departure", "position": "km", "velocity": "km/s",
                      "angles": "degrees", "controls": "piecewise constant per segment, RTN frame"},
            "boundaries": self.boundary_record(),
            "verification": self.verification,
            "info": self.info,
            "trajectory": self.trajectory(),
            "raw": {
                "t_tu": self.t_nodes, "x_canonical": self.x_nodes,
                "kappa": self.kappa, "pitch_rad": self.pitch, "clock_rad": self.clock,
                "kappa_raw": self.kappa_raw, "d_raw": self.d_raw,
                "nlp_point": _pack_point(self.nlp_point),
            },
        })

    def to_json(self, path: str | Path | None = None) -> str:
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            atomic_write(Path(path), text)
        return text

    @classmethod
    def from_dict(cls, data: dict) -> "Solution":
        """Rebuild a solution from :meth:`to_dict` output (``schema_version`` 1 or 2).

        The version, the keys, the array shapes (``t_tu`` n + 1, ``x_canonical`` (n + 1, 6),
        ``kappa``, ``pitch_rad``, ``clock_rad`` n) and their finiteness are checked first;
        any mismatch is one ``InputError`` line naming the key.
        """
        from .problem import problem_from_dict

        _check_header(data)
        raw = data["raw"]
        t_nodes = _raw_array(raw, "t_tu", 1)
        n = len(t_nodes) - 1
        if n < 1:
            raise InputError(f"raw.t_tu has {len(t_nodes)} node time(s); a solution needs at least 2.")
        if not np.all(np.diff(t_nodes) > 0):
            raise InputError("raw.t_tu: the node times must increase strictly (TU from departure).")
        x_nodes = _raw_array(raw, "x_canonical", 2, (n + 1, 6))
        controls = {key: _raw_array(raw, key, 1, (n,)) for key in ("kappa", "pitch_rad", "clock_rad")}
        kappa_raw = _raw_array(raw, "kappa_raw", 1, (n,), optional=True)
        d_raw = _raw_array(raw, "d_raw", 2, (n, 3), optional=True)
        try:
            nlp_point = _unpack_point(raw.get("nlp_point"))
        except (TypeError, ValueError, KeyError, AttributeError) as exc:
            raise InputError(f"raw.nlp_point is not a packed NLP point ({exc}); delete the key to drop it.") from None
        problem = data["problem"]
        if isinstance(problem, dict) and problem.get("kind") == "rendezvous" and "propagation" not in problem:
            # Written before asteroids were propagated N-body: they were solved two-body.
            problem = {**problem, "propagation": "two-body"}
        sol = cls(
            problem=problem_from_dict(problem),
            method=data["method"],
            converged=data["converged"],
            solver_status=data["solver_status"],
            iterations=data["iterations"],
            t_nodes=t_nodes,
            x_nodes=x_nodes,
            kappa=controls["kappa"],
            pitch=controls["pitch_rad"],
            clock=controls["clock_rad"],
            build_time_s=_optional_seconds(data, "build_time_s"),
            solve_time_s=_optional_seconds(data, "solve_time_s"),
            kappa_raw=kappa_raw,
            d_raw=d_raw,
            verification=data.get("verification"),
            info=data.get("info") or {},
            nlp_point=nlp_point,
        )
        _check_boundary_kinds(data.get("boundaries"), sol.problem)
        return sol

    @classmethod
    def from_json(cls, source: str | Path) -> "Solution":
        """Read a solution from a JSON string or a file path."""
        from .problem import parse_json_object, read_json_object

        text = str(source)
        if isinstance(source, str) and text.lstrip().startswith("{"):
            return cls.from_dict(parse_json_object(text, "solution JSON"))
        return cls.from_dict(read_json_object(source, f"solution {source}"))

    # ---------------------------------------------------------------- hand-off (esail.export)
    # The flown trajectory for other tools (docs/export.md): ``step`` is "1d", "6h", "0.5d",
    # "30min", "600s" or a timedelta; the control nodes are always samples; ``naif_id`` None is
    # esail.export.DEFAULT_NAIF_ID (-1000). Each writes its
    # file atomically after reading it back, and returns {"path", "rows", ...} with the
    # measured round-trip errors; an unverified solution exports with a warning.
    def dense(self, step="1d"):
        """The re-integrated trajectory every ``step`` and at every control node
        (:class:`esail.export.DenseTrajectory`: TDB epochs, km, km/s, ECLIPJ2000)."""
        from .export import dense_trajectory

        return dense_trajectory(self, step)

    def to_csv(self, path, step="1d", *, source: str | None = None) -> dict:
        """The dense trajectory as CSV with ``#`` metadata lines (ECLIPJ2000, TDB and UTC)."""
        return export_files([self], csv_path=path, step=step, source=source)["csv"]

    def to_oem(self, path, step="1d", *, naif_id: int | None = None, source: str | None = None) -> dict:
        """CCSDS OEM 2.0 (KVN): ICRF axes, centre SUN, TDB, one segment per control interval."""
        return export_files([self], oem_path=path, step=step, naif_id=naif_id, source=source)["oem"]

    def to_spk(self, path, step="1d", *, naif_id: int | None = None, source: str | None = None) -> dict:
        """SPICE SPK type 13: body ``naif_id``, centre the Sun (10), J2000, one segment per
        control interval, within 1 m of the re-integration between its samples."""
        return export_files([self], spk_path=path, step=step, naif_id=naif_id, source=source)["spk"]

    # ---------------------------------------------------------------- figures
    # Drawn by the plotting layer, esail.plots, reached through esail.plotting: it imports
    # this module, so this module does not import it.
    def plot(self, out_dir: str | Path | None = None, dpi: int = 150) -> dict:
        """The figures of :mod:`esail.plots.figures` (needs the ``plots`` extra).

        Without ``out_dir``: {name: matplotlib Figure}. With it: writes ``<name>.png`` there
        and returns {name: path}.
        """
        if out_dir is None:
            return plotter().solution_figures(self)
        return plotter().save_figures(self, out_dir, dpi=dpi)

    def report(self, path: str | Path = "report.html") -> str:
        """Write the self-contained interactive HTML report (:mod:`esail.plots.report`)."""
        return plotter().write_report(self, path)

    @property
    def grade(self) -> int:
        """The first part of :attr:`rank`: 0 converged and verified, 1 verified only, 2
        converged only, 3 failed. A saved result is only replaced by one of the same grade or
        a better (lower) one (:meth:`write`)."""
        return self.rank[0]

    def write(self, out_dir: str | Path, *, plots: bool = False, report: bool = False,
              dpi: int = 150) -> dict:
        """Write solution.json and trajectory.csv into out_dir. Returns {name: path}.

        ``plots``: also the PNG figures (``<name>.png``); ``report``: also ``report.html``
        (both need the ``plots`` extra).

        Nothing saved is lost: a result only replaces the solution.json already there when its
        :attr:`grade` is at least as good (verified > converged > failed, as :attr:`rank`
        orders them); a worse one goes to
        ``solution.failed.json`` alone, with no CSV or figures (they would belong to the
        better solution beside them). Every file is first rendered into a hidden staging
        directory inside ``out_dir``, then moved into place, solution.json last; the JSON's
        ``files`` manifest holds the sha256 of each file that belongs to it, and files of the
        old solution that the new one does not have are removed. See docs/solution-schema.md.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        target = out / "solution.json"
        previous = _read_previous(target)
        if previous is not None and self.grade > _grade_of(previous):
            failed = out / "solution.failed.json"
            atomic_write(failed, self._json_text(files={}))
            return {"solution": str(failed)}
        _remove_abandoned_staging(out)
        stage = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-", dir=str(out)))
        try:
            paths = self._render(stage, plots=plots, report=report, dpi=dpi)
            files = {Path(p).name: {"sha256": _sha256(Path(p))} for p in paths.values()}
            (stage / "solution.json").write_text(self._json_text(files=files))
            # Companions first, the JSON last: until the JSON moves, the old JSON's manifest
            # exposes any half-replaced companion; a reader never sees a new JSON whose files
            # are still the old solution's.
            for name in files:
                _publish(stage / name, out / name)
            _publish(stage / "solution.json", target)
            stale = set(_manifest_names(previous)) - set(files)
            for name in stale:
                (out / name).unlink(missing_ok=True)
        finally:
            import shutil

            shutil.rmtree(stage, ignore_errors=True)  # KeyboardInterrupt included
        return {"solution": str(target)} | {k: str(out / Path(p).name) for k, p in paths.items()}

    def _json_text(self, *, files: dict) -> str:
        return json.dumps(self.to_dict() | {"files": files}, indent=1)

    def _render(self, stage: Path, *, plots: bool, report: bool, dpi: int) -> dict:
        """trajectory.csv and the requested figures and report, written into ``stage``."""
        (stage / "trajectory.csv").write_text(self.trajectory_csv())
        paths = {"trajectory": str(stage / "trajectory.csv")}
        if plots or report:
            drawing = plotter()
            data = drawing.from_solution(self)  # one re-integration for every figure
            if plots:
                paths.update(drawing.save_figures(data, stage, dpi=dpi))
            if report:
                paths["report"] = drawing.write_report(data, stage / "report.html")
        return paths


def export_files(legs, *, csv_path=None, oem_path=None, spk_path=None, step="1d",
                 naif_id: int | None = None, source: str | None = None, warn: bool = True) -> dict:
    """Render the requested exports of ``legs`` (Solutions flown one after another: a
    transfer's one, a mission's legs) with :func:`esail.export.render_files`, which reads
    each back, and only then write each file atomically. Returns {"csv" | "oem" | "spk":
    {"path", ...}}. ``naif_id``: the spacecraft's id (None: ``DEFAULT_NAIF_ID``). ``warn``: a
    UserWarning when a leg is unverified (the files say so too)."""
    from .export import DEFAULT_NAIF_ID, render_files, unverified_note

    naif_id = DEFAULT_NAIF_ID if naif_id is None else naif_id
    note = unverified_note(legs)
    if note and warn:
        import warnings

        warnings.warn(note, UserWarning, stacklevel=3)
    rendered = render_files(legs, csv_path=csv_path, oem_path=oem_path, spk_path=spk_path,
                            step=step, naif_id=naif_id, source=source)
    for path, data, _ in rendered.values():
        atomic_write_bytes(Path(path), data)
    return {kind: {"path": str(path), **record} for kind, (path, _, record) in rendered.items()}


STAGING_PREFIX = ".esail-staging-"
"""Hidden directories inside an output directory where :meth:`Solution.write` renders files
before moving them into place; the writer's process id follows the prefix."""

LEGACY_FILES = ("trajectory.csv", "report.html", "trajectory_3d.png", "top_view.png",
                "controls.png", "states.png", "thrust.png", "force_bubble.png")
"""The files a solution.json written before the ``files`` manifest may have beside it (the
figure names of :data:`esail.plots.figures.SOLUTION_FIGURES`, not imported: matplotlib)."""


def is_manifest(files) -> bool:
    """Whether a solution.json's ``files`` value is a manifest, {name: {"sha256": hex}} (the
    ``files`` of a ``transfer --json`` capture is {kind: path} instead)."""
    return isinstance(files, dict) and all(isinstance(v, dict) and "sha256" in v for v in files.values())


def manifest_names(json_path: str | Path) -> list[str]:
    """The files that belong to the saved solution at ``json_path`` (none if it is not one)."""
    return _manifest_names(_read_previous(Path(json_path)))


def write_companions(json_path: str | Path, render) -> dict:
    """Add or replace files beside the saved solution ``json_path`` and keep its ``files``
    manifest true, by :meth:`Solution.write`'s rules: ``render(stage)`` writes the files into
    a hidden staging directory and returns {key: path}; they are moved into place, then the
    JSON is rewritten (atomically, the same document with the manifest updated). A JSON
    written before the manifest existed gets one, of the companions it then has. Returns
    {key: final path}."""
    import shutil

    json_path = Path(json_path)
    out = json_path.parent
    data = _read_previous(json_path)
    if data is None:
        raise InputError(f"{json_path}: not a saved solution (not a JSON object).")
    files = data.get("files")
    if not is_manifest(files):
        files = {n: {"sha256": _sha256(out / n)} for n in LEGACY_FILES if (out / n).is_file()}
    _remove_abandoned_staging(out)
    stage = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.getpid()}-", dir=str(out)))
    try:
        paths = render(stage)
        new = {Path(p).name: {"sha256": _sha256(Path(p))} for p in paths.values()}
        for name in new:  # companions first, the JSON last (as in Solution.write)
            _publish(stage / name, out / name)
        atomic_write(json_path, json.dumps(data | {"files": {**files, **new}}, indent=1))
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {k: str(out / Path(p).name) for k, p in paths.items()}


def probe_writable(directory) -> None:
    """Create and delete a file in ``directory`` (OSError if that fails): the only test of
    writability that holds for root too, whom permission bits do not stop."""
    fd, probe = tempfile.mkstemp(prefix=".esail-probe-", dir=str(directory))
    os.close(fd)
    os.unlink(probe)


def check_out_dir(out: str | Path | None, name: str = "--out") -> Path | None:
    """Check, before anything is solved, that ``out`` can receive a solution: it is a
    directory or can be created as one, files can be created in it (tried for real with a
    probe file, since permission bits do not bind root), and a solution.json already there is
    one (else it could not be graded against the new result). Raises :class:`InputError`."""
    from .errors import InputError

    if out is None:
        return None
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise InputError(f"{name} {out}: exists and is not a directory; give a directory path "
                         "(it is created if missing).")
    parent = p.resolve().parent
    if not p.exists() and not parent.is_dir():
        what = "is not a directory" if parent.exists() else "does not exist"
        raise InputError(f"{name} {out}: the parent directory {parent} {what}; create it first "
                         "or choose another path.")
    where = p if p.exists() else parent
    try:
        probe_writable(where)
    except OSError as exc:
        raise InputError(f"{name} {out}: cannot write files in {where} ({exc.strerror or exc}); "
                         "choose a writable directory.") from None
    sol = p / "solution.json"
    if sol.exists() or sol.is_symlink():
        if _read_previous(sol) is None:
            raise InputError(f"{name} {out}: {sol} is not an esail solution (not a JSON object); "
                             "move it away or choose another directory.")
    return p


def _read_previous(path: Path) -> dict | None:
    """The JSON object at ``path``, or None if there is none or it is not a JSON object."""
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _grade_of(data: dict) -> int:
    """:attr:`Solution.grade` of a saved solution.json."""
    verification = data.get("verification")
    verified = isinstance(verification, dict) and bool(verification.get("passed"))
    converged = bool(data.get("converged"))
    return (0 if converged else 1) if verified else (2 if converged else 3)


def _manifest_names(previous: dict | None) -> list[str]:
    """The files that belong to a saved solution.json: its manifest, or for one written before
    the manifest existed, every file esail may have written beside it."""
    if previous is None:
        return []
    files = previous.get("files")
    if not isinstance(files, dict):
        return list(LEGACY_FILES)
    # only plain names: a manifest must not make us delete outside the directory
    return [n for n in files if isinstance(n, str) and n == Path(n).name and n not in ("", ".", "..")]


def _publish(src: Path, dst: Path) -> None:
    os.chmod(src, default_file_mode())  # mkstemp's 0600 would hide results from the group
    os.replace(src, dst)


def _sha256(path: Path) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _remove_abandoned_staging(out: Path) -> None:
    """Remove staging directories left by writers that were killed (SIGKILL skips ``finally``).
    A directory whose writer process is still alive (another write into the same place) is kept."""
    import shutil

    for d in out.glob(STAGING_PREFIX + "*"):
        pid = d.name[len(STAGING_PREFIX):].split("-", 1)[0]
        if d.is_dir() and pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(d, ignore_errors=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # someone else's process
    return True


def _check_header(data) -> None:
    """The top level of a solution: an object of the known schema version, with its keys."""
    if not isinstance(data, dict):
        raise InputError(f"a solution is a JSON object, not {type(data).__name__}.")
    version = data.get("schema_version")
    if isinstance(version, bool) or version not in READABLE_SCHEMA_VERSIONS:
        found = "no schema_version" if version is None else f"schema_version={version!r}"
        raise InputError(
            f"{found}: this esail ({__version__}) reads solution schema_version "
            f"{' or '.join(map(str, READABLE_SCHEMA_VERSIONS))}; re-run the transfer with this "
            "version to rewrite it."
        )
    missing = [k for k in ("problem", "method", "converged", "solver_status", "iterations", "raw")
               if k not in data]
    if missing:
        raise InputError(f"not an esail solution: missing key(s) {', '.join(missing)}.")
    checks = {"problem": (dict, "an object"), "method": (dict, "an object"),
              "converged": (bool, "true or false"), "solver_status": (str, "a string"),
              "raw": (dict, "an object")}
    for key, (kind, wanted) in checks.items():
        if not isinstance(data[key], kind):
            raise InputError(f"{key}={_short(data[key])} must be {wanted}.")
    it = data["iterations"]
    if isinstance(it, bool) or not isinstance(it, int) or it < 0:
        raise InputError(f"iterations={_short(it)} must be a whole number >= 0.")
    for key in ("verification", "info", "boundaries"):
        if data.get(key) is not None and not isinstance(data[key], dict):
            raise InputError(f"{key}={_short(data[key])} must be an object or null.")


def _departure_record(end, values: dict | None) -> dict:
    """The departure part of :meth:`Solution.boundary_record`."""
    if not values and not end.variables:  # (a version-1 file: its excess is the posed one)
        values = end.values(np.zeros(0))
    posed = {}
    if end.kind == "vinf-bounded":
        posed = {"vinf_max_km_s": end.vinf_max_km_s, "c3_max_km2_s2": end.vinf_max_km_s**2}
    elif end.kind == "vinf-vector":
        posed = {"vinf_vector_km_s": list(end.vinf_km_s)}
    solved = {k: v for k, v in (values or {}).items() if k != "vinf_au_tu"}
    return {"kind": end.kind, "body": end.source.name, "posed": posed, "solved": solved}


def _check_boundary_kinds(record, problem) -> None:
    """A schema-2 file's ``boundaries`` only records what its ``problem`` posed: refuse one
    whose kinds disagree with it (a hand edit of the record, which would change nothing)."""
    if not record:
        return
    ends = {"departure": problem.departure_boundary.kind, "arrival": problem.arrival_boundary.kind,
            "path": "distance-limits" if problem.path_limits.active else "none"}
    for side, kind in ends.items():
        entry = record.get(side)
        found = entry.get("kind") if isinstance(entry, dict) else entry
        if found is not None and found != kind:
            raise InputError(
                f"boundaries.{side}.kind={_short(found)} disagrees with the problem ({kind}): the "
                "problem's keys pose the transfer and 'boundaries' only records it; edit the "
                "problem's keys (docs/problems.md) and delete 'boundaries'.")


def _raw_array(raw: dict, key: str, ndim: int, shape: tuple | None = None, *,
               optional: bool = False) -> np.ndarray | None:
    """``raw[key]`` as a finite float array of ``shape``; InputError naming the key otherwise."""
    value = raw.get(key)
    if value is None:
        if optional:
            return None
        raise InputError(f"raw.{key} is missing; not a complete esail solution.")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"raw.{key} is not an array of numbers.") from None
    if arr.ndim != ndim or (shape is not None and arr.shape != shape):
        want = shape if shape is not None else f"{ndim}-D"
        raise InputError(f"raw.{key} has shape {arr.shape}, expected {want} (n = number of segments).")
    if not np.all(np.isfinite(arr)):
        # JSON null (how NaN is written) arrives as NaN too.
        raise InputError(f"raw.{key} holds non-finite values (NaN, inf or null); the file is damaged.")
    return arr


def _optional_seconds(data: dict, key: str) -> float:
    value = data.get(key)
    if value is None:
        return 0.0
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{key}={_short(value)} must be a number of seconds.")
    return float(value)


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _pack_point(point: dict | None) -> dict | None:
    """An NLP point for JSON: its arrays as base64 of little-endian float64 (exact, compact)."""
    if point is None:
        return None
    import base64

    return {k: ({"float64_le_base64": base64.b64encode(np.asarray(v, dtype="<f8").tobytes()).decode("ascii")}
                if isinstance(v, np.ndarray) else v) for k, v in point.items()}


def _unpack_point(data: dict | None) -> dict | None:
    if data is None:
        return None
    import base64

    return {k: (np.frombuffer(base64.b64decode(v["float64_le_base64"]), dtype="<f8").copy()
                if isinstance(v, dict) else v) for k, v in data.items()}

