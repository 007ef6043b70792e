"""Does the sigma of ``inclino tilt`` match the scatter of its windows? An ADXL345 log, end to end.

Run: ``.venv/bin/python examples/tilt_sigma.py [FOLDER]`` (about a minute on two cores).

Simulates what a microcontroller logs from an ADXL345 at 100 Hz (raw counts ``x,y,z`` and a
``time`` column, full-resolution 256 LSB/g, the catalog's noise density over a 50 Hz
bandwidth, quantised; a bias of 30-50 mg and scale errors of 1-2 % that the calibration must
remove): a calibration session of 14 static orientations, 20 s each, and one hour at rest at
pitch 20 deg, roll -30 deg. Then runs the command line as a user would::

    inclino calibrate cal.csv --method multi-position --columns x,y,z --unit counts --out cal.json
    inclino tilt static.csv --columns x,y,z --calibration cal.json --sensor ADXL345 --average T

for T = 0.1, 1 and 10 s, and prints the predicted sigma (its mean over the windows, and its
noise part) beside the observed scatter of one window about the next, and the error of the
record's mean angle. Then a sensor with flicker and random walk: sigma and scatter against
the averaging time, through the Allan minimum and beyond.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from inclino.sensor import load_sensor
from inclino.tilt import gravity_body

RATE_HZ = 100.0
PITCH_DEG, ROLL_DEG = 20.0, -30.0
ATTITUDES = [
    (0, 0), (0, 180), (90, 0), (-90, 0), (0, 90), (0, -90), (45, 45),
    (-45, 135), (30, -120), (-60, 60), (20, 200), (60, -30), (-30, -45), (10, 100),
]  # fmt: skip


def write_counts(path: Path, counts: np.ndarray) -> None:
    t = np.arange(counts.shape[0]) / RATE_HZ
    with open(path, "w") as fh:
        fh.write("time,x,y,z\n")
        np.savetxt(fh, np.column_stack([t, counts]), fmt=["%.2f", "%d", "%d", "%d"], delimiter=",")


def inclino(*args: str) -> str:
    cmd = [sys.executable, "-m", "inclino", *args]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(args)}: {out.stderr.strip()}")
    return out.stdout


def main() -> None:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(7)
    part = load_sensor("ADXL345", bandwidth_hz=RATE_HZ / 2.0)
    truth = part.only("noise", "quantization", "saturation").at(
        bias_g=[0.03, -0.02, 0.05], scale_error=[0.01, -0.02, 0.015]
    )
    cal_segments = [
        truth.measure(np.tile(gravity_body(np.deg2rad(p), np.deg2rad(r)), (2000, 1)), rng=rng)
        for p, r in ATTITUDES
    ]
    write_counts(folder / "cal.csv", np.concatenate([s.counts for s in cal_segments]))
    at_rest = np.tile(gravity_body(np.deg2rad(PITCH_DEG), np.deg2rad(ROLL_DEG)), (360_000, 1))
    write_counts(folder / "static.csv", truth.measure(at_rest, rng=rng).counts)
    inclino("calibrate", str(folder / "cal.csv"), "--method", "multi-position",
            "--columns", "x,y,z", "--unit", "counts", "--out", str(folder / "cal.json"),
            "--force")  # fmt: skip
    print(f"files in {folder}")
    print(
        f"{'T (s)':>6s} {'rows':>6s} {'angle':>6s} {'sigma':>9s} {'noise':>9s} "
        f"{'scatter':>9s} {'ratio':>6s} {'mean err':>9s}   (deg)"
    )
    for average in ("0.1", "1", "10"):
        out = folder / f"angles-{average}.parquet"
        summary = json.loads(
            inclino(
                "tilt",
                str(folder / "static.csv"),
                "--columns",
                "x,y,z",
                "--calibration",
                str(folder / "cal.json"),
                "--sensor",
                "ADXL345",
                "--average",
                average,
                "--out",
                str(out),
                "--force",
                "--json",
            )  # fmt: skip
        )
        import pyarrow.parquet as pq

        table = pq.read_table(out).to_pydict()
        for name, true in (("pitch", PITCH_DEG), ("roll", ROLL_DEG)):
            angle = np.asarray(table[f"{name}_deg"])
            scatter = float(np.sqrt(np.mean(np.diff(angle) ** 2) / 2.0))
            s = summary[name]
            print(
                f"{average:>6s} {summary['rows']:6d} {name:>6s} {s['mean_sigma_deg']:9.5f} "
                f"{s['mean_noise_sigma_deg']:9.5f} {scatter:9.5f} "
                f"{s['mean_sigma_deg'] / scatter:6.3f} {s['mean_deg'] - true:+9.5f}"
            )


def allan_minimum() -> None:
    """White noise, flicker and random walk (ND 100 ug/rtHz, B 10 ug, K 5 ug/rts) at 10 Hz
    for 8 h: the predicted sigma and the observed scatter against the averaging time."""
    from inclino.angles import tilt_recording
    from inclino.noise.allan import simulate_noise
    from inclino.noise.characterize import AllanModel, averaging_curve
    from inclino.sensor import SensorModel

    rate, nd, b, k = 10.0, 100e-6, 10e-6, 5e-6
    model = SensorModel(
        noise_density_g_per_rthz=nd,
        bandwidth_hz=rate / 2.0,
        enbw_factor=1.0,
        bias_instability_g=b,
        random_walk_g_per_rts=k,
    )
    n = int(rate * 3600 * 8)
    noise = np.stack(
        [
            simulate_noise(
                n, rate, noise_density_per_rthz=nd, bias_instability=b, random_walk_per_rts=k, rng=s
            )
            for s in (11, 12, 13)
        ],
        axis=1,
    )
    th, ga = np.deg2rad(PITCH_DEG), np.deg2rad(ROLL_DEG)
    a = gravity_body(th, ga) + noise
    curve = averaging_curve(AllanModel.from_sensor(model), [1.0], pitch_rad=th, roll_rad=ga)
    print(f"Allan minimum of pitch at tau* = {curve.optimal_tau_s[0]:.1f} s")
    print(f"{'tau (s)':>8s} {'windows':>8s} {'sigma':>9s} {'scatter':>9s} {'ratio':>6s}  (arcsec)")
    for tau in (1.0, 3.0, 10.0, 30.0, 100.0, 300.0):
        rows = tilt_recording(a, rate_hz=rate, average_s=tau, sensor=model)
        full = rows.n_samples == int(round(tau * rate))
        sigma = float(np.mean(rows.pitch_sigma_deg[full])) * 3600.0
        scatter = float(np.sqrt(np.mean(np.diff(rows.pitch_deg[full]) ** 2) / 2.0)) * 3600.0
        print(f"{tau:8g} {int(full.sum()):8d} {sigma:9.3f} {scatter:9.3f} {sigma / scatter:6.3f}")


if __name__ == "__main__":
    main()
    print()
    allan_minimum()
