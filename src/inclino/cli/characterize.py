"""``inclino characterize``: noise terms of a static recording, a sensor model, an averaging time.

A thin layer over :mod:`inclino.noise.characterize`: read the recording (its static sections),
characterise each axis, print the terms (or ``--json``), write the sensor model, the Allan
figure and the JSON into ``--out``, and answer the averaging question at an attitude.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_folder, check_output_folder, write_text_atomic
from ..io.jsonio import json_safe
from ..noise.characterize import (
    MIN_STATIC_S,
    MIN_STATIC_SAMPLES,
    AllanModel,
    Characterization,
    StaticSegments,
    averaging_curve,
    averaging_time_for,
    characterize,
    find_static_segments,
)
from ..units import UG_PER_G, deg_to_rad, rad_to_deg
from ._options import emit_json, force_option, format_table, relocated, time_backwards_note

__all__ = ["command", "read_static_segments"]


def _split_at_gaps(n: int, row: np.ndarray, t: np.ndarray | None, rate_hz: float) -> list[slice]:
    """Contiguous runs of samples: a skipped row, a time step > 1.5 / rate, or time that
    does not increase (a clock reset, a joined file) starts a new one."""
    breaks = np.diff(row) != 1
    if t is not None and n > 1:
        dt = np.diff(t)
        breaks |= (dt > 1.5 / rate_hz) | ~(dt > 0)
    edges = np.concatenate(([0], np.flatnonzero(breaks) + 1, [n]))
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


#: Largest sampling rate a recording can state (a 1 MHz logger): beyond it, a typo.
_MAX_RATE_HZ = 1e6


def _rate_of(rec: Any, rate_hz: float | None) -> float:
    """The recording's rate: :func:`inclino.io.recording.sample_rate_hz` (the one rule)."""
    from ..io.recording import sample_rate_hz

    return sample_rate_hz(rec, rate_hz)


def read_static_segments(
    path: Path,
    *,
    unit: str | None,
    counts_per_g: float | None,
    rate_hz: float | None,
    columns: str | None,
    sections: Path | None,
    use: str | None,
    init_static_s: float = 2.0,
    min_static_s: float = MIN_STATIC_S,
    time_column: str | None = None,
    header: bool = True,
) -> tuple[list[np.ndarray], list[np.ndarray] | None, float, str, StaticSegments | None]:
    """The static segments of a recording: readings (g), temperatures, rate (Hz), a
    description, and what the static detection found (None with ``sections``).

    ``sections`` is a JSON file ``{"name": {"start": i, "end": j}, ...}`` of sample
    indices (end exclusive); ``use`` a comma-separated subset of its names. Without it, the
    static segments are found (:func:`inclino.noise.characterize.find_static_segments`), none
    shorter than ``min_static_s``; given sections are taken as static, their runs of fewer
    than MIN_STATIC_SAMPLES samples left out. No segment left is an error.
    """
    from ..io.recording import max_rows_in_memory, read_recording
    from ._recording_options import parse_columns

    rec = read_recording(  # the Allan deviation needs every sample: held, up to a limit
        path,
        max_rows=max_rows_in_memory(),
        unit=unit,
        counts_per_g=counts_per_g,
        accel_columns=parse_columns(columns),
        time_column=time_column,
        header=header,
    )
    rate = _rate_of(rec, rate_hz)
    zero = np.all(rec.accel == 0.0, axis=1)
    zero_note = None
    if zero.any():  # a logger's fill value, never a reading at rest: a gap, counted
        # Said once the segments are read (an error after it stays one line).
        zero_note = (
            f"inclino: {path.name}: {int(zero.sum())} rows skipped: ax, ay, az all "
            f"exactly 0 (a fill value; first: line {int(rec.row[int(np.argmax(zero))])})"
        )
        from dataclasses import replace

        keep = ~zero
        rec = replace(
            rec,
            accel=rec.accel[keep],
            row=rec.row[keep],
            **{
                k: getattr(rec, k)[keep]
                for k in ("t", "temperature_c", "position", "ref_pitch_deg", "ref_roll_deg")
                if getattr(rec, k) is not None
            },
        )
    time_note = time_backwards_note(rec, path.name, "each starts a new segment")  # not joined
    accel = rec.accel_g()
    temp = rec.temperature_c
    chosen: list[tuple[str, slice]]
    found: StaticSegments | None
    if sections is not None:
        from ..calibration.six_position import read_section_file

        wanted_names = [s.strip() for s in use.split(",")] if use else None
        ranges = read_section_file(sections, wanted_names)
        wanted = list(ranges)
        chosen = []
        for name, (a, b) in ranges.items():
            if b > rec.n:
                raise InputError(
                    f"{sections}: section {name!r} [{a}, {b}) is outside the {rec.n} samples"
                )
            chosen.append((name, slice(a, b)))
        described = f"{path.name} sections {','.join(wanted)}"
        found = None
    else:
        if use:
            raise InputError("--use needs --sections FILE.json")
        try:
            found = find_static_segments(
                accel, rate, init_static_s=init_static_s, min_static_s=min_static_s
            )
        except InputError as exc:
            raise InputError(f"{path.name}: {exc}") from None
        chosen = [
            (f"static {k}", slice(a, b)) for k, (a, b) in enumerate(zip(found.starts, found.ends))
        ]
        described = path.name
    # Found segments are already at least min_static_s long; given sections are taken as
    # static, and only the sample floor applies to their runs.
    min_n = MIN_STATIC_SAMPLES if found is None else max(int(round(min_static_s * rate)), 1)
    segs: list[np.ndarray] = []
    temps: list[np.ndarray] | None = [] if temp is not None else None
    longest = 0
    for _, sl in chosen:
        sub_row = rec.row[sl]
        sub_t = None if rec.t is None else rec.t[sl]
        for run in _split_at_gaps(sub_row.size, sub_row, sub_t, rate):
            seg = accel[sl][run]
            longest = max(longest, seg.shape[0])
            if seg.shape[0] < min_n:
                continue
            segs.append(seg)
            if temps is not None and temp is not None:
                temps.append(temp[sl][run])
    if not segs:
        if found is not None:
            need, what = f"{min_static_s:g} s", found.describe()
        else:
            need, what = f"{min_n} samples", f"the longest section run has {longest}"
        why = f"; {time_note.removeprefix(path.name + ': ')}" if time_note else ""
        raise InputError(
            f"{path.name}: not characterised: no static segment of at least {need} to read "
            f"noise from ({what}{why}); record the sensor at rest for longer"
        )
    if rec.skipped:
        described += f" ({rec.skipped.describe()})"
    if time_note:  # reported with the result, never joined silently
        described += f" ({time_note.removeprefix(path.name + ': ')})"
    if zero_note is not None:
        click.echo(zero_note, err=True)
    return segs, temps, rate, described, found


def _term_rows(char: Characterization) -> list[dict[str, Any]]:
    rows = []
    scales = {
        "noise_density": ("ND (µg/√Hz)", UG_PER_G),
        "bias_instability": ("B (µg)", UG_PER_G),
        "random_walk": ("K (µg/√s)", UG_PER_G),
    }
    for name, (label, scale) in scales.items():
        for a, est in zip(char.axes, char.term(name)):
            rows.append(
                {
                    "term": label,
                    "axis": a.axis,
                    "value": est.value * scale if est.resolved else None,
                    "interval": (
                        f"[{est.lo * scale:.4g}, {est.hi * scale:.4g}]"
                        if est.resolved
                        else f"<= {est.hi * scale:.4g}"
                    ),
                    "tau_s": est.tau_s,
                    "status": "resolved" if est.resolved else "cannot tell",
                }
            )
    return rows


_TERM_COLUMNS = (
    ("term", "term", ""),
    ("axis", "axis", ""),
    ("value", "value", ".4g"),
    ("interval", "interval", ""),
    ("tau_s", "read at tau (s)", ".3g"),
    ("status", "", ""),
)


@click.command("characterize")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--unit",
    type=click.Choice(["g", "mps2", "counts"]),
    default=None,
    help="Unit of ax, ay, az (default: the file's metadata, else g).",
)
@click.option("--counts-per-g", type=float, default=None, help="Scale for --unit counts.")
@click.option(
    "--rate",
    "rate_hz",
    type=float,
    default=None,
    help="Sampling rate (Hz); default: metadata sample_rate_hz, else from the time column.",
)
@click.option(
    "--columns",
    default=None,
    metavar="CX,CY,CZ",
    help="The x, y, z columns when not ax,ay,az: names or 1-based indices (acc_x,acc_y,acc_z).",
)
@click.option(
    "--time-column",
    default=None,
    metavar="NAME|N",
    help="The time column (s), by name or 1-based index; default: the first of t, time, "
    "timestamp, time_s.",
)
@click.option(
    "--no-header", is_flag=True, help="The CSV file has no header line (columns 1, 2, ...)."
)
@click.option(
    "--sections",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="JSON {name: {start, end}} of static sections (sample indices, end exclusive).",
)
@click.option(
    "--use",
    default=None,
    metavar="NAMES",
    help="Comma-separated sections to pool (default: all in --sections).",
)
@click.option(
    "--init-static",
    "init_static_s",
    type=float,
    default=2.0,
    show_default=True,
    help="Without --sections: seconds at rest at the start that set the static threshold.",
)
@click.option(
    "--min-static",
    "min_static_s",
    type=float,
    default=MIN_STATIC_S,
    show_default=True,
    help="Without --sections: shortest static segment used (s); shorter ones are left out "
    "and counted.",
)
@click.option(
    "--confidence",
    type=click.FloatRange(0.5, 0.9999),
    default=0.95,
    show_default=True,
    help="Probability of each term's interval.",
)
@click.option(
    "--tau-min",
    "tau_min_s",
    type=float,
    default=None,
    help="Shortest averaging time in the fit (s); default: above the sensor's filter.",
)
@click.option(
    "--part",
    default=None,
    metavar="NAME|FILE.toml",
    help="Catalog part (or sensor file) whose datasheet terms fill what the recording cannot tell.",
)
@click.option(
    "--name",
    default=None,
    help="Name of the sensor model written (default: the part's, else the file's).",
)
@click.option(
    "--pitch",
    "pitch_deg",
    type=float,
    default=None,
    help="Attitude for the averaging answer (deg); default: the recording's mean attitude.",
)
@click.option(
    "--roll", "roll_deg", type=float, default=None, help="Roll for the averaging answer (deg)."
)
@click.option(
    "--target-deg",
    type=float,
    default=None,
    help="Tilt accuracy wanted (deg): prints the averaging time that reaches it, or why none does.",
)
@click.option(
    "--k-sigma",
    type=float,
    default=1.0,
    show_default=True,
    help="The target is k-sigma standard deviations.",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Write NAME.toml (sensor model), allan.png/.svg and characterization.json here.",
)
@force_option
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of tables.")
def command(
    file: Path,
    unit: str | None,
    counts_per_g: float | None,
    rate_hz: float | None,
    columns: str | None,
    time_column: str | None,
    no_header: bool,
    sections: Path | None,
    use: str | None,
    init_static_s: float,
    min_static_s: float,
    confidence: float,
    tau_min_s: float | None,
    part: str | None,
    name: str | None,
    pitch_deg: float | None,
    roll_deg: float | None,
    target_deg: float | None,
    k_sigma: float,
    out_dir: Path | None,
    force: bool,
    as_json: bool,
) -> None:
    """Noise density, bias instability and random walk of a static recording (Allan deviation).

    Only the recording's static segments are used (found like the calibration's static
    intervals, or given with --sections); a recording with none long enough is refused.
    Writes a sensor model that every --sensor option accepts, and tells how long to average
    for a tilt target (or that the bias-instability floor prevents it).
    """
    inputs = (file, sections, part)  # files among them are never written over
    if out_dir is not None:  # before any work
        check_output_folder(out_dir, force=force, inputs=inputs)
    if target_deg is not None and not target_deg > 0:
        raise InputError(f"--target-deg must be > 0, got {target_deg}")
    if not k_sigma > 0:
        raise InputError(f"--k-sigma must be > 0, got {k_sigma}")
    if not min_static_s > 0:
        raise InputError(f"--min-static must be > 0 s, got {min_static_s}")
    segs, temps, rate, described, found = read_static_segments(
        file,
        unit=unit,
        counts_per_g=counts_per_g,
        rate_hz=rate_hz,
        columns=columns,
        time_column=time_column,
        header=not no_header,
        sections=sections,
        use=use,
        init_static_s=init_static_s,
        min_static_s=min_static_s,
    )
    if max(s.shape[0] for s in segs) < 16:
        raise InputError(
            f"{file}: the longest static run has fewer than 16 samples: nothing to fit"
        )
    try:
        char = characterize(
            segs,
            rate,
            temperature_c=temps,
            confidence=confidence,
            tau_range_s=None if tau_min_s is None else (tau_min_s, math.inf),
            source=described,
        )
    except InputError as exc:
        raise InputError(f"{file}: {exc}") from None
    base = None
    if part is not None:
        from ..sensor.io import load_sensor

        base = load_sensor(part)
    model_name = name or (base.name if base is not None else file.stem)
    sensor = char.to_sensor_model(base, name=model_name)
    allan_model = AllanModel.from_sensor(sensor)

    # Attitude: the one given, else the recording's mean (the first segment's).
    mean = np.mean(segs[0], axis=0)
    from ..tilt import pitch_atan2, roll_atan2

    pitch = float(deg_to_rad(pitch_deg)) if pitch_deg is not None else float(pitch_atan2(mean))
    roll = float(deg_to_rad(roll_deg)) if roll_deg is not None else float(roll_atan2(mean))
    attitude_note = None
    if pitch_deg is None and abs(pitch) > math.radians(80.0):
        attitude_note = (
            f"the recording's attitude (pitch {math.degrees(pitch):.1f} deg) leaves roll "
            "undefined: averaging shown level; give --pitch/--roll"
        )
        pitch = 0.0
        roll = roll if roll_deg is not None else 0.0
    if not abs(pitch) < math.radians(89.9):
        raise InputError(
            "roll is undefined at pitch +-90 deg: give --pitch below 90 for the averaging answer"
        )
    tau = np.geomspace(1.0 / rate, max(1e4, 10 * char.longest_segment_s), 120)
    curve = averaging_curve(allan_model, tau, pitch_rad=pitch, roll_rad=roll)
    target = None
    if target_deg is not None:
        target = averaging_time_for(
            allan_model,
            float(deg_to_rad(target_deg)),
            k_sigma=k_sigma,
            pitch_rad=pitch,
            roll_rad=roll,
        )
    observed_s = char.longest_segment_s / 2.0
    avg = _averaging_dict(curve, target, observed_s)

    written: list[str] = []
    if out_dir is not None:
        from ..noise.figure import save_adev_figure
        from ..sensor.io import save_sensor

        safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in model_name) or "sensor"
        safe = safe.lstrip(".") or "sensor"  # never a hidden file, never '..'
        doc = {
            "characterization": char.to_dict(),
            "averaging": avg,
            "sensor_model": sensor.to_dict(),
        }
        with atomic_folder(out_dir, force=force, inputs=inputs) as tmp:
            paths = [save_sensor(sensor, tmp / f"{safe}.toml")]
            paths += save_adev_figure(char, tmp, curve=curve, target=target)
            write_text_atomic(
                tmp / "characterization.json", json.dumps(json_safe(doc), indent=2), force=True
            )
            paths.append(tmp / "characterization.json")
            written = [str(q) for q in relocated(paths, tmp, out_dir)]

    if as_json:
        result = char.to_dict()
        for a in result["axes"].values():
            a.pop("adev")
        if attitude_note:
            avg["note"] = attitude_note
        emit_json(
            {
                "characterization": json_safe(result),
                "static_segments": None if found is None else found.to_dict(),
                "averaging": json_safe(avg),
                "sensor_model": json_safe(sensor.to_dict()),
                "written": written,
            }
        )
        return
    if found is not None:
        click.echo(f"{described}: {found.describe()}")
    click.echo(
        f"{described}: {sum(s.shape[0] for s in segs)} samples in {len(segs)} segment(s), "
        f"{char.duration_s:.4g} s at {rate:g} Hz; longest averaging time observed {observed_s:.3g} s"
    )
    click.echo(format_table(_term_rows(char), _TERM_COLUMNS))
    click.echo(
        f"intervals at {confidence:g}; ND one-sided (rms = ND sqrt(ENBW)); "
        "'cannot tell': the recording bounds the term but does not determine it"
    )
    for a in char.axes:
        line = (
            f"{a.axis}: one sample {a.sample_std_g * UG_PER_G:.4g} µg; curve minimum "
            f"{a.adev_min_g * UG_PER_G:.4g} µg at {a.tau_at_min_s:.3g} s (/0.664 = "
            f"{a.adev_min_g / 0.664 * UG_PER_G:.4g} µg); fit from tau {a.fit_tau_range_s[0]:.3g} s"
        )
        if a.temperature is not None:
            line += (
                f"; temperature {a.temperature.slope_g_per_c * UG_PER_G:.4g} "
                f"± {a.temperature.slope_se_g_per_c * UG_PER_G:.2g} µg/°C"
            )
        click.echo(line)
    click.echo("")
    click.echo(_averaging_text(avg, sensor.name))
    if not all(e.resolved for a in char.axes for e in a.terms):
        click.echo(
            "  (terms the recording cannot tell enter at the part's value or their upper "
            "bound: a conservative answer)"
        )
    click.echo(
        format_table(_curve_rows(allan_model, rate, pitch, roll, observed_s), _CURVE_COLUMNS)
    )
    for n in char.notes + ((attitude_note,) if attitude_note else ()):
        click.echo(f"note: {n}")
    for w in written:
        click.echo(f"wrote {w}")


def _averaging_dict(curve: Any, target: Any, observed_s: float) -> dict[str, Any]:
    out: dict[str, Any] = {
        "pitch_deg": float(rad_to_deg(curve.pitch_rad)),
        "roll_deg": float(rad_to_deg(curve.roll_rad)),
        "longest_observed_tau_s": observed_s,
        "optimal_tau_s": {
            "pitch": float(curve.optimal_tau_s[0]),
            "roll": float(curve.optimal_tau_s[1]),
        },
        "best_std_deg": {
            "pitch": float(rad_to_deg(curve.best_std_rad[0])),
            "roll": float(rad_to_deg(curve.best_std_rad[1])),
        },
        "floor_std_deg": {
            "pitch": float(rad_to_deg(curve.floor_std_rad[0])),
            "roll": float(rad_to_deg(curve.floor_std_rad[1])),
        },
        "curve": {
            "tau_s": curve.tau_s.tolist(),
            "pitch_std_deg": rad_to_deg(curve.pitch_std_rad).tolist(),
            "roll_std_deg": rad_to_deg(curve.roll_std_rad).tolist(),
        },
    }
    if target is not None:
        out["target"] = {
            "target_deg": float(rad_to_deg(target.target_rad)),
            "k_sigma": target.k_sigma,
            "tau_s": {
                "pitch": float(target.tau_s[0]),
                "roll": float(target.tau_s[1]),
                "both": target.both_tau_s,
            },
            "reachable": {"pitch": bool(target.reachable[0]), "roll": bool(target.reachable[1])},
            "limit": {"pitch": target.limit[0], "roll": target.limit[1]},
            "best_deg": {
                "pitch": float(rad_to_deg(target.best_rad[0])),
                "roll": float(rad_to_deg(target.best_rad[1])),
            },
        }
    return out


_CURVE_COLUMNS = (
    ("tau_s", "average (s)", ".3g"),
    ("pitch_deg", "pitch 1-sigma (deg)", ".3g"),
    ("roll_deg", "roll 1-sigma (deg)", ".3g"),
    ("seen", "", ""),
)


def _curve_rows(
    model: AllanModel, rate_hz: float, pitch: float, roll: float, observed_s: float
) -> list[dict[str, Any]]:
    """The averaging curve at one sample and at each decade, for the table."""
    tau = np.concatenate(([1.0 / rate_hz], 10.0 ** np.arange(-2, 5)))
    tau = np.unique(np.concatenate((tau[:1], tau[1:][tau[1:] >= 1.5 / rate_hz])))
    cur = averaging_curve(model, tau, pitch_rad=pitch, roll_rad=roll)
    return [
        {
            "tau_s": float(t),
            "pitch_deg": float(rad_to_deg(p)),
            "roll_deg": float(rad_to_deg(r)),
            "seen": "" if t <= observed_s else "extrapolated",
        }
        for t, p, r in zip(cur.tau_s, cur.pitch_std_rad, cur.roll_std_rad)
    ]


def _fmt_tau(t: float) -> str:
    return "never turns up (no random walk)" if not math.isfinite(t) else f"{t:.3g} s"


def _averaging_text(avg: dict[str, Any], name: str) -> str:
    lines = [
        f"averaging ({name}, random error only, 1 sigma) at pitch {avg['pitch_deg']:.2f} deg, "
        f"roll {avg['roll_deg']:.2f} deg:"
    ]
    obs = avg["longest_observed_tau_s"]
    for ang in ("pitch", "roll"):
        t_opt = avg["optimal_tau_s"][ang]
        extra = ""
        if math.isfinite(t_opt) and t_opt > obs:
            extra = f" (beyond the {obs:.3g} s observed: extrapolated)"
        elif not math.isfinite(t_opt):
            extra = f"; floor {avg['floor_std_deg'][ang]:.3g} deg"
        lines.append(
            f"  {ang}: best {avg['best_std_deg'][ang]:.3g} deg at {_fmt_tau(t_opt)}{extra}"
        )
    if "target" in avg:
        tg = avg["target"]
        head = f"  target {tg['target_deg']:g} deg at {tg['k_sigma']:g} sigma: "
        if tg["reachable"]["pitch"] and tg["reachable"]["roll"]:
            both = tg["tau_s"]["both"]
            lines.append(
                head + f"average {both:.3g} s (pitch {tg['tau_s']['pitch']:.3g} s, "
                f"roll {tg['tau_s']['roll']:.3g} s)"
                + (f"; beyond the {obs:.3g} s observed: extrapolated" if both > obs else "")
            )
        else:
            why = []
            for ang in ("pitch", "roll"):
                if not tg["reachable"][ang]:
                    why.append(
                        f"{ang} cannot reach it ({tg['limit'][ang]}: best "
                        f"{tg['best_deg'][ang]:.3g} deg)"
                    )
                else:
                    why.append(f"{ang} in {tg['tau_s'][ang]:.3g} s")
            lines.append(head + "no averaging time reaches it: " + "; ".join(why))
    return "\n".join(lines)
