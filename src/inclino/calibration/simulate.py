"""Simulated calibration recordings with a known sensor, for tests and examples.

The reading is the inverse of the calibration model (:mod:`inclino.calibration.result`):
a_raw = b(T) + M^-1 D(T)^-1 a_true + n, n ~ N(0, sigma^2 I), with a_true from paper Eq. 2
at each orientation. Between static positions the sensor turns from one orientation to the
next over ``move_s`` seconds while shaking (so that a static detector sees motion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..random import RngLike, as_generator
from .result import CalibrationResult
from .turntable import reference_accel

__all__ = ["SimulatedRecording", "random_orientations", "simulate_recording"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SimulatedRecording:
    """Columns of a simulated recording (all shape (N,) or (N, 3)).

    ``accel`` in the truth's ``unit_in``; ``static`` marks samples at rest; ``position`` is -1
    while moving, and ``ref_pitch_deg``/``ref_roll_deg`` are those of the position.
    """

    t: Array
    accel: Array
    accel_true: Array
    position: NDArray[np.int64]
    ref_pitch_deg: Array
    ref_roll_deg: Array
    temperature_c: Array | None
    static: NDArray[np.bool_]

    def columns(self, *, static_only: bool = False) -> dict[str, Array]:
        """Columns by the recording format's names (``t, ax, ay, az, ...``)."""
        sel = self.static if static_only else np.ones(self.t.shape, dtype=bool)
        cols: dict[str, Array] = {"t": self.t[sel]}
        if self.temperature_c is not None:
            cols["temperature_c"] = self.temperature_c[sel]
        cols["position"] = self.position[sel].astype(np.float64)
        cols["ref_pitch_deg"] = self.ref_pitch_deg[sel]
        cols["ref_roll_deg"] = self.ref_roll_deg[sel]
        for i, name in enumerate(("ax", "ay", "az")):
            cols[name] = self.accel[sel, i]
        return cols


def random_orientations(n: int, rng: RngLike = None) -> tuple[Array, Array]:
    """``n`` orientations uniform on the sphere of gravity directions: (pitch, roll) rad."""
    gen = as_generator(rng)
    d = gen.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pitch = np.arcsin(np.clip(-d[:, 0], -1, 1))
    roll = np.arctan2(d[:, 1], d[:, 2])
    return pitch, roll


def simulate_recording(
    truth: CalibrationResult,
    pitch_rad: ArrayLike,
    roll_rad: ArrayLike,
    *,
    noise_std: float,
    rate_hz: float = 100.0,
    static_s: float = 2.0,
    move_s: float = 1.0,
    init_static_s: float = 0.0,
    temperature_c: ArrayLike | None = None,
    shake: float = 0.05,
    rng: RngLike = None,
) -> SimulatedRecording:
    """A recording of static positions joined by motion, from a known calibration.

    Parameters
    ----------
    truth : CalibrationResult
        The sensor: its ``bias``, ``matrix`` (and ``temperature``) define the raw reading.
    pitch_rad, roll_rad : array_like, shape (P,), rad
        The static positions.
    noise_std : float, unit_in
        White noise of each raw reading.
    rate_hz, static_s, move_s : float
        Sampling rate (Hz); seconds at rest per position and in motion between positions.
    init_static_s : float, s
        Extra rest at the first position (the detector's initial static period).
    temperature_c : array_like, shape (P,), deg C, optional
        Temperature at each position (held while moving to the next).
    shake : float, in the unit of ``truth.gravity_out``
        Amplitude of the vibration while moving.
    rng : RngLike
    """
    gen = as_generator(rng)
    pitch = np.asarray(pitch_rad, dtype=np.float64).reshape(-1)
    roll = np.asarray(roll_rad, dtype=np.float64).reshape(-1)
    p = pitch.size
    n_static = int(round(static_s * rate_hz))
    n_move = int(round(move_s * rate_hz))
    n_first = n_static + int(round(init_static_s * rate_hz))
    seg = np.full(p, n_static)
    seg[0] = n_first
    lengths = np.stack([seg, np.full(p, n_move)], axis=1).reshape(-1)[:-1]
    kind = np.tile([1, 0], p)[:-1]  # 1 static, 0 moving
    owner = np.repeat(np.arange(p), 2)[:-1]
    sample_kind = np.repeat(kind, lengths).astype(bool)
    sample_pos = np.repeat(owner, lengths)
    n = int(lengths.sum())
    g = truth.gravity_out
    a_static = reference_accel(pitch, roll, g)  # (P, 3)
    a_true = a_static[sample_pos]
    # Motion: interpolate towards the next position and shake.
    start = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    frac = (np.arange(n) - np.repeat(start, lengths)) / np.maximum(np.repeat(lengths, lengths), 1)
    nxt = np.minimum(sample_pos + 1, p - 1)
    mv = ~sample_kind
    blend = (1 - frac[mv, None]) * a_static[sample_pos[mv]] + frac[mv, None] * a_static[nxt[mv]]
    blend *= g / np.maximum(np.linalg.norm(blend, axis=1, keepdims=True), 1e-12)
    phase = 2 * np.pi * 3.0 * np.arange(n)[mv, None] / rate_hz + np.array([0.0, 1.0, 2.0])
    a_true[mv] = blend + shake * np.sin(phase)
    temp = None
    if temperature_c is not None:
        temp = np.asarray(temperature_c, dtype=np.float64).reshape(-1)[sample_pos]
    raw = truth.raw_from_true(a_true, temp) + noise_std * gen.standard_normal((n, 3))
    position = np.where(sample_kind, sample_pos, -1).astype(np.int64)
    return SimulatedRecording(
        t=np.arange(n) / rate_hz,
        accel=raw,
        accel_true=a_true,
        position=position,
        ref_pitch_deg=np.degrees(pitch)[sample_pos],
        ref_roll_deg=np.degrees(roll)[sample_pos],
        temperature_c=temp,
        static=sample_kind,
    )
