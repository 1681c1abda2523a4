"""User-given orbital elements: a mapping, or a small TOML or JSON file, -> ``KeplerEphemeris``.

Keys (heliocentric ecliptic J2000 elements, the convention of JPL's SBDB)::

    name = "2024 XY"          # display name
    a_au = 1.42               # semi-major axis, AU (> 0)
    e = 0.31                  # eccentricity, [0, 1)
    i_deg = 4.2               # inclination, degrees, [0, 180]
    raan_deg = 120.0          # longitude of the ascending node, degrees
    argp_deg = 33.0           # argument of periapsis, degrees
    M_deg = 250.0             # mean anomaly at the epoch, degrees
    epoch = "2026-06-09"      # ISO date/time (TDB unless suffixed UTC) or "JD2461200.5"

Optional: ``number`` (integer), ``designation``, ``source`` (provenance text) and
``source_url``. Every field is validated where it enters, with a message naming the field,
its value and the fix.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Mapping
from pathlib import Path

from ..epochs import parse_epoch
from ..errors import InputError
from .kepler import KeplerEphemeris, OrbitalElements

ELEMENT_KEYS = ("a_au", "e", "i_deg", "raan_deg", "argp_deg", "M_deg")
REQUIRED_KEYS = ("name",) + ELEMENT_KEYS + ("epoch",)
OPTIONAL_KEYS = ("number", "designation", "source", "source_url")


def _epoch(value, where: str) -> float:
    if isinstance(value, _dt.datetime):  # TOML date-times arrive parsed
        if value.tzinfo is not None:
            raise InputError(
                f"{where}epoch={value.isoformat()!r}: time-zone offsets are not supported; write "
                "the epoch as a string in TDB, or in UTC with a ' UTC' suffix."
            )
        return parse_epoch(value.isoformat(), name=f"{where}epoch")
    if isinstance(value, _dt.date):
        return parse_epoch(value.isoformat(), name=f"{where}epoch")
    if not isinstance(value, str):
        raise InputError(
            f"{where}epoch={value!r} must be a date string such as \"2026-06-09\" (TDB) or a "
            "Julian date written \"JD2461200.5\"."
        )
    return parse_epoch(value, name=f"{where}epoch")


def elements_from_mapping(data: Mapping, *, where: str = "") -> KeplerEphemeris:
    """A ``KeplerEphemeris`` from a mapping with the keys described in the module docstring.

    ``where`` prefixes error messages (e.g. the file name). Raises ``InputError`` naming the
    offending field, its value and the fix.
    """
    if not isinstance(data, Mapping):
        raise InputError(
            f"{where}orbital elements must be a table of keys ({', '.join(REQUIRED_KEYS)}), "
            f"not {type(data).__name__}."
        )
    missing = [key for key in REQUIRED_KEYS if key not in data]
    if missing:
        raise InputError(
            f"{where}orbital elements lack {', '.join(missing)}; required keys are "
            f"{', '.join(REQUIRED_KEYS)} (angles in degrees, a in AU)."
        )
    unknown = sorted(set(data) - set(REQUIRED_KEYS) - set(OPTIONAL_KEYS))
    if unknown:
        raise InputError(
            f"{where}unknown key(s) {', '.join(map(repr, unknown))} in the orbital elements; "
            f"allowed keys are {', '.join(REQUIRED_KEYS + OPTIONAL_KEYS)}."
        )
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}name={name!r} must be a non-empty string naming the body.")
    number = data.get("number")
    if number is not None and (
        isinstance(number, bool) or not isinstance(number, int) or number < 1
    ):
        raise InputError(
            f"{where}number={number!r} must be a positive integer (the asteroid number)."
        )
    for key in ("designation", "source", "source_url"):
        if data.get(key) is not None and not isinstance(data[key], str):
            raise InputError(f"{where}{key}={data[key]!r} must be a string.")
    try:
        elements = OrbitalElements(**{key: data[key] for key in ELEMENT_KEYS})
    except InputError as exc:
        raise InputError(f"{where}{exc}") from None
    epoch_et = _epoch(data["epoch"], where)
    origin = f" ({where.rstrip(': ')})" if where else ""
    source = data.get("source") or f"Kepler: user elements{origin}"
    return KeplerEphemeris(
        name.strip(),
        elements,
        epoch_et,
        source,
        number=number,
        designation=data.get("designation"),
        source_url=data.get("source_url") or "",
    )


def load_elements_file(path: str | Path) -> KeplerEphemeris:
    """Orbital elements from a ``.toml`` or ``.json`` file (keys as in the module docstring)."""
    path = Path(path)
    where = f"{path.name}: "
    if not path.is_file():
        problem = "is not a regular file (a directory?)" if path.exists() else "does not exist"
        raise InputError(f"elements file {str(path)!r} {problem}; give a TOML or JSON elements file.")
    suffix = path.suffix.lower()
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{where}not a text file (it is not UTF-8); give a TOML or JSON elements file.") from None
    if suffix == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{where}not valid TOML: {exc}.") from None
    elif suffix == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{where}not valid JSON: {exc}.") from None
        except RecursionError:
            raise InputError(f"{where}JSON nested too deeply; the elements are one flat table.") from None
    else:
        raise InputError(
            f"elements file {str(path)!r} must end in .toml or .json "
            f"(got {path.suffix or 'no suffix'!r})."
        )
    return elements_from_mapping(data, where=where)


OMITTED_LABELS = (None, "", "-")
"""What a body name may be when an elements file defines the body: omitted, empty or "-"."""


def check_label(label, body: KeplerEphemeris, *, what: str = "TARGET", source: str = "--elements") -> None:
    """Refuse a body name that contradicts the elements file defining the body.

    ``label`` may be omitted (``None``, ``""`` or ``"-"``) or match the file's ``name``,
    ``number`` or ``designation`` (case-insensitive); anything else is an ``InputError``,
    since it would silently fly to (or print) a different body than the one named.
    """
    from .catalog import normalize

    if label in OMITTED_LABELS:
        return
    if not isinstance(label, str):
        raise InputError(f"{what}={label!r} must be a body name; with {source}, give the file's name or '-'.")
    names = {normalize(body.name)}
    if body.number is not None:
        names.add(str(body.number))
    if body.designation:
        names.add(normalize(body.designation))
    if normalize(label) not in names:
        known = body.name + (f" (number {body.number})" if body.number is not None else "")
        raise InputError(
            f"{what}={label!r} does not match the body {source} defines, {known}; give "
            f"{body.name!r} or '-' as {what}, or drop {source} to use the known body {label!r}."
        )
