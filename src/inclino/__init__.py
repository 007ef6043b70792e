"""inclino: the open toolkit for accelerometer-based inclinometers.

Conventions (written once; docs/conventions.md has the long form)
-----------------------------------------------------------------
Frames
    Navigation frame n = north-east-down (n, e, d); body frame b = the accelerometer
    triad's axes x_b, y_b, z_b. C_n^b = C1(roll) C2(pitch) C3(yaw) (Bai, Zhang, Liu 2013,
    Eq. 1): yaw phi about d, then pitch theta about y_b, then roll gamma about x_b.
Reading at rest
    a = C_n^b [0, 0, g]^T = g (-sin theta, cos theta sin gamma, cos theta cos gamma)
    (Eq. 2): level, an ideal sensor reads (0, 0, +1 g).
Angle ranges
    pitch theta in [-90, 90] deg; roll gamma over the full circle, (-180, 180] deg, by atan2
    (the paper's Eq. 4, atan(a_y / a_z), covers only half of it).
Units
    Radians and g_n = 9.80665 m/s^2 inside; degrees, m/s^2 and raw counts only at the
    boundary, through names that say so (``_deg``, ``_mps2``, ``_counts``). Local gravity
    is a parameter where it matters (``gravity_g``).
Error sign
    Angle error = measured - true. The paper's Eqs (5)-(8) carry the opposite sign; the
    ``"paper"`` propagation method reproduces them as printed and says so
    (``TiltErrorStats.paper_sign``).
"""

from __future__ import annotations

from .angles import TiltSummary, TiltTable, iter_tilt, tilt_recording
from .design.budget import Envelope, ErrorBudget, error_budget
from .design.propagation import METHODS, TiltErrorStats, propagate
from .design.selection import CalibrationPlan, CalibrationResiduals, requirements, select_parts
from .errors import InclinoError, InputError
from .firmware.frame import Frame, FrameDecoder, decode_stream, encode_ascii, encode_frame
from .flags import TiltFlag
from .io.recording import (
    Recording,
    iter_recording,
    read_recording,
    sample_rate_hz,
    write_recording,
)
from .noise.allan import AllanDeviation, overlapping_adev, simulate_noise
from .noise.characterize import (
    AllanModel,
    Characterization,
    averaging_curve,
    averaging_time_for,
    characterize,
)
from .sensor import SensorModel, load_sensor, save_sensor, sensor_from_part
from .sensor.catalog import Catalog, Figure, PartSpec, load_catalog
from .sensor.error_source import PAPER_BIAS_G, PAPER_NOISE_G, AccelErrorSource, GaussianAccelError
from .tilt import (
    TiltResult,
    dcm_nb,
    gravity_body,
    pitch_asin,
    pitch_atan2,
    pitch_derivatives,
    roll_atan2,
    roll_derivatives,
    roll_regularized,
    tilt,
)
from .units import G_N_MPS2

__version__ = "0.1.0"

__all__ = [
    "Recording",
    "iter_recording",
    "read_recording",
    "sample_rate_hz",
    "write_recording",
    "TiltSummary",
    "TiltTable",
    "iter_tilt",
    "tilt_recording",
    "AccelErrorSource",
    "Catalog",
    "Figure",
    "PartSpec",
    "G_N_MPS2",
    "GaussianAccelError",
    "InclinoError",
    "InputError",
    "METHODS",
    "PAPER_BIAS_G",
    "PAPER_NOISE_G",
    "TiltErrorStats",
    "TiltFlag",
    "TiltResult",
    "dcm_nb",
    "gravity_body",
    "load_catalog",
    "pitch_asin",
    "pitch_atan2",
    "pitch_derivatives",
    "propagate",
    "roll_atan2",
    "roll_derivatives",
    "roll_regularized",
    "tilt",
    "CalibrationPlan",
    "CalibrationResiduals",
    "Envelope",
    "ErrorBudget",
    "SensorModel",
    "error_budget",
    "load_sensor",
    "requirements",
    "save_sensor",
    "select_parts",
    "sensor_from_part",
    "Frame",
    "FrameDecoder",
    "decode_stream",
    "encode_ascii",
    "encode_frame",
    "AllanDeviation",
    "AllanModel",
    "Characterization",
    "averaging_curve",
    "averaging_time_for",
    "characterize",
    "overlapping_adev",
    "simulate_noise",
]
