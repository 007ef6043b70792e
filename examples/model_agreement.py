"""Where the paper's first-order model holds: linear, exact and Monte Carlo side by side.

Run: ``.venv/bin/python examples/model_agreement.py`` (about 10 s on two cores).
Prints the mean and standard deviation of pitch error (measured - true, deg) for the paper's
sensor, N(0.012 g, 0.001 g) per axis, at roll 0, for both pitch formulas, and how many Monte
Carlo standard errors separate `exact` from the simulation.
"""

from __future__ import annotations

import numpy as np

import inclino

SAMPLES = 1_000_000


def main() -> None:
    error = inclino.GaussianAccelError.paper()
    pitch_deg = np.array([0.0, 60.0, 80.0])
    th = np.deg2rad(pitch_deg)
    d = np.rad2deg
    print(
        f"{'formula':7s} {'pitch':>5s}  {'linear':>8s} {'exact':>8s} {'MC':>8s} {'SE':>7s}"
        f"  {'sd lin':>7s} {'sd ex':>7s} {'sd MC':>7s}  {'z mean':>6s} {'z sd':>6s}"
    )
    for formula in ("asin", "atan2"):
        lin = inclino.propagate(th, 0.0, error, method="linear", pitch_formula=formula)
        ex = inclino.propagate(th, 0.0, error, method="exact", pitch_formula=formula)
        mc = inclino.propagate(
            th, 0.0, error, method="monte-carlo", pitch_formula=formula, samples=SAMPLES, rng=7
        )
        assert mc.pitch_mean_se_rad is not None and mc.pitch_std_se_rad is not None
        for i, p in enumerate(pitch_deg):
            z_mean = (ex.pitch_mean_rad[i] - mc.pitch_mean_rad[i]) / mc.pitch_mean_se_rad[i]
            z_std = (ex.pitch_std_rad[i] - mc.pitch_std_rad[i]) / mc.pitch_std_se_rad[i]
            print(
                f"{formula:7s} {p:5.0f}  {d(lin.pitch_mean_rad[i]):+8.4f} {d(ex.pitch_mean_rad[i]):+8.4f}"
                f" {d(mc.pitch_mean_rad[i]):+8.4f} {d(mc.pitch_mean_se_rad[i]):7.5f}"
                f"  {d(lin.pitch_std_rad[i]):7.4f} {d(ex.pitch_std_rad[i]):7.4f} {d(mc.pitch_std_rad[i]):7.4f}"
                f"  {z_mean:+6.2f} {z_std:+6.2f}"
            )


if __name__ == "__main__":
    main()
