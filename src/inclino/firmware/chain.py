"""The chain of Fig. 1 simulated end to end, with the real C core in the middle.

accelerometer + A/D (:class:`inclino.sensor.SensorModel`, raw counts) -> MCU (the C core of
``firmware/``, loaded through ctypes, :class:`inclino.firmware.binding.FirmwareCore`: block
mean and covariance, calibration, tilt, live sigma, frames) -> output interface (the bytes of
the frames) -> host (:class:`inclino.firmware.frame.FrameDecoder`) -> decoded angle errors,
compared with the error model (:func:`inclino.design.propagation.propagate` on the block
mean's error, :class:`BlockMeanError`).

:func:`simulate_chain` runs the whole chain over a set of attitudes and returns a
:class:`ChainResult`. The core's configuration and its float64 reference are in
:mod:`inclino.firmware.blocks`; where the library comes from, in :mod:`inclino.firmware.build`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.propagation import TiltErrorStats, propagate
from ..random import RngLike, as_generator
from ..tilt import PitchFormula, gravity_body, wrap_angle
from .binding import FirmwareCore
from .blocks import FirmwareConfig
from .frame import DecoderStats, FrameDecoder
from .header import FirmwareCalibration

__all__ = ["BlockMeanError", "ChainResult", "simulate_chain"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BlockMeanError:
    """The error of the calibrated mean of N samples, as an :class:`AccelErrorSource`.

    mean_reading(a) = M (E[reading(a)] - b); noise_covariance(a) = M Sigma(a) M^T / N, with
    E and Sigma the sensor's (independent samples: white noise only).
    """

    sensor: Any
    calibration: FirmwareCalibration
    block_size: int

    def mean_reading(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.calibration.apply(self.sensor.mean_reading(accel_true_g))

    def noise_covariance(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]:
        m = self.calibration.matrix.astype(np.float64)
        cov = np.asarray(self.sensor.noise_covariance(accel_true_g), dtype=np.float64)
        return m @ cov @ m.T / self.block_size

    def sample(self, accel_true_g: NDArray[np.float64], rng: RngLike = None) -> NDArray[np.float64]:
        gen = as_generator(rng)
        a = np.asarray(accel_true_g, dtype=np.float64)
        cov = np.broadcast_to(self.noise_covariance(a), a.shape + (3,))
        w, v = np.linalg.eigh(cov)
        z = gen.standard_normal(a.shape)
        noise = np.einsum("...ij,...j->...i", v * np.sqrt(np.clip(w, 0, None))[..., None, :], z)
        return np.asarray(self.mean_reading(a) + noise, dtype=np.float64)


@dataclass(frozen=True)
class ChainResult:
    """The chain over K attitudes, B blocks of N samples each; angles rad.

    Attributes
    ----------
    pitch_true_rad, roll_true_rad : (K,)
    pitch_rad, roll_rad : (K, B)
        Decoded from the frames (float32 degrees on the wire, here rad).
    sigma_pitch_rad, sigma_roll_rad : (K, B)
        The live estimates in the frames.
    flags : (K, B) uint8
    predicted : TiltErrorStats
        The error model for one block mean (:func:`inclino.design.propagation.propagate`,
        method ``"exact"``), shape (K,).
    block_size : int
    decoder : DecoderStats
        Counters of the host decoder over the whole stream.
    stream : bytes
        Every frame as sent, back to back.
    """

    pitch_true_rad: Array
    roll_true_rad: Array
    pitch_rad: Array
    roll_rad: Array
    sigma_pitch_rad: Array
    sigma_roll_rad: Array
    flags: NDArray[np.uint8]
    predicted: TiltErrorStats
    block_size: int
    decoder: DecoderStats
    stream: bytes = field(repr=False)

    @property
    def pitch_error_rad(self) -> Array:
        """Decoded - true pitch (K, B)."""
        return self.pitch_rad - self.pitch_true_rad[:, None]

    @property
    def roll_error_rad(self) -> Array:
        """Decoded - true roll (K, B), wrapped into [-pi, pi)."""
        return wrap_angle(self.roll_rad - self.roll_true_rad[:, None])


def simulate_chain(
    pitch_rad: ArrayLike,
    roll_rad: ArrayLike,
    sensor: Any,
    *,
    block_size: int = 16,
    n_blocks: int = 200,
    calibration: FirmwareCalibration | None = None,
    pitch_formula: PitchFormula = "atan2",
    core: FirmwareCore | None = None,
    sample_period_us: int = 1000,
    rng: RngLike = None,
) -> ChainResult:
    """Simulate Fig. 1: sensor and A/D -> C core -> frames -> decoder, at K attitudes.

    Parameters
    ----------
    pitch_rad, roll_rad : array_like, shape (K,), rad
        True attitudes.
    sensor : inclino.sensor.SensorModel
        With a quantiser (an A/D converter or a digital output word): its ``measure``
        gives the raw counts, its ``mean_reading`` / ``noise_covariance`` the error model.
        Only white noise is modelled per block (the noise of successive samples is taken
        as independent).
    block_size : int
        Samples N averaged into each frame.
    n_blocks : int
        Frames per attitude.
    calibration : FirmwareCalibration, optional
        Loaded into the core (default identity).
    pitch_formula : {"atan2", "asin"}
    core : FirmwareCore, optional
        Default: the library at :func:`default_library_path`.
    sample_period_us : int
        Time between samples (timestamps of the frames).
    rng : numpy.random.Generator, int or None

    Returns
    -------
    ChainResult
        The predicted block-mean error: bias f(M (E[reading] - b)) - f(a) propagated
        exactly, noise covariance M Sigma M^T / N to second order.
    """
    quantizer = sensor.quantizer
    if quantizer is None:
        raise ValueError(
            "the sensor model has no quantiser (A/D converter or output word): "
            "the firmware core needs raw counts"
        )
    core = core if core is not None else FirmwareCore()
    cal = calibration if calibration is not None else FirmwareCalibration.identity()
    cfg = FirmwareConfig.from_quantizer(
        quantizer, calibration=cal, block_size=block_size, pitch_formula=pitch_formula
    )
    gen = as_generator(rng)
    pitch = np.atleast_1d(np.asarray(pitch_rad, dtype=np.float64))
    roll = np.atleast_1d(np.asarray(roll_rad, dtype=np.float64))
    pitch, roll = np.broadcast_arrays(pitch, roll)
    k = pitch.size
    a_true = gravity_body(pitch, roll)  # (K, 3)
    n = n_blocks * block_size
    samples = np.broadcast_to(a_true[:, None, :], (k, n, 3))
    counts = np.asarray(sensor.measure(samples, rng=gen).counts, dtype=np.int64)

    stream = _mcu_stream(core, cfg, counts, n_blocks, sample_period_us)
    dec, fields, flags = _decode(stream, k, n_blocks)
    rad = np.deg2rad(fields)

    # the error model of one block mean
    predicted = propagate(
        pitch,
        roll,
        BlockMeanError(sensor, cal, block_size),
        method="exact",
        pitch_formula=pitch_formula,
    )
    return ChainResult(
        pitch_true_rad=pitch,
        roll_true_rad=roll,
        pitch_rad=rad[..., 0],
        roll_rad=rad[..., 1],
        sigma_pitch_rad=rad[..., 2],
        sigma_roll_rad=rad[..., 3],
        flags=flags,
        predicted=predicted,
        block_size=block_size,
        decoder=dec.stats,
        stream=stream,
    )


def _mcu_stream(
    core: FirmwareCore,
    cfg: FirmwareConfig,
    counts: NDArray[np.int64],
    n_blocks: int,
    sample_period_us: int,
) -> bytes:
    """The MCU: the counts of K attitudes (K, n, 3) through the core, one continuous stream
    of frames (timestamps and sequence numbers running on across attitudes)."""
    k, n = counts.shape[0], counts.shape[1]
    stream = bytearray()
    t0 = 0
    for i in range(k):  # one call into the core per attitude
        ts = (t0 + np.arange(n, dtype=np.int64) * sample_period_us) % (1 << 32)
        frames, _ = core.run(cfg, counts[i], ts, first_seq=(i * n_blocks) % (1 << 16))
        stream += frames
        t0 += n * sample_period_us
    return bytes(stream)


def _decode(stream: bytes, k: int, n_blocks: int) -> tuple[FrameDecoder, Array, NDArray[np.uint8]]:
    """The host: the decoder over the stream, its frames' pitch, roll and sigmas (deg,
    (K, B, 4)) and flags (K, B)."""
    dec = FrameDecoder()
    decoded = dec.feed(stream) + dec.finish()
    if len(decoded) != k * n_blocks:
        raise RuntimeError(f"decoded {len(decoded)} frames of {k * n_blocks} sent")
    fields = np.array(
        [[f.pitch_deg, f.roll_deg, f.sigma_pitch_deg, f.sigma_roll_deg] for f in decoded],
        dtype=np.float64,
    ).reshape(k, n_blocks, 4)
    flags = np.array([f.flags for f in decoded], dtype=np.uint8).reshape(k, n_blocks)
    return dec, fields, flags
