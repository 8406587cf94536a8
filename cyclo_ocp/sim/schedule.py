"""Control schedules: problem-file keyframes turned into SI control histories u(t)."""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np

from ..vehicle.model import VehicleModel


class ScheduleError(ValueError):
    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


@dataclass
class ControlSchedule:
    """Piecewise-constant or piecewise-linear control history in SI units.

    ``times[j]`` / ``values[j]`` are the breakpoints of channel j; before its first
    breakpoint a channel holds its initial value.
    """

    times: list[np.ndarray]
    values: list[np.ndarray]
    interpolation: str

    def __call__(self, t: float) -> np.ndarray:
        return self.sample(np.atleast_1d(float(t)))[:, 0]

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Controls at times ``t`` (array), shape (n_controls, len(t))."""
        t = np.asarray(t, dtype=float)
        out = np.empty((len(self.times), t.size))
        for j, (tj, vj) in enumerate(zip(self.times, self.values)):
            if self.interpolation == "linear":
                out[j] = np.interp(t, tj, vj)
            else:
                k = np.searchsorted(tj, t, side="right") - 1
                out[j] = vj[np.clip(k, 0, len(vj) - 1)]
        return out

    def switch_times(self) -> np.ndarray:
        return np.unique(np.concatenate(self.times))


def build_schedule(keyframes: list[tuple[float, dict]], interpolation: str, model: VehicleModel,
                   u0: np.ndarray) -> ControlSchedule:
    """Turn keyframes into a ``ControlSchedule``, checking keys and bounds.

    Parameters
    ----------
    keyframes : ``(t_s, {control key: value in edge units})`` in time order
    interpolation : ``"constant"`` (hold) or ``"linear"`` between keyframes
    model : the vehicle, whose channels name the allowed keys and their limits
    u0 : initial SI controls (from the trim, or zero)
    """
    keys = {c.key: j for j, c in enumerate(model.channels)}
    times = [[0.0] for _ in model.channels]
    values = [[float(u0[j])] for j in range(model.nu)]
    for i, (t_s, frame) in enumerate(keyframes):
        for key, raw in frame.items():
            where = f"controls.schedule.{i}.{key}"
            if key not in keys:
                close = difflib.get_close_matches(key, list(keys), n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]}?" if close else f" (known: {', '.join(keys)})"
                raise ScheduleError(where, f"unknown control for {model.name}{hint}")
            try:
                val = float(raw)
            except (TypeError, ValueError):
                raise ScheduleError(where, "expected a number") from None
            if not np.isfinite(val):
                raise ScheduleError(where, "must be finite")
            j = keys[key]
            ch = model.channels[j]
            si = val * ch.to_si
            if not ch.lower - 1e-12 <= si <= ch.upper + 1e-12:
                raise ScheduleError(where, f"{val} is outside the vehicle's limits "
                                           f"[{ch.lower / ch.to_si:g}, {ch.upper / ch.to_si:g}]")
            if t_s == 0.0 and times[j] == [0.0]:
                values[j][0] = si
            else:
                times[j].append(t_s)
                values[j].append(si)
    return ControlSchedule([np.array(t) for t in times], [np.array(v) for v in values],
                           interpolation)
