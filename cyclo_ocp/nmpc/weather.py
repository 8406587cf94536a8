"""Weather-optimal heading: the hold point's heading goes where holding costs least power.

Fossen and Strand's weather-optimal positioning (Automatica 2001; Strand and Fossen 1999)
lets a station-keeping vessel turn until the mean environmental force acts along an axis
its actuators meet cheaply. Here the mean load is read from the estimator: the EKF's
current is an *apparent* current (the real current plus whatever constant unmodelled force
the vehicle feels, Pannocchia and Rawlings 2003), so it stands for the mean load on the hull.

Which heading is cheapest is not assumed (bow into the load) but estimated
(:class:`HoldingPower`): for each heading relative to the load, the controller's own
prediction model is trimmed at rest, level, in the apparent current, for the least shaft
power plus a penalty on the part of the load the actuators cannot balance there. The table
over relative headings is built one trim per sample (continuation round the circle), and
rebuilt when the load's speed changes. The reference then turns (rate limited, inside an
optional allowed sector) to the cheapest allowed heading; among headings whose cost is
within a tolerance of the cheapest it takes the one needing the least turn, so a load from
astern is held stern-to when that costs no more than turning round.

Angles in rad inside, degrees only at the edge (``sector_deg``, summary figures).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..names import NX

MAX_ITER = 150     # IPOPT iterations per trim (the trims measured take 15-100)


@dataclass(frozen=True)
class WeatherSettings:
    """How the free heading is chosen (SI)."""

    sector_rad: tuple | None = None        # (min, max) clockwise from min to max, NED; None: any heading
    time_constant_s: float = 8.0           # low-pass of the load direction and speed
    max_rate_rad_s: float = math.radians(8.0)   # rate limit of the heading reference
    min_load_m_s: float = 0.05             # below this apparent current the heading is kept
    step_rad: float = math.radians(15.0)   # spacing of the relative headings of the power table
    unbalanced_w_per_n2: float = 100.0     # cost of a load the trim cannot balance (W per N^2, N m^2)
    equal_rel: float = 0.2                 # minima within equal_rel * least + equal_abs_w of the least
    equal_abs_w: float = 5.0               # cost count as equally good: the least turn wins
    rebuild_rel: float = 0.25              # rebuild the table when the load speed moves this much
    startup_s: float = 2.0                 # the estimated current's first seconds are not filtered
    first_table_trims: int = 3             # trims per sample for the first table (later: one)


def wrap(angle: float) -> float:
    """An angle in (-pi, pi] (rad)."""
    return math.remainder(angle, 2.0 * math.pi)


def in_sector(angle: float, sector: tuple | None) -> float:
    """``angle`` moved to the nearer end of ``sector`` (min -> max clockwise) when outside it (rad)."""
    if sector is None:
        return wrap(angle)
    if inside(angle, sector):
        return wrap(angle)
    lo, hi = sector
    # outside: to whichever bound is closer in angle
    return wrap(lo) if abs(wrap(angle - lo)) <= abs(wrap(angle - hi)) else wrap(hi)


def inside(angle: float, sector: tuple | None) -> bool:
    """Whether ``angle`` lies in ``sector`` (min -> max clockwise; None: everywhere)."""
    if sector is None:
        return True
    lo, hi = sector
    return (angle - lo) % (2.0 * math.pi) <= (hi - lo) % (2.0 * math.pi) + 1e-12


def _turn(psi: float, goal: float, sector: tuple | None) -> float:
    """The signed turn (rad) from ``psi`` to ``goal``: along the sector's arc when both lie in
    ``sector`` (never the shorter way out through the forbidden side), else the shorter way."""
    if sector is not None and inside(psi, sector) and inside(goal, sector):
        lo = sector[0]
        return ((goal - lo) % (2.0 * math.pi)) - ((psi - lo) % (2.0 * math.pi))
    return wrap(goal - psi)


def turn_toward(psi: float, goal: float, max_step: float, sector: tuple | None) -> float:
    """``psi`` moved toward ``goal`` by at most ``max_step`` (rad), the way :func:`_turn` goes."""
    return wrap(psi + float(np.clip(_turn(psi, goal, sector), -max_step, max_step)))


def load_heading(current_ned: np.ndarray) -> float:
    """The heading that faces a (apparent) current flowing along ``current_ned`` (rad)."""
    return math.atan2(-float(current_ned[1]), -float(current_ned[0]))


def turn_length(psi: float, goal: float, sector: tuple | None) -> float:
    """The angle (rad) :func:`turn_toward` turns through from ``psi`` to ``goal``."""
    return abs(_turn(psi, goal, sector))


class HoldingPower:
    """The estimated cost of holding station at rest at a heading ``beta`` off the load.

    One small NLP on the controller's prediction model ``pm`` (Cartesian controls, its CP
    surrogate): at rest, level, at heading ``-beta`` in an apparent current of speed ``V``
    from 000, find the controls that minimise

        J = P(u) + w |tau(u)|^2,     tau = M nu_dot  (N, N m: the unbalanced load)

    within the control bounds (CP speed circle, fin and screw limits), P the model's shaft
    power (W) and w = ``unbalanced_w_per_n2``. J at the returned controls is always an
    achievable value (an upper bound on the minimum), even when IPOPT stops at its
    iteration limit. A heading where the level vehicle cannot balance the load gets a large
    J: in the closed loop it is held, if at all, by rolling and yawing, at a far higher power
    (docs/mpc.md, the held rows of the sweep)."""

    def __init__(self, pm, settings: WeatherSettings):
        import casadi as ca

        self.pm, self.s = pm, settings
        veh = pm.vehicle
        nu = pm.nu
        lo, hi = np.zeros(nu), np.zeros(nu)
        for i, j in pm.other_slots:
            lo[i], hi[i] = veh.channels[j].lower, veh.channels[j].upper
        wmax = []
        for k, cp in enumerate(veh.cps):
            ch = veh.channels[veh.channel_index(f"{cp.name}_speed")]
            wmax.append(min(abs(ch.lower), abs(ch.upper)))
            for i in pm.cp_slots[k]:
                lo[i], hi[i] = -wmax[-1], wmax[-1]
        scale = np.maximum(np.abs(lo), np.abs(hi))
        v = ca.SX.sym("v", nu)                  # the controls over their range: order 1 for IPOPT
        u = ca.DM(scale) * v
        slack = ca.SX.sym("tau", 6)
        q = ca.SX.sym("q", 2)                   # heading (rad), current speed from 000 (m/s)
        x = ca.vertcat(ca.DM.zeros(5, 1), q[0], ca.DM.zeros(NX - 6, 1))
        p = ca.vertcat(-q[1], 0, 0, ca.DM.zeros(3, 1), ca.DM.ones(pm.n_cp, 1))
        tau = ca.DM(veh.mass_matrix) @ pm.f(x, u, p)[6:12]
        power = pm.power(x, u, p)
        w = settings.unbalanced_w_per_n2
        # scaled to order 1 for IPOPT; the tiny control term picks one of equal-cost controls
        cost = (power + w * ca.sumsqr(slack)) / 100.0 + 1e-6 * ca.sumsqr(v)
        rim = [v[a] ** 2 + v[b] ** 2 for a, b in pm.cp_slots]
        nlp = {"x": ca.vertcat(v, slack), "p": q, "f": cost, "g": ca.vertcat(tau - slack, *rim)}
        # a tight tolerance and no "acceptable" stop: stopped early, IPOPT leaves trims 10-100 times
        # the power of the true one (measured: 42 W against 0.06 W bow into 0.1 m/s)
        self._solver = ca.nlpsol("holding_trim", "ipopt", nlp, {
            "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0, "ipopt.tol": 1e-8,
            "ipopt.acceptable_iter": 0, "ipopt.max_iter": MAX_ITER})
        self._eval = ca.Function("holding_eval", [v, q], [power, tau])
        self._scale = scale
        inf = np.full(6, np.inf)
        self._lbx, self._ubx = np.r_[lo / scale, -inf], np.r_[hi / scale, inf]
        self._lbg = np.zeros(6 + pm.n_cp)
        self._ubg = np.r_[np.zeros(6), np.square(np.array(wmax) / scale[[a for a, _ in pm.cp_slots]])]
        self.start = np.zeros(nu + 6)
        for a, _ in pm.cp_slots:
            self.start[a] = 0.4    # spinning (of the range): at rest a CP has no thrust gradient
        self.solve_s: list[float] = []

    def trim(self, beta: float, speed: float, guess: np.ndarray | None = None) -> dict:
        """The least-cost trim at ``beta`` (rad) off a load of ``speed`` (m/s): power (W),
        unbalanced load (N, N m, norm), cost J (W), and the solution (a warm start)."""
        t0 = time.perf_counter()
        z0 = self.start if guess is None else guess
        r = self._solver(x0=z0, p=[-beta, speed], lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        z = np.array(r["x"]).ravel()
        power, tau = (np.array(a).ravel() for a in self._eval(z[:self.pm.nu], [-beta, speed]))
        self.solve_s.append(time.perf_counter() - t0)
        p, unb = float(power[0]), float(np.linalg.norm(tau))
        return {"power_W": p, "unbalanced_N": unb, "cost_W": p + self.s.unbalanced_w_per_n2 * unb ** 2, "z": z}


class PowerTable:
    """The holding cost at relative headings ``beta_i`` (rad) for a load speed, built one trim at a time.

    The trims start cold at 0 and 180 deg (bow and stern into the load) and go out from both
    by continuation (each warm started from its solved neighbour), meeting at the beam, which
    is trimmed from both sides and keeps the cheaper: the trim is not convex (the CP phases),
    and a continuation across the beam from one side can end in a worse local minimum."""

    def __init__(self, model: HoldingPower, speed: float):
        self.model, self.speed = model, speed
        half = max(1, int(round(math.pi / model.s.step_rad)))
        n = 2 * half
        self.betas = np.arange(n) * 2.0 * math.pi / n          # 0 .. 2 pi (exclusive)
        self._order = [(0, None), (half, None)]
        for k in range(1, (half + 1) // 2 + 1):
            self._order += [(k, k - 1), ((n - k) % n, (n - k + 1) % n),
                            (half - k, half - k + 1), ((half + k) % n, (half + k - 1) % n)]
        self.cost = np.full(n, np.inf)
        self.power = np.full(n, np.nan)
        self.unbalanced = np.full(n, np.nan)
        self._z = {}

    @property
    def complete(self) -> bool:
        return not self._order

    def advance(self) -> None:
        """One trim of the next relative heading (the cheaper one kept where it is trimmed twice)."""
        i, nb = self._order.pop(0)
        r = self.model.trim(float(self.betas[i]), self.speed, None if nb is None else self._z.get(nb))
        if r["cost_W"] < self.cost[i]:
            self._z[i] = r["z"]
            self.cost[i], self.power[i], self.unbalanced[i] = r["cost_W"], r["power_W"], r["unbalanced_N"]

    def at(self, beta: float, which: str = "cost") -> float:
        """The table's ``which`` (cost, power or unbalanced) at ``beta``: the power and the
        unbalanced load interpolated (periodic, linear), the cost made from them (the cost is
        quadratic in the load, so interpolating it would overstate it between grid points)."""
        if which == "cost":
            unb = self.at(beta, "unbalanced")
            return self.at(beta, "power") + self.model.s.unbalanced_w_per_n2 * unb * unb
        values = getattr(self, which)
        n = len(self.betas)
        f = (beta % (2.0 * math.pi)) / (2.0 * math.pi / n)
        i = int(math.floor(f)) % n
        a = f - math.floor(f)
        return float((1.0 - a) * values[i] + a * values[(i + 1) % n])


class WeatherVaneReference:
    """A hold point whose heading is steered to the least-power heading of the estimated mean load.

    Wraps a reference with ``states``/``controls``/``end_time`` (a :class:`HoldPoint`);
    :meth:`observe` is called once per sample with the estimated current. With no
    ``power`` model (:class:`HoldingPower`) the heading faces the load (bow into it)."""

    def __init__(self, base, settings: WeatherSettings, dt: float, power: HoldingPower | None = None):
        self.base, self.s, self.dt = base, settings, dt
        self.psi = float(base.states([0.0])[0][5])
        self.held_psi = self.psi
        self._target = None        # filtered load direction (a unit vector, NED horizontal)
        self._speed = None         # filtered load speed (m/s)
        self.power = power
        self.table: PowerTable | None = None      # the table in use
        self._building: PowerTable | None = None  # the next one, built a trim or three per sample
        self.tables_built = 0
        self.goal = None
        self._seen_s = 0.0         # how long a load has been seen (s)

    def observe(self, current_hat: np.ndarray) -> float:
        """Update the heading reference from the estimated current; returns it (rad)."""
        c = np.asarray(current_hat, float)[0:2]
        speed = float(np.hypot(*c))
        if speed >= self.s.min_load_m_s:
            self._seen_s += self.dt
        # the EKF's current starts from zero and swings on the way (measured: from -82 to -177 deg in
        # 2 s, a 0.2 m/s current from 180): filtered in, that start turned the vehicle the wrong way
        if speed >= self.s.min_load_m_s and self._seen_s > self.s.startup_s:
            d = -c / speed                    # the direction the load comes from
            a = min(1.0, self.dt / self.s.time_constant_s)
            self._target = d if self._target is None else (1.0 - a) * self._target + a * d
            self._speed = speed if self._speed is None else (1.0 - a) * self._speed + a * speed
        if self._target is None or np.hypot(*self._target) <= 1e-9:
            return self.psi
        load_from = math.atan2(self._target[1], self._target[0])
        if self.power is None:
            goal = in_sector(load_from, self.s.sector_rad)
        else:
            self._advance_table()
            goal = self.psi if self.table is None else self._cheapest(load_from)
        self.goal = goal
        self.psi = turn_toward(self.psi, goal, self.s.max_rate_rad_s * self.dt, self.s.sector_rad)
        return self.psi

    def _advance_table(self) -> None:
        """One trim of the table being built (the first table: ``first_table_trims``); a new table
        when the filtered load speed has moved by ``rebuild_rel``."""
        if self._building is None:
            ref_speed = None if self.table is None else self.table.speed
            if ref_speed is None or abs(self._speed - ref_speed) > self.s.rebuild_rel * ref_speed:
                self._building = PowerTable(self.power, self._speed)
        if self._building is not None:
            for _ in range(self.s.first_table_trims if self.table is None else 1):
                if not self._building.complete:
                    self._building.advance()
            if self._building.complete:
                self.table, self._building = self._building, None
                self.tables_built += 1

    def candidates(self, load_from: float) -> list:
        """Allowed headings worth comparing (rad): the table's grid turned with the load, and the
        sector's ends. Not the present heading: kept whenever it is near-equal, it would let the
        reference wander by a grid step (from astern +-15 deg cost the model almost nothing)."""
        heads = [wrap(load_from - b) for b in self.table.betas]
        if self.s.sector_rad is not None:
            heads += [wrap(a) for a in self.s.sector_rad]
        return [h for h in heads if inside(h, self.s.sector_rad)] or [in_sector(self.psi, self.s.sector_rad)]

    def cost_at(self, psi: float, load_from: float | None = None, which: str = "cost") -> float:
        """The table's estimated holding cost (W; or power, W, or unbalanced load, N) at heading ``psi``."""
        if load_from is None:
            load_from = math.atan2(self._target[1], self._target[0])
        return self.table.at(load_from - psi, which)

    def _cheapest(self, load_from: float) -> float:
        """The least-cost allowed heading; among near-equal minima the one needing the least turn.

        Only local minima of the cost along the allowed headings compete (bow and stern into the
        load for this vehicle, or a sector's end): a grid point on the flank of a minimum can be
        within the tolerance at a low load speed (15 deg off the stern at 0.2 m/s: 5.4 W against
        0.4 W), and taken for the shorter turn it was measured to sit the vehicle in a roll cycle."""
        heads = self.candidates(load_from)
        lo = self.s.sector_rad[0] if self.s.sector_rad is not None else 0.0
        heads = sorted(heads, key=lambda h: (h - lo) % (2.0 * math.pi))
        cost = np.array([self.cost_at(h, load_from) for h in heads])
        n = len(heads)
        ring = self.s.sector_rad is None
        minima = []
        for i in range(n):
            left = cost[i - 1] if (i > 0 or ring) else np.inf
            right = cost[(i + 1) % n] if (i < n - 1 or ring) else np.inf
            if cost[i] <= left and cost[i] <= right:
                minima.append(i)
        least = float(np.min(cost))
        near = [heads[i] for i in minima if cost[i] <= least * (1.0 + self.s.equal_rel) + self.s.equal_abs_w]
        return min(near, key=lambda h: turn_length(self.psi, h, self.s.sector_rad))

    def summary(self) -> dict:
        """The chosen heading and its estimated holding power against the held heading's (summary.json)."""
        out = {"heading_rule": "face_load" if self.power is None else "least_power",
               "heading_reference_final_deg": math.degrees(self.psi)}
        if self.power is None or self.table is None or self._target is None:
            return out
        load_from = math.atan2(self._target[1], self._target[0])
        est = lambda psi: {"heading_deg": math.degrees(psi),   # noqa: E731
                           "power_W": self.cost_at(psi, load_from, "power"),
                           "unbalanced_N": self.cost_at(psi, load_from, "unbalanced"),
                           "cost_W": self.cost_at(psi, load_from)}
        st = np.array(self.power.solve_s) * 1e3
        out["heading_estimate"] = {
            "load_from_deg": math.degrees(load_from), "load_speed_m_s": self.table.speed,
            "chosen": est(self.psi), "held": est(self.held_psi),
            "tables_built": self.tables_built, "trims": int(len(st)),
            "trim_median_ms": float(np.median(st)), "trim_max_ms": float(np.max(st)),
            # the last table: relative heading (deg off the load), cost (W), power (W), unbalanced (N)
            "table": [[round(math.degrees(b), 3), float(c), float(p), float(u)] for b, c, p, u in
                      zip(self.table.betas, self.table.cost, self.table.power, self.table.unbalanced)]}
        return out

    def states(self, times) -> np.ndarray:
        X = self.base.states(times)
        X[:, 5] = self.psi
        return X

    def controls(self, times):
        return self.base.controls(times)

    def end_time(self) -> float:
        return self.base.end_time()
