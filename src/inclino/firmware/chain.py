"""The chain of Fig. 1 simulated end to end, with the real C core in the middle.

accelerometer + A/D (:class:`inclino.sensor.SensorModel`, raw counts) -> MCU (the C core of
``firmware/``, loaded through ctypes: block mean and covariance, calibration, tilt, live
sigma, frames) -> output interface (the bytes of the frames) -> host
(:class:`inclino.firmware.frame.FrameDecoder`) -> decoded angle errors, compared with the error model
(:func:`inclino.design.propagation.propagate` on the block mean's error).

Three parts:

- :class:`FirmwareCore`: the shared library (``libinclino.so``) with a ctypes mirror of its
  structs, checked against the sizes the library reports;
- :class:`FirmwareConfig` and :func:`reference_blocks`: the core's configuration, and the same
  block computation in float64 numpy (the reference the C core is checked against);
- :func:`simulate_chain`: the whole chain over a set of attitudes, returning a
  :class:`ChainResult`.

The library is found through the environment variable ``INCLINO_FIRMWARE_LIB`` (a file),
else in ``build/firmware`` under the repository root (``make test-firmware`` builds it);
:func:`build_firmware` runs CMake to build it.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.propagation import TiltErrorStats, propagate
from ..flags import TiltFlag
from ..random import RngLike, as_generator
from ..tilt import PitchFormula, gravity_body, pitch_derivatives, roll_derivatives, tilt, wrap_angle
from .frame import FRAME_SIZE, DecoderStats, Frame, FrameDecoder
from .header import FirmwareCalibration

__all__ = [
    "LIBRARY_ENV",
    "BlockMeanError",
    "BlockResults",
    "ChainResult",
    "FirmwareConfig",
    "FirmwareCore",
    "FirmwareNotBuilt",
    "build_firmware",
    "default_library_path",
    "reference_blocks",
    "simulate_chain",
]

#: Environment variable naming the built shared library.
LIBRARY_ENV = "INCLINO_FIRMWARE_LIB"
_REPO_ROOT = Path(__file__).resolve().parents[3]
_PITCH_CODE = {"atan2": 0, "asin": 1}

Array = NDArray[np.float64]


class FirmwareNotBuilt(RuntimeError):
    """The shared library of the C core was not found (build it with ``make test-firmware``)."""


# ------------------------------------------------------------------------ ctypes mirror
_f3 = ctypes.c_float * 3


class _Adc(ctypes.Structure):
    _fields_ = [
        ("zero_g_counts", _f3),
        ("sensitivity_counts_per_g", _f3),
        ("min_counts", ctypes.c_int32),
        ("max_counts", ctypes.c_int32),
    ]


class _Cal(ctypes.Structure):
    _fields_ = [("bias_g", _f3), ("matrix", ctypes.c_float * 9)]


class _Config(ctypes.Structure):
    _fields_ = [
        ("adc", _Adc),
        ("cal", _Cal),
        ("block_size", ctypes.c_uint32),
        ("pitch_formula", ctypes.c_int),
        ("gravity_g", ctypes.c_float),
    ]


class _Welford(ctypes.Structure):
    _fields_ = [("n", ctypes.c_uint32), ("mean", _f3), ("m2", ctypes.c_float * 6)]


class _Pipeline(ctypes.Structure):
    _fields_ = [
        ("acc", _Welford),
        ("sum_dev_counts", ctypes.c_int64 * 3),
        ("origin_counts", ctypes.c_int32 * 3),
        ("flags", ctypes.c_uint8),
        ("seq", ctypes.c_uint16),
        ("block_start_us", ctypes.c_uint32),
    ]


class _Tilt(ctypes.Structure):
    _fields_ = [
        ("pitch_rad", ctypes.c_float),
        ("roll_rad", ctypes.c_float),
        ("flags", ctypes.c_uint8),
    ]


class _Frame(ctypes.Structure):
    _fields_ = [
        ("seq", ctypes.c_uint16),
        ("timestamp_us", ctypes.c_uint32),
        ("pitch_deg", ctypes.c_float),
        ("roll_deg", ctypes.c_float),
        ("sigma_pitch_deg", ctypes.c_float),
        ("sigma_roll_deg", ctypes.c_float),
        ("flags", ctypes.c_uint8),
        ("n_samples", ctypes.c_uint16),
    ]


class _Block(ctypes.Structure):
    _fields_ = [
        ("mean_g", _f3),
        ("cov_g2", ctypes.c_float * 9),
        ("tilt", _Tilt),
        ("sigma_pitch_rad", ctypes.c_float),
        ("sigma_roll_rad", ctypes.c_float),
        ("frame", _Frame),
    ]


#: The fields of inclino_block_t that the binding reads, at the offsets of the ctypes mirror.
_BLOCK_DTYPE = np.dtype(
    {
        "names": ["mean_g", "pitch_rad", "roll_rad", "flags", "sigma_pitch_rad", "sigma_roll_rad"],
        "formats": [("f4", (3,)), "f4", "f4", "u1", "f4", "f4"],  # native, as ctypes
        "offsets": [
            _Block.mean_g.offset,
            _Block.tilt.offset + _Tilt.pitch_rad.offset,
            _Block.tilt.offset + _Tilt.roll_rad.offset,
            _Block.tilt.offset + _Tilt.flags.offset,
            _Block.sigma_pitch_rad.offset,
            _Block.sigma_roll_rad.offset,
        ],
        "itemsize": ctypes.sizeof(_Block),
    }
)


def default_library_path() -> Path:
    """``$INCLINO_FIRMWARE_LIB`` if set, else ``build/firmware/libinclino.so`` in the repo."""
    env = os.environ.get(LIBRARY_ENV)
    if env:
        return Path(env)
    return _REPO_ROOT / "build" / "firmware" / "libinclino.so"


def build_firmware(
    build_dir: str | Path | None = None, *, source_dir: str | Path | None = None
) -> Path:
    """Configure and build the C core with CMake; return the shared library's path.

    Raises
    ------
    FirmwareNotBuilt
        When cmake is not installed or the build fails (the message has the tool's output).
    """
    if shutil.which("cmake") is None:
        raise FirmwareNotBuilt("cmake is not installed: cannot build the firmware core")
    src = Path(source_dir) if source_dir is not None else _REPO_ROOT / "firmware"
    build = Path(build_dir) if build_dir is not None else _REPO_ROOT / "build" / "firmware"
    for cmd in (
        ["cmake", "-S", str(src), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"],
        ["cmake", "--build", str(build), "--target", "inclino_shared"],
    ):
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise FirmwareNotBuilt(f"{' '.join(cmd[:2])} failed:\n{proc.stdout}{proc.stderr}")
    return build / "libinclino.so"


# ------------------------------------------------------------------------ configuration
@dataclass(frozen=True)
class FirmwareConfig:
    """What the MCU is configured with (``inclino_config_t``).

    Parameters
    ----------
    zero_g_counts : ndarray, shape (3,), counts
        Code of 0 g on each axis.
    sensitivity_counts_per_g : ndarray, shape (3,), counts / g_n
    min_counts, max_counts : int
        The converter's code range; a sample at either end sets ``SATURATED``.
    calibration : FirmwareCalibration
        a_cal = M (a_raw - b), g_n.
    block_size : int
        Samples averaged per frame, N.
    pitch_formula : {"atan2", "asin"}
    gravity_g : float
        Nominal g (g_n) of the asin formula.
    """

    zero_g_counts: Array
    sensitivity_counts_per_g: Array
    min_counts: int = -(2**15)
    max_counts: int = 2**15 - 1
    calibration: FirmwareCalibration = field(default_factory=FirmwareCalibration.identity)
    block_size: int = 16
    pitch_formula: PitchFormula = "atan2"
    gravity_g: float = 1.0

    def __post_init__(self) -> None:
        z = np.broadcast_to(np.asarray(self.zero_g_counts, dtype=np.float32), (3,)).copy()
        s = np.broadcast_to(
            np.asarray(self.sensitivity_counts_per_g, dtype=np.float32), (3,)
        ).copy()
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(s)) and np.all(s != 0)):
            raise ValueError("zero-g offsets must be finite and sensitivities finite and != 0")
        if not 1 <= self.block_size < 2**31:
            raise ValueError(f"block_size must be >= 1, got {self.block_size}")
        if self.pitch_formula not in _PITCH_CODE:
            raise ValueError(f"unknown pitch formula {self.pitch_formula!r}")
        if not self.min_counts < self.max_counts:
            raise ValueError("min_counts must be below max_counts")
        z.setflags(write=False)
        s.setflags(write=False)
        object.__setattr__(self, "zero_g_counts", z)
        object.__setattr__(self, "sensitivity_counts_per_g", s)
        object.__setattr__(self, "gravity_g", float(np.float32(self.gravity_g)))

    @classmethod
    def from_quantizer(cls, quantizer: Any, **kwargs: Any) -> FirmwareConfig:
        """From an :class:`inclino.sensor.Quantizer`: to_g(k) = origin + step k, so the
        sensitivity is 1 / step and the zero-g code -origin / step."""
        step, origin = float(quantizer.step_g), float(quantizer.origin_g)
        return cls(
            zero_g_counts=np.full(3, -origin / step),
            sensitivity_counts_per_g=np.full(3, 1.0 / step),
            min_counts=int(quantizer.code_min),
            max_counts=int(quantizer.code_max),
            **kwargs,
        )

    def _c(self) -> _Config:
        c = _Config()
        c.adc.zero_g_counts[:] = [float(x) for x in self.zero_g_counts]
        c.adc.sensitivity_counts_per_g[:] = [float(x) for x in self.sensitivity_counts_per_g]
        c.adc.min_counts, c.adc.max_counts = self.min_counts, self.max_counts
        c.cal.bias_g[:] = [float(x) for x in self.calibration.bias_g]
        c.cal.matrix[:] = [float(x) for x in self.calibration.matrix.ravel()]
        c.block_size = self.block_size
        c.pitch_formula = _PITCH_CODE[self.pitch_formula]
        c.gravity_g = self.gravity_g
        return c


@dataclass(frozen=True)
class BlockResults:
    """Per-block outputs, shape (B,) or (B, 3): the C core's or the float64 reference's.

    Attributes
    ----------
    mean_g : (B, 3), g_n
        Calibrated block mean.
    pitch_rad, roll_rad, sigma_pitch_rad, sigma_roll_rad : (B,), rad
    flags : (B,) uint8
    """

    mean_g: Array
    pitch_rad: Array
    roll_rad: Array
    sigma_pitch_rad: Array
    sigma_roll_rad: Array
    flags: NDArray[np.uint8]


def reference_blocks(config: FirmwareConfig, counts: ArrayLike) -> BlockResults:
    """The C core's block computation in float64 (the reference of the shared vectors).

    mean counts c_bar; a = M ((c_bar - z) / s - b); Sigma_a = A C A^T / N with C the sample
    covariance of the counts (N - 1), A = M diag(1 / s); sigma = sqrt(J Sigma_a J^T), J the
    gradient of :mod:`inclino.tilt` at a; flags of :func:`inclino.tilt.tilt` plus
    ``SATURATED`` when a count reached min_counts or max_counts.

    Parameters
    ----------
    config : FirmwareConfig
    counts : array_like of int, shape (B, N, 3)

    Returns
    -------
    BlockResults
    """
    c = np.asarray(counts, dtype=np.float64)
    if c.ndim != 3 or c.shape[-1] != 3:
        raise ValueError(f"counts must have shape (blocks, N, 3), got {c.shape}")
    n = c.shape[1]
    z = config.zero_g_counts.astype(np.float64)
    s = config.sensitivity_counts_per_g.astype(np.float64)
    m = config.calibration.matrix.astype(np.float64)
    raw_g = (c.mean(axis=1) - z) / s
    mean_g = config.calibration.apply(raw_g)
    t = tilt(mean_g, pitch_formula=config.pitch_formula, g=config.gravity_g)
    flags = t.flags.copy()
    sat = np.any((c <= config.min_counts) | (c >= config.max_counts), axis=(1, 2))
    flags[sat] |= np.uint8(TiltFlag.SATURATED)
    if n >= 2:
        d = c - c.mean(axis=1, keepdims=True)
        cov_c = np.einsum("bni,bnj->bij", d, d) / (n - 1)
        a_mat = m / s[None, :]
        cov_g = a_mat @ cov_c @ a_mat.T / n
        with np.errstate(invalid="ignore", divide="ignore"):
            _, jp, _ = pitch_derivatives(mean_g, formula=config.pitch_formula, g=config.gravity_g)
            _, jr, _ = roll_derivatives(mean_g)
            sp = np.sqrt(np.einsum("bi,bij,bj->b", jp, cov_g, jp))
            sr = np.sqrt(np.einsum("bi,bij,bj->b", jr, cov_g, jr))
    else:
        sp = sr = np.full(c.shape[0], np.nan)
    return BlockResults(
        mean_g,
        np.asarray(t.pitch, dtype=np.float64),
        np.asarray(t.roll, dtype=np.float64),
        sp,
        sr,
        flags,
    )


# ------------------------------------------------------------------------ the library
class FirmwareCore:
    """The C core loaded through ctypes.

    Parameters
    ----------
    path : str or Path, optional
        The shared library; default :func:`default_library_path`.

    Raises
    ------
    FirmwareNotBuilt
        When the file does not exist.
    RuntimeError
        When the library's struct sizes differ from this binding's (a stale build).
    """

    def __init__(self, path: str | Path | None = None) -> None:
        p = Path(path) if path is not None else default_library_path()
        if not p.is_file():
            raise FirmwareNotBuilt(
                f"firmware library {p} not found: run `make test-firmware` or set {LIBRARY_ENV}"
            )
        self.path = p
        lib = ctypes.CDLL(str(p))
        for name in ("config", "pipeline", "block"):
            fn = getattr(lib, f"inclino_sizeof_{name}")
            fn.restype = ctypes.c_size_t
        sizes = {"config": _Config, "pipeline": _Pipeline, "block": _Block}
        for name, cls in sizes.items():
            got = getattr(lib, f"inclino_sizeof_{name}")()
            if got != ctypes.sizeof(cls):
                raise RuntimeError(
                    f"{p}: sizeof(inclino_{name}_t) is {got}, the binding "
                    f"expects {ctypes.sizeof(cls)}: rebuild the library"
                )
        P, U8, F = ctypes.POINTER, ctypes.c_uint8, ctypes.c_float
        lib.inclino_tilt_batch.argtypes = [
            P(F),
            ctypes.c_uint32,
            ctypes.c_int,
            F,
            P(F),
            P(F),
            P(U8),
        ]
        lib.inclino_tilt_batch.restype = None
        lib.inclino_pipeline_reset.argtypes = [P(_Pipeline)]
        lib.inclino_pipeline_run.argtypes = [
            P(_Pipeline),
            P(_Config),
            P(ctypes.c_int32),
            P(ctypes.c_uint32),
            ctypes.c_uint32,
            P(U8),
            ctypes.c_size_t,
            P(_Block),
        ]
        lib.inclino_pipeline_run.restype = ctypes.c_int32
        lib.inclino_frame_encode.argtypes = [P(_Frame), P(U8), ctypes.c_size_t]
        lib.inclino_frame_encode.restype = ctypes.c_size_t
        lib.inclino_frame_encode_ascii.argtypes = [P(_Frame), ctypes.c_char_p, ctypes.c_size_t]
        lib.inclino_frame_encode_ascii.restype = ctypes.c_size_t
        lib.inclino_cal_load_blob.argtypes = [P(_Cal), ctypes.c_char_p, ctypes.c_size_t]
        lib.inclino_cal_load_blob.restype = ctypes.c_int
        self._lib = lib

    def tilt(
        self, accel_g: ArrayLike, *, pitch_formula: PitchFormula = "atan2", g: float = 1.0
    ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.uint8]]:
        """``inclino_tilt`` over (..., 3) float32 vectors: pitch, roll (rad, float32), flags."""
        a = np.ascontiguousarray(np.asarray(accel_g, dtype=np.float32))
        shape = a.shape[:-1]
        flat = a.reshape(-1, 3)
        n = flat.shape[0]
        pitch = np.empty(n, np.float32)
        roll = np.empty(n, np.float32)
        flags = np.empty(n, np.uint8)
        fp = ctypes.POINTER(ctypes.c_float)
        self._lib.inclino_tilt_batch(
            flat.ctypes.data_as(fp),
            n,
            _PITCH_CODE[pitch_formula],
            float(np.float32(g)),
            pitch.ctypes.data_as(fp),
            roll.ctypes.data_as(fp),
            flags.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)),
        )
        return pitch.reshape(shape), roll.reshape(shape), flags.reshape(shape)

    def run(
        self,
        config: FirmwareConfig,
        counts: ArrayLike,
        timestamps_us: ArrayLike | None = None,
        *,
        first_seq: int = 0,
    ) -> tuple[bytes, BlockResults]:
        """Push samples through ``inclino_pipeline_run`` from a reset pipeline.

        Parameters
        ----------
        config : FirmwareConfig
        counts : array_like of int, shape (n, 3)
        timestamps_us : array_like of int, shape (n,), optional (default 0, 1, 2, ... ms)
        first_seq : int
            Sequence number of the first frame.

        Returns
        -------
        frames : bytes
            The binary frames, back to back (n // block_size of them).
        blocks : BlockResults
            What the core computed per block (float32 values as float64 arrays).
        """
        c = np.ascontiguousarray(np.asarray(counts, dtype=np.int32).reshape(-1, 3))
        n = c.shape[0]
        if timestamps_us is None:
            ts = np.arange(n, dtype=np.uint32) * np.uint32(1000)
        else:
            ts = np.ascontiguousarray(np.asarray(timestamps_us, dtype=np.uint32).reshape(n))
        n_blocks = n // config.block_size
        out = (ctypes.c_uint8 * max(1, n_blocks * FRAME_SIZE))()
        blocks = (_Block * max(1, n_blocks))()
        state = _Pipeline()
        self._lib.inclino_pipeline_reset(ctypes.byref(state))
        state.seq = first_seq
        cfg = config._c()
        got = self._lib.inclino_pipeline_run(
            ctypes.byref(state),
            ctypes.byref(cfg),
            c.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
            ts.ctypes.data_as(ctypes.POINTER(ctypes.c_uint32)),
            n,
            out,
            len(out),
            blocks,
        )
        if got < 0:
            raise RuntimeError(f"inclino_pipeline_run failed with status {got}")
        view = np.frombuffer(blocks, dtype=_BLOCK_DTYPE, count=got)
        res = BlockResults(
            mean_g=view["mean_g"].astype(np.float64),
            pitch_rad=view["pitch_rad"].astype(np.float64),
            roll_rad=view["roll_rad"].astype(np.float64),
            sigma_pitch_rad=view["sigma_pitch_rad"].astype(np.float64),
            sigma_roll_rad=view["sigma_roll_rad"].astype(np.float64),
            flags=view["flags"].copy(),
        )
        return bytes(out)[: got * FRAME_SIZE], res

    @staticmethod
    def _frame(frame: Frame) -> _Frame:
        f = _Frame()
        f.seq, f.timestamp_us, f.flags, f.n_samples = (
            frame.seq,
            frame.timestamp_us,
            frame.flags,
            frame.n_samples,
        )
        f.pitch_deg, f.roll_deg = frame.pitch_deg, frame.roll_deg
        f.sigma_pitch_deg, f.sigma_roll_deg = frame.sigma_pitch_deg, frame.sigma_roll_deg
        return f

    def encode_frame(self, frame: Frame) -> bytes:
        """``inclino_frame_encode`` of ``frame``."""
        out = (ctypes.c_uint8 * FRAME_SIZE)()
        n = self._lib.inclino_frame_encode(ctypes.byref(self._frame(frame)), out, FRAME_SIZE)
        return bytes(out)[:n]

    def encode_ascii(self, frame: Frame) -> bytes:
        """``inclino_frame_encode_ascii`` of ``frame``."""
        buf = ctypes.create_string_buffer(96)
        n = self._lib.inclino_frame_encode_ascii(ctypes.byref(self._frame(frame)), buf, 96)
        return buf.raw[:n]

    def load_blob(self, blob: bytes) -> tuple[int, FirmwareCalibration | None]:
        """``inclino_cal_load_blob``: its status and, when 0, the calibration it loaded."""
        cal = _Cal()
        status = int(self._lib.inclino_cal_load_blob(ctypes.byref(cal), blob, len(blob)))
        if status != 0:
            return status, None
        return status, FirmwareCalibration(
            np.array(cal.bias_g[:]), np.array(cal.matrix[:]).reshape(3, 3), "C core"
        )


# ------------------------------------------------------------------------ the chain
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

    # the MCU: one continuous stream of frames over all attitudes
    stream = bytearray()
    t0 = 0
    for i in range(k):  # one call into the core per attitude
        ts = (t0 + np.arange(n, dtype=np.int64) * sample_period_us) % (1 << 32)
        frames, _ = core.run(cfg, counts[i], ts, first_seq=(i * n_blocks) % (1 << 16))
        stream += frames
        t0 += n * sample_period_us

    # the host
    dec = FrameDecoder()
    decoded = dec.feed(bytes(stream)) + dec.finish()
    if len(decoded) != k * n_blocks:
        raise RuntimeError(f"decoded {len(decoded)} frames of {k * n_blocks} sent")
    fields = np.array(
        [[f.pitch_deg, f.roll_deg, f.sigma_pitch_deg, f.sigma_roll_deg] for f in decoded],
        dtype=np.float64,
    ).reshape(k, n_blocks, 4)
    flags = np.array([f.flags for f in decoded], dtype=np.uint8).reshape(k, n_blocks)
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
        stream=bytes(stream),
    )
