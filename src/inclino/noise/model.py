"""The sensor model a characterisation gives: the fitted noise terms (and temperature
sensitivity) of a static recording put into a :class:`~inclino.sensor.SensorModel`, over a
catalog part's datasheet terms or an otherwise ideal sensor.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..sensor.model import SensorModel
from .fit import AXES

if TYPE_CHECKING:
    from .characterize import Characterization

__all__ = ["sensor_model_from_characterization"]


def sensor_model_from_characterization(
    char: Characterization, base: SensorModel | None = None, *, name: str | None = None
) -> SensorModel:
    """A :class:`inclino.sensor.SensorModel` with a characterisation's noise terms.

    Parameters
    ----------
    char : Characterization
        The fitted terms of a static recording.
    base : SensorModel or None
        A catalog part's model (datasheet terms: range, scale, misalignment, output
        word ...). Resolved terms replace its noise terms; a term the recording cannot
        tell keeps the part's value when the part has one, else takes the recording's
        upper bound (conservative). None: an otherwise ideal sensor.
    name : str or None
        The model's name (default: the base's, else "characterized").

    Returns
    -------
    SensorModel
        ``noise_density_g_per_rthz``, ``noise_rms_g`` (one sample, the Allan deviation
        at tau_0), ``bias_instability_g``, ``random_walk_g_per_rts``,
        ``bias_tc_g_per_c`` where the temperature varied, and ``notes`` saying where
        each came from. Without a base, ``bandwidth_hz`` is the effective one,
        (sigma_1 / ND)^2 / enbw_factor, so that the model's one-sample noise and its
        averaging agree with the recording.
    """
    model = base if base is not None else SensorModel(name=name or "characterized")
    notes = list(model.notes)
    changes: dict[str, Any] = {}
    fields_of = {
        "noise_density": "noise_density_g_per_rthz",
        "bias_instability": "bias_instability_g",
        "random_walk": "random_walk_g_per_rts",
    }
    for term_name, field_name in fields_of.items():
        values = np.zeros(3)
        part_values = getattr(model, field_name)
        how = []
        for i, est in enumerate(char.term(term_name)):
            if est.resolved:
                values[i] = est.value
                how.append(f"{AXES[i]} measured")
            elif part_values is not None and float(np.asarray(part_values)[i]) > 0.0:
                values[i] = float(np.asarray(part_values)[i])
                how.append(f"{AXES[i]} datasheet (recording cannot tell: <= {est.hi:.3g})")
            else:
                values[i] = est.hi
                how.append(f"{AXES[i]} upper bound (recording cannot tell)")
        changes[field_name] = values
        notes.append(f"{field_name}: " + ", ".join(how))
    sigma1 = np.array([a.sample_std_g for a in char.axes])
    if np.all(np.isfinite(sigma1)):
        changes["noise_rms_g"] = sigma1
        notes.append(f"noise_rms_g: Allan deviation at one sample ({1.0 / char.rate_hz:.4g} s)")
    if base is None or base.bandwidth_hz is None:
        nd = changes["noise_density_g_per_rthz"]
        if np.all(nd > 0) and np.all(np.isfinite(sigma1)):
            enbw = float(np.mean((sigma1 / nd) ** 2))
            changes["bandwidth_hz"] = enbw / model.enbw_factor
            notes.append(
                "bandwidth_hz: effective, (sigma_1 / ND)^2 / enbw_factor, from the recording"
            )
    temps = [a.temperature for a in char.axes]
    if all(t is not None for t in temps):
        changes["bias_tc_g_per_c"] = np.array([t.slope_g_per_c for t in temps])  # type: ignore[union-attr]
        changes["reference_temperature_c"] = float(temps[0].reference_c)  # type: ignore[union-attr]
        notes.append("bias_tc_g_per_c: least-squares slope over the recording's temperature span")
    notes.append(
        f"noise terms from a static recording: {char.source or 'readings'}, "
        f"{char.duration_s:.4g} s in {len(char.segment_lengths)} segment(s) at {char.rate_hz:g} Hz"
    )
    if name is not None:
        changes["name"] = name
    changes["notes"] = tuple(notes)
    return model.at(**changes)
