"""Hit and false-alarm rates of ``inclino fleet`` on simulated fleets with known truth.

1. The issue's fleet (``--devices 20 --days 2 --rate 10``, seeds ``--seeds``): every run in
   step mode (each window against the one before) and against a baseline (the first
   ``--baseline-hours``), scored with :func:`inclino.fleet.score`: steps found, creeps
   found, faults flagged as sensor faults, false alarms.
2. A healthy fleet (``--healthy-devices`` x ``--healthy-days`` at ``--healthy-rate`` Hz):
   false alarms per device-year at k, counted, and the tail of the z of every window change
   beside the normal law's (the fraction beyond 3, 4 and 5), from which the rate at k = 5
   follows when too few device-years are simulated to count it.

Usage: ``python bench/fleet_detection.py [--quick] [--workers 2] [--out DIR]``; prints a
table and writes ``fleet-detection.json`` into ``--out`` (default a temporary folder).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def _normal_tail(k: float) -> float:
    return math.erfc(k / math.sqrt(2.0))


def _z_tail(out: Path, root: Path, truth: dict[str, Any]) -> dict[str, Any]:
    """z of every consecutive window change of the healthy devices."""
    import pyarrow.parquet as pq

    from inclino.angles import resolve_sensor
    from inclino.fleet.events import _Model

    zs = []
    for dev, info in truth["devices"].items():
        if info["kind"] != "healthy":
            continue
        t = pq.read_table(out / "tilt" / f"device={dev}" / "part-0.parquet").to_pydict()
        w = {k: np.asarray(v) for k, v in t.items()}
        a = np.stack([w["ax_g"], w["ay_g"], w["az_g"]], axis=1)
        model = _Model(
            resolve_sensor(root / dev / "sensor.toml", truth["rate_hz"]), truth["rate_hz"]
        )
        n = w["n_samples"].astype(float)
        z_p, z_r = model.z(
            a[:-1], a[1:], n[:-1], n[1:], np.diff(w["t"]), np.diff(w["temperature_c"])
        )
        zs += [z_p, z_r]
    z = np.concatenate(zs)
    return {
        "changes": int(z.size),
        "std": float(np.std(z)),
        **{
            f"beyond_{k}": {"observed": float(np.mean(np.abs(z) > k)), "normal": _normal_tail(k)}
            for k in (3, 4, 5)
        },
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    from inclino.fleet import find_devices, run_fleet, score, simulate_fleet

    work = Path(args.out or tempfile.mkdtemp(prefix="fleet-detection-"))
    work.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {"issue_fleet": [], "k": args.k}
    for seed in args.seeds:
        root = work / f"fleet-{seed}"
        shutil.rmtree(root, ignore_errors=True)
        simulate_fleet(root, devices=args.devices, days=args.days, rate_hz=args.rate, rng=seed)
        truth = json.loads((root / "truth.json").read_text())
        for mode, baseline in (("steps", None), ("baseline", (0.0, args.baseline_hours * 3600))):
            out = work / f"out-{seed}-{mode}"
            t0 = time.perf_counter()
            res = run_fleet(
                find_devices(root),
                out,
                k=args.k,
                baseline_s=baseline,
                workers=args.workers,
                progress=None,
                page=False,
            )
            sc = score(
                [e for d in res.devices for e in d.events],
                truth,
                average_s=60.0,
                after_s=None if baseline is None else baseline[1],
            )
            sc.pop("false_alarm_events")
            report["issue_fleet"].append(
                {"seed": seed, "mode": mode, "seconds": time.perf_counter() - t0, **sc}
            )
    root = work / "healthy"
    shutil.rmtree(root, ignore_errors=True)
    simulate_fleet(
        root,
        devices=args.healthy_devices,
        days=args.healthy_days,
        rate_hz=args.healthy_rate,
        steps=0,
        creeps=0,
        bias_jumps=0,
        stuck=0,
        rng=99,
    )
    truth = json.loads((root / "truth.json").read_text())
    healthy: dict[str, Any] = {}
    for mode, baseline in (("steps", None), ("baseline", (0.0, args.baseline_hours * 3600))):
        out = work / f"out-healthy-{mode}"
        res = run_fleet(
            find_devices(root),
            out,
            k=args.k,
            baseline_s=baseline,
            workers=args.workers,
            progress=None,
            page=False,
        )
        sc = score([e for d in res.devices for e in d.events], truth, average_s=60.0)
        healthy[mode] = {
            "device_years": sc["healthy_device_years"],
            "false_alarms": sc["false_alarms"],
            "per_device_year": sc["false_alarms_per_device_year"],
        }
        if mode == "steps":
            tail = _z_tail(out, root, truth)
            windows_per_year = 365.25 * 86400.0 / 60.0
            healthy["z_tail"] = tail
            healthy["normal_rate_at_k_per_device_year"] = (
                2 * windows_per_year * _normal_tail(args.k)
            )
    report["healthy"] = healthy
    return report


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small fleets (a smoke run)")
    ap.add_argument("--devices", type=int, default=20)
    ap.add_argument("--days", type=float, default=2.0)
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1])
    ap.add_argument("--baseline-hours", type=float, default=6.0)
    ap.add_argument("--healthy-devices", type=int, default=20)
    ap.add_argument("--healthy-days", type=float, default=20.0)
    ap.add_argument("--healthy-rate", type=float, default=1.0)
    ap.add_argument("--k", type=float, default=5.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if args.quick:
        args.devices, args.days, args.seeds = 10, 0.5, [0]
        args.healthy_devices, args.healthy_days = 4, 2.0
    rep = run(args)
    for r in rep["issue_fleet"]:
        print(
            f"seed {r['seed']} {r['mode']:8s}: steps {r['step']['found']}/{r['step']['devices']}"
            f", creeps {r['creep']['found']}/{r['creep']['devices']}, bias jumps "
            f"{r['bias_jump']['found']}/{r['bias_jump']['devices']}, stuck "
            f"{r['stuck']['found']}/{r['stuck']['devices']}, false alarms {r['false_alarms']} "
            f"on {r['healthy_devices']} healthy devices ({r['seconds']:.0f} s)"
        )
    for mode in ("steps", "baseline"):
        h = rep["healthy"][mode]
        print(
            f"healthy {mode:8s}: {h['false_alarms']} false alarms in {h['device_years']:.2f} "
            f"device-years"
        )
    tail = rep["healthy"]["z_tail"]
    print(
        f"z of {tail['changes']} healthy window changes: sd {tail['std']:.3f}; beyond 3: "
        f"{tail['beyond_3']['observed']:.2e} (normal {tail['beyond_3']['normal']:.2e}), beyond 4: "
        f"{tail['beyond_4']['observed']:.2e} (normal {tail['beyond_4']['normal']:.2e}); the normal "
        f"law gives {rep['healthy']['normal_rate_at_k_per_device_year']:.2f} false alarms per "
        f"device-year at k = {rep['k']:g} (steps)"
    )
    out = Path(args.out or tempfile.gettempdir()) / "fleet-detection.json"
    out.write_text(json.dumps(rep, indent=2) + "\n")
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
