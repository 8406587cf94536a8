"""What the loop applies when the NMPC step fails: shifted plan, then LQR, then a safe hold.

1. the shifted previous plan (its next control), for as long as the plan lasts;
2. the LQR of the problem's ``linear`` section when it has one
   (:func:`cyclo_ocp.linear.problem.controller_from_problem`: an object with
   ``control(t, x_hat, reference) -> u``, vehicle channels in SI);
3. a safe hold: every control at zero (CPs stopped, planes neutral, screw stopped).

Every use is counted by kind; the loop never raises out of a fallback.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Fallback:
    """The fallback chain and its counters."""

    horizon: int
    linear: object | None = None
    counts: dict = field(default_factory=lambda: {"shifted_plan": 0, "linear": 0, "safe_hold": 0})
    consecutive: int = 0

    def ok(self) -> None:
        self.consecutive = 0

    def choose(self, plan_u: np.ndarray | None, t: float, x_hat, reference, to_cartesian):
        """Cartesian controls to apply after a failed step, and the kind used."""
        self.consecutive += 1
        if plan_u is not None and self.consecutive < self.horizon and np.all(np.isfinite(plan_u)):
            self.counts["shifted_plan"] += 1
            return np.asarray(plan_u, float), "shifted_plan"
        if self.linear is not None:
            try:
                u = np.asarray(self.linear.control(t, x_hat, reference), float)
                if np.all(np.isfinite(u)):
                    self.counts["linear"] += 1
                    return to_cartesian(u), "linear"
            except Exception:  # noqa: BLE001  (the loop never crashes on a fallback)
                pass
        self.counts["safe_hold"] += 1
        return None, "safe_hold"

    @property
    def total(self) -> int:
        return sum(self.counts.values())
