"""The catalog of real accelerometer parts: datasheet figures, each with its source.

The data live in ``inclino/data/catalog.toml`` (schema in docs/catalog.md). It is read with
the standard library's :mod:`tomllib` (data, never code) and validated on load:

- every part has ``name``, ``maker``, ``kind`` ("analog" | "digital"), ``interface``,
  ``axes`` (2 or 3) and ``datasheet = {title, revision}``;
- every other key of a part is a figure key of :data:`FIGURE_KEYS`, its unit implied by
  the key's name, its value an inline table ``{value, kind, source}`` (optional
  ``condition``, ``note``, ``source_kind``);
- values are finite and in a plausible range for their unit; per-axis values are a list
  of one number per axis; ``[min, max]`` intervals are ordered; a list aligned with
  ``range_g`` has one entry per range.

A figure that the datasheet does not give is absent: never guessed. :meth:`PartSpec.missing`
names the figures a tilt error budget needs that a part lacks, so that a budget or a
selection can say how it treats each gap.

Signed datasheet figures given as "±x" (offset, tempcos, tolerances, cross-axis,
nonlinearity, misalignment) are stored as the magnitude x >= 0.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

from ..errors import InputError

__all__ = [
    "BUDGET_FIGURES",
    "Catalog",
    "Datasheet",
    "FIGURE_KEYS",
    "FIGURE_KINDS",
    "Figure",
    "FigureKey",
    "PartSpec",
    "SOURCE_KINDS",
    "load_catalog",
]

#: Version of the catalog file's schema (``schema_version`` at the top of the file).
SCHEMA_VERSION = 1

FigureValue = float | tuple[float, ...]

#: ``kind`` of a figure: the datasheet's column it comes from.
FIGURE_KINDS: tuple[str, ...] = ("typ", "max", "min")

#: ``source_kind`` of a figure: "datasheet" (the maker's data sheet, default), "appnote"
#: (the maker's application note or design guide), "driver" (a scale table in a maintained
#: driver, e.g. Linux iio) or "secondary" (a distributor page or other copy, not the maker's).
SOURCE_KINDS: tuple[str, ...] = ("datasheet", "appnote", "driver", "secondary")

Shape = Literal["scalar", "axes", "interval", "ranges", "aligned"]


@dataclass(frozen=True)
class FigureKey:
    """What a figure key means: its unit, the shape of its value and its plausible range.

    ``shape`` is "scalar" (one number), "axes" (one number, or one per axis), "interval"
    ([min, max]), "ranges" (a list of full scales) or "aligned" (one number, or one per
    entry of ``range_g``). ``low``/``high`` bound every number of the value.
    """

    unit: str
    shape: Shape
    low: float
    high: float
    integer: bool = False
    description: str = ""


#: The figure keys a part may carry (units are in the key names, g = g_n).
FIGURE_KEYS: Mapping[str, FigureKey] = MappingProxyType(
    {
        "range_g": FigureKey("g", "ranges", 0.1, 1000.0, description="selectable full scales ±g"),
        "sensitivity_lsb_per_g": FigureKey(
            "LSB/g", "aligned", 0.1, 1e7, description="digital output scale, per range"
        ),
        "sensitivity_mv_per_g": FigureKey(
            "mV/g", "aligned", 0.1, 10000.0, description="analog output scale, per range"
        ),
        "zero_g_voltage_v": FigureKey("V", "scalar", 0.0, 10.0, description="analog 0 g output"),
        "supply_v": FigureKey("V", "interval", 0.5, 60.0, description="supply voltage range"),
        "resolution_bits": FigureKey(
            "bit", "aligned", 4, 32, integer=True, description="output word / ADC resolution"
        ),
        "noise_density_ug_per_rthz": FigureKey(
            "ug/sqrt(Hz)", "axes", 0.01, 100000.0, description="white-noise density"
        ),
        "noise_rms_mg": FigureKey(
            "mg", "axes", 1e-4, 1000.0, description="RMS noise over the bandwidth in condition"
        ),
        "bandwidth_hz": FigureKey(
            "Hz", "interval", 1e-3, 1e6, description="selectable / analog bandwidth"
        ),
        "odr_hz": FigureKey("Hz", "interval", 1e-3, 1e6, description="output data rate"),
        "zero_g_offset_mg": FigureKey(
            "mg", "axes", 0.0, 5000.0, description="initial 0 g offset (magnitude of ±)"
        ),
        "zero_g_offset_tc_mg_per_c": FigureKey(
            "mg/degC", "axes", 0.0, 50.0, description="0 g offset temperature coefficient"
        ),
        "sensitivity_tolerance_pct": FigureKey(
            "%", "axes", 0.0, 50.0, description="initial sensitivity tolerance"
        ),
        "sensitivity_tc_pct_per_c": FigureKey(
            "%/degC", "axes", 0.0, 5.0, description="sensitivity temperature coefficient"
        ),
        "cross_axis_pct": FigureKey("%", "axes", 0.0, 50.0, description="cross-axis sensitivity"),
        "nonlinearity_pct_fs": FigureKey(
            "% FS", "axes", 0.0, 50.0, description="nonlinearity, % of full scale"
        ),
        "nonlinearity_mg": FigureKey(
            "mg",
            "aligned",
            0.0,
            10000.0,
            description="nonlinearity in mg, per range, over +-nonlinearity_span_g",
        ),
        "nonlinearity_span_g": FigureKey(
            "g",
            "aligned",
            0.01,
            1000.0,
            description="the +-input span nonlinearity_mg holds over, per range (default: FS)",
        ),
        "bias_instability_ug": FigureKey(
            "ug", "axes", 0.0, 1e5, description="bias instability (Allan minimum)"
        ),
        "velocity_random_walk_mps_per_rth": FigureKey(
            "m/s/sqrt(h)", "axes", 0.0, 100.0, description="velocity random walk"
        ),
        "operating_temperature_c": FigureKey(
            "degC", "interval", -273.0, 300.0, description="operating temperature range"
        ),
        "misalignment_deg": FigureKey(
            "deg", "axes", 0.0, 45.0, description="inter-axis alignment error"
        ),
    }
)

#: The figures a tilt error budget needs, each with the keys that can supply it (the
#: first is the one :meth:`PartSpec.missing` reports). "resolution" is met by the part's
#: output scale: LSB/g or bits for a digital part; for an analog part the A/D converter is
#: the designer's and its scale needs the part's mV/g.
BUDGET_FIGURES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "noise": ("noise_density_ug_per_rthz", "noise_rms_mg"),
        "offset": ("zero_g_offset_mg",),
        "offset_tc": ("zero_g_offset_tc_mg_per_c",),
        "sensitivity_tolerance": ("sensitivity_tolerance_pct",),
        "sensitivity_tc": ("sensitivity_tc_pct_per_c",),
        "cross_axis": ("cross_axis_pct",),
        "nonlinearity": ("nonlinearity_pct_fs", "nonlinearity_mg"),
        "resolution": ("resolution_bits", "sensitivity_lsb_per_g", "sensitivity_mv_per_g"),
    }
)

_PART_FIELDS = ("name", "maker", "kind", "interface", "axes", "datasheet")
_PART_OPTIONAL = ("notes", "aliases")
_FIGURE_FIELDS = ("value", "kind", "source", "condition", "note", "source_kind")
_DATASHEET_FIELDS = ("title", "revision", "url", "note")
_PART_KINDS = ("analog", "digital")


@dataclass(frozen=True)
class Figure:
    """One datasheet figure.

    Attributes
    ----------
    value : float or tuple of float
        The number, in ``unit``; a tuple for per-axis values (x, y[, z]), [min, max]
        intervals, lists of ranges and lists aligned with ``range_g``.
    unit : str
        Implied by the figure's key (``FIGURE_KEYS[key].unit``).
    kind : {"typ", "max", "min"}
        The datasheet column.
    source : str
        Document, revision, table or page.
    condition : str or None
        Test condition ("Vs = 3 V", "range = 2 g", "ODR = 100 Hz").
    note : str or None
        Anything else a reader needs.
    source_kind : {"datasheet", "appnote", "driver", "secondary"}
        Who publishes the source (see :data:`SOURCE_KINDS`).
    """

    value: FigureValue
    unit: str
    kind: str
    source: str
    condition: str | None = None
    note: str | None = None
    source_kind: str = "datasheet"

    def per_axis(self, axes: int = 3) -> tuple[float, ...]:
        """The value as one number per axis (a scalar is the same on every axis)."""
        if isinstance(self.value, tuple):
            if len(self.value) != axes:
                raise ValueError(f"figure has {len(self.value)} values, not {axes} per axis")
            return self.value
        return (self.value,) * axes

    def largest(self) -> float:
        """The largest magnitude in the value (the worst axis of a per-axis figure)."""
        if isinstance(self.value, tuple):
            return max(abs(v) for v in self.value)
        return abs(self.value)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (tuples become lists; absent optional fields are left out)."""
        out: dict[str, Any] = {
            "value": list(self.value) if isinstance(self.value, tuple) else self.value,
            "unit": self.unit,
            "kind": self.kind,
            "source": self.source,
            "source_kind": self.source_kind,
        }
        if self.condition is not None:
            out["condition"] = self.condition
        if self.note is not None:
            out["note"] = self.note
        return out


@dataclass(frozen=True)
class Datasheet:
    """The part's main document: ``title`` and ``revision`` (optional ``url``, ``note``)."""

    title: str
    revision: str
    url: str | None = None
    note: str | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"title": self.title, "revision": self.revision}
        if self.url is not None:
            out["url"] = self.url
        if self.note is not None:
            out["note"] = self.note
        return out


@dataclass(frozen=True)
class PartSpec:
    """One accelerometer part as its datasheet describes it.

    Attributes
    ----------
    name, maker, interface : str
    kind : {"analog", "digital"}
    axes : int
        2 or 3 sensing axes.
    datasheet : Datasheet
    figures : Mapping[str, Figure]
        Figure key (see :data:`FIGURE_KEYS`) -> figure; absent keys were not found.
    notes : str or None
    aliases : tuple of str
        Other names the part is looked up by (order codes, family names).
    """

    name: str
    maker: str
    kind: str
    interface: str
    axes: int
    datasheet: Datasheet
    figures: Mapping[str, Figure]
    notes: str | None = None
    aliases: tuple[str, ...] = field(default=())

    def figure(self, key: str) -> Figure | None:
        """The figure under ``key``, or None when the datasheet does not give it.

        Raises
        ------
        KeyError
            ``key`` is not a figure key at all (a typo, not an absent figure).
        """
        if key not in FIGURE_KEYS:
            raise KeyError(f"unknown figure key {key!r}; known: {', '.join(FIGURE_KEYS)}")
        return self.figures.get(key)

    def missing(self) -> tuple[str, ...]:
        """Figure keys a tilt error budget needs that this part lacks.

        One entry per term of :data:`BUDGET_FIGURES` none of whose keys is present, named by
        the term's first key (noise -> ``noise_density_ug_per_rthz`` though ``noise_rms_mg``
        also serves). Resolution of a digital part is met by ``resolution_bits`` or
        ``sensitivity_lsb_per_g``; of an analog part by ``sensitivity_mv_per_g`` (the A/D
        converter is the designer's).
        """
        out = []
        for keys in BUDGET_FIGURES.values():
            usable = keys
            if keys[0] == "resolution_bits":
                usable = (
                    ("sensitivity_mv_per_g",)
                    if self.kind == "analog"
                    else ("resolution_bits", "sensitivity_lsb_per_g")
                )
            if not any(k in self.figures for k in usable):
                out.append(keys[0])
        return tuple(out)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the part, its datasheet, figures and what it lacks."""
        out: dict[str, Any] = {
            "name": self.name,
            "maker": self.maker,
            "kind": self.kind,
            "interface": self.interface,
            "axes": self.axes,
            "datasheet": self.datasheet.to_dict(),
            "figures": {k: f.to_dict() for k, f in self.figures.items()},
            "missing": list(self.missing()),
        }
        if self.aliases:
            out["aliases"] = list(self.aliases)
        if self.notes is not None:
            out["notes"] = self.notes
        return out


def _norm(name: str) -> str:
    """Lookup key of a part name: case and punctuation ignored ("MPU6050" = "mpu-6050")."""
    return re.sub(r"[^0-9a-z]", "", name.lower())


class Catalog(Mapping[str, PartSpec]):
    """Parts by name (in file order); :meth:`get` looks a part up forgivingly.

    ``catalog["ADXL345"]`` is the exact name; ``catalog.get("adxl345")`` ignores case and
    punctuation, also matches aliases, and raises :class:`InputError` naming close matches.
    """

    def __init__(self, parts: Mapping[str, PartSpec], *, source: str = "catalog") -> None:
        self._parts = dict(parts)
        self.source = source
        self._index: dict[str, str] = {}
        for part in self._parts.values():
            for label in (part.name, *part.aliases):
                key = _norm(label)
                other = self._index.get(key)
                if other is not None and other != part.name:
                    raise InputError(
                        f"{source}: part {part.name!r}: name or alias {label!r} is already "
                        f"used by part {other!r}; give each part distinct names"
                    )
                self._index[key] = part.name

    def __getitem__(self, name: str) -> PartSpec:
        return self._parts[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._parts)

    def __len__(self) -> int:
        return len(self._parts)

    def get(self, name: str) -> PartSpec:  # type: ignore[override]
        """The part called ``name`` (case, punctuation ignored; aliases accepted).

        Raises
        ------
        InputError
            No such part; the message lists close names and how to see them all.
        """
        hit = self._index.get(_norm(name))
        if hit is not None:
            return self._parts[hit]
        labels = {_norm(k): k for k in self._index}
        close = difflib.get_close_matches(_norm(name), list(labels), n=5, cutoff=0.5)
        names = sorted({self._index[c] for c in close})
        hint = f"close names: {', '.join(names)}" if names else "no close name"
        raise InputError(
            f"no part {name!r} in the {self.source} ({hint}); `inclino catalog` lists all parts"
        )


# --------------------------------------------------------------------------- validation


def _fail(where: str, message: str) -> InputError:
    return InputError(f"{where}: {message}")


def _number(x: Any, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise _fail(where, f"expected a number, got {x!r}")
    try:
        v = float(x)
    except OverflowError:  # an integer of hundreds of digits
        raise _fail(where, f"value beyond the range of a float, got {str(x)[:20]}...") from None
    if not math.isfinite(v):
        raise _fail(where, f"value must be finite, got {x!r}")
    return v


def _text(x: Any, where: str, *, optional: bool = False) -> str | None:
    if x is None and optional:
        return None
    if not isinstance(x, str) or not x.strip():
        raise _fail(where, f"expected a non-empty string, got {x!r}")
    return x.strip()


def _figure_value(
    key: str, spec: FigureKey, raw: Any, where: str, *, axes: int, n_ranges: int | None
) -> FigureValue:
    if spec.shape == "scalar":
        nums: tuple[float, ...] = (_number(raw, where),)
        value: FigureValue = nums[0]
    elif isinstance(raw, list):
        nums = tuple(_number(x, f"{where}[{i}]") for i, x in enumerate(raw))
        if spec.shape == "axes" and len(nums) != axes:
            raise _fail(
                where, f"a per-axis value needs {axes} numbers (one per axis), got {len(nums)}"
            )
        if spec.shape == "interval":
            if len(nums) != 2 or nums[0] > nums[1]:
                raise _fail(where, f"expected [min, max] with min <= max, got {list(nums)}")
        if spec.shape == "ranges":
            if not nums or any(b <= a for a, b in zip(nums, nums[1:])):
                raise _fail(where, f"expected full scales in increasing order, got {list(nums)}")
        if spec.shape == "aligned":
            if n_ranges is None:
                raise _fail(where, "a list of values per range needs range_g in the part")
            if len(nums) != n_ranges:
                raise _fail(
                    where, f"needs {n_ranges} values (one per range_g entry), got {len(nums)}"
                )
        value = nums
    else:
        if spec.shape in ("interval", "ranges"):
            raise _fail(where, f"expected a list of numbers, got {raw!r}")
        nums = (_number(raw, where),)
        value = nums[0]
    for v in nums:
        if not spec.low <= v <= spec.high:
            raise _fail(
                where,
                f"{v:g} {spec.unit} is outside the plausible range "
                f"[{spec.low:g}, {spec.high:g}] for {key}; check the unit implied by the key",
            )
        if spec.integer and v != int(v):
            raise _fail(where, f"{key} must be a whole number, got {v:g}")
    return value


def _figure(key: str, raw: Any, where: str, *, axes: int, n_ranges: int | None) -> Figure:
    spec = FIGURE_KEYS[key]
    if not isinstance(raw, dict):
        raise _fail(where, "a figure is an inline table {value = ..., kind = ..., source = ...}")
    unknown = sorted(set(raw) - set(_FIGURE_FIELDS))
    if unknown:
        raise _fail(
            where, f"unknown field(s) {', '.join(unknown)}; allowed: {', '.join(_FIGURE_FIELDS)}"
        )
    for required in ("value", "kind", "source"):
        if required not in raw:
            raise _fail(
                where, f"missing {required!r} (every figure has a value, a kind and a source)"
            )
    kind = _text(raw["kind"], f"{where}.kind")
    if kind not in FIGURE_KINDS:
        raise _fail(f"{where}.kind", f"must be one of {', '.join(FIGURE_KINDS)}, got {kind!r}")
    source_kind = _text(raw.get("source_kind", "datasheet"), f"{where}.source_kind")
    if source_kind not in SOURCE_KINDS:
        raise _fail(
            f"{where}.source_kind", f"must be one of {', '.join(SOURCE_KINDS)}, got {source_kind!r}"
        )
    condition = _text(raw.get("condition"), f"{where}.condition", optional=True)
    if key == "noise_rms_mg" and condition is None:
        raise _fail(where, "an RMS noise needs its bandwidth or data rate in 'condition'")
    return Figure(
        value=_figure_value(
            key, spec, raw["value"], f"{where}.value", axes=axes, n_ranges=n_ranges
        ),
        unit=spec.unit,
        kind=str(kind),
        source=str(_text(raw["source"], f"{where}.source")),
        condition=condition,
        note=_text(raw.get("note"), f"{where}.note", optional=True),
        source_kind=str(source_kind),
    )


def _part(raw: Any, source: str, index: int) -> PartSpec:
    if not isinstance(raw, dict):
        raise _fail(f"{source}: [[part]] #{index}", "each [[part]] must be a table")
    name = raw.get("name")
    if not isinstance(name, str) or not name.strip():
        raise _fail(f"{source}: [[part]] #{index}", "missing 'name'")
    where = f"{source}: part {name.strip()!r}"
    for required in _PART_FIELDS:
        if required not in raw:
            raise _fail(where, f"missing {required!r}")
    unknown = sorted(set(raw) - set(_PART_FIELDS) - set(_PART_OPTIONAL) - set(FIGURE_KEYS))
    if unknown:
        raise _fail(
            where,
            f"unknown key(s) {', '.join(unknown)}; figure keys are: {', '.join(FIGURE_KEYS)}",
        )
    kind = _text(raw["kind"], f"{where}.kind")
    if kind not in _PART_KINDS:
        raise _fail(f"{where}.kind", f"must be 'analog' or 'digital', got {kind!r}")
    axes = raw["axes"]
    if isinstance(axes, bool) or axes not in (2, 3):
        raise _fail(f"{where}.axes", f"must be 2 or 3, got {axes!r}")
    ds = raw["datasheet"]
    if not isinstance(ds, dict):
        raise _fail(f"{where}.datasheet", "expected {title = ..., revision = ...}")
    unknown = sorted(set(ds) - set(_DATASHEET_FIELDS))
    if unknown:
        raise _fail(f"{where}.datasheet", f"unknown field(s) {', '.join(unknown)}")
    datasheet = Datasheet(
        title=str(_text(ds.get("title"), f"{where}.datasheet.title")),
        revision=str(_text(ds.get("revision"), f"{where}.datasheet.revision")),
        url=_text(ds.get("url"), f"{where}.datasheet.url", optional=True),
        note=_text(ds.get("note"), f"{where}.datasheet.note", optional=True),
    )
    aliases_raw = raw.get("aliases", [])
    if not isinstance(aliases_raw, list):
        raise _fail(f"{where}.aliases", "expected a list of names")
    aliases = tuple(str(_text(a, f"{where}.aliases")) for a in aliases_raw)

    figures: dict[str, Figure] = {}
    n_ranges: int | None = None
    if "range_g" in raw:
        rng = _figure("range_g", raw["range_g"], f"{where}.range_g", axes=axes, n_ranges=None)
        figures["range_g"] = rng
        n_ranges = len(rng.value) if isinstance(rng.value, tuple) else 1
    for key in FIGURE_KEYS:
        if key in raw and key != "range_g":
            figures[key] = _figure(key, raw[key], f"{where}.{key}", axes=axes, n_ranges=n_ranges)
    wrong: list[str]
    if kind == "analog":
        wrong = [k for k in ("sensitivity_lsb_per_g", "odr_hz") if k in figures]
    else:
        wrong = [k for k in ("sensitivity_mv_per_g", "zero_g_voltage_v") if k in figures]
    if wrong:
        raise _fail(where, f"{', '.join(wrong)} does not apply to a {kind} part")
    return PartSpec(
        name=name.strip(),
        maker=str(_text(raw["maker"], f"{where}.maker")),
        kind=str(kind),
        interface=str(_text(raw["interface"], f"{where}.interface")),
        axes=int(axes),
        datasheet=datasheet,
        figures=MappingProxyType(figures),
        notes=_text(raw.get("notes"), f"{where}.notes", optional=True),
        aliases=aliases,
    )


def parse_catalog(data: Mapping[str, Any], *, source: str = "catalog") -> Catalog:
    """Validate an already-parsed TOML document and build the :class:`Catalog`.

    Raises
    ------
    InputError
        The first problem found, naming ``source``, the part and the key.
    """
    unknown = sorted(set(data) - {"schema_version", "part"})
    if unknown:
        raise _fail(source, f"unknown top-level key(s) {', '.join(unknown)}")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise _fail(source, f"schema_version must be {SCHEMA_VERSION}, got {version!r}")
    raw_parts = data.get("part")
    if not isinstance(raw_parts, list) or not raw_parts:
        raise _fail(source, "no [[part]] tables")
    parts: dict[str, PartSpec] = {}
    for i, raw in enumerate(raw_parts):
        part = _part(raw, source, i + 1)
        if part.name in parts:
            raise _fail(source, f"part {part.name!r} appears twice")
        parts[part.name] = part
    return Catalog(parts, source=source)


def load_catalog(path: str | Path | None = None) -> Catalog:
    """Load and validate a catalog file (default: the catalog shipped with inclino).

    Parameters
    ----------
    path : str or Path, optional
        A TOML file of the schema in docs/catalog.md; None for the packaged catalog.

    Returns
    -------
    Catalog
        Mapping of part name -> :class:`PartSpec`.

    Raises
    ------
    InputError
        The file cannot be read, is not TOML, or breaks the schema; the message names the
        file, the part and the key.
    """
    if path is None:
        resource = resources.files("inclino").joinpath("data/catalog.toml")
        source = "packaged catalog (inclino/data/catalog.toml)"
        text = resource.read_text(encoding="utf-8")
    else:
        source = str(path)
        try:
            text = Path(path).read_bytes().decode("utf-8")
        except OSError as exc:
            raise InputError(f"cannot read catalog {source}: {exc.strerror or exc}") from None
        except UnicodeDecodeError as exc:
            raise InputError(
                f"{source}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at "
                f"offset {exc.start}): save the catalog as UTF-8"
            ) from None
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(f"{source}: nested too deeply to be a catalog") from None
    return parse_catalog(data, source=source)
