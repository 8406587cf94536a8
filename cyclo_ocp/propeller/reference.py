"""Reduced-order reference model of a cycloidal propeller (CP).

A blade-element model in the spirit of Halder & Benedict (2018) with a
double-multiple-streamtube (DMST) inflow, vectorised over operating points.

The model is split by job: :mod:`.rotor` (rotor data), :mod:`.inflow` (the momentum
balance), this module (blade loads and the coupled solver), :mod:`.performance`
(propeller coefficients, rpm conversion, the phase for a force direction).

Public API (the surrogate codes against exactly this)::

    from cyclo_ocp.propeller.reference import load_rotor, evaluate, evaluate_many
    rotor = load_rotor("uuv")
    res = evaluate(rotor, omega, phase, (vx, vz))   # RotorResult
    out = evaluate_many(rotor, omega, phase, vx, vz)  # dict of arrays

Frames and signs are those of :mod:`cyclo_ocp.propeller.kinematics`: rotor plane
= body x-z, axis +y, ``omega`` signed, phase ``gamma`` sets the ideal force
direction ``(sin gamma, -cos gamma)``; ``v_inf`` is the fluid velocity relative
to the hub (a vehicle moving forward at 1 m/s sees ``(-1, 0)``).

Model summary (details in docs/propeller_reference.md)
------------------------------------------------------
1. Azimuth stations ``psi_j = (j + 1/2) 2 pi / N`` are laid out relative to the
   through-flow direction ``w_hat``; station ``j`` and its mirror ``N/2-1-j``
   are the upstream and downstream crossings of one streamtube whose width
   normal to ``w_hat`` is ``2 R |cos psi| sin(pi/N)`` (widths sum to 2R).
2. At each station the blade pitch follows seed Eq. 1 or Eq. 2; the relative
   velocity (free stream + induced - blade motion, including the pitch rate)
   is taken at the 3/4-chord point, which carries the virtual camber and
   virtual incidence of the curvilinear flow (seed Eqs. 3-5; Migliore 1980).
3. The normal wash is lagged harmonic by harmonic with Theodorsen's C(k)
   (Wagner/Jones form); an apparent-mass normal force is added; the section
   polar (:func:`cyclo_ocp.propeller.aero.section_coefficients`) gives lift
   and drag with the lift slope of seed Eq. 12.
4. Momentum (Glauert's vector form, per half-tube): the time-averaged force the
   blades put on the fluid in a half-tube, ``f``, sets the induced velocity
   ``v = f / (2 rho A U)`` with mass-flow speed ``U = max(|V0 + v|, |v|)``;
   ``V0`` is the free stream for the upstream half and the upstream wake
   ``V_inf + 2 v_u`` for the downstream half.  ``U`` reduces to the classical
   ``|V0 + v|`` in the working states and to the hover value ``|v|`` in the
   turbulent-wake/vortex-ring states, where plain momentum theory has no
   solution (a documented, Glauert-style empirical patch).  Each half-tube
   equation is monotonic in ``|v|`` and is solved exactly (safeguarded Newton).
5. The coupled problem (forces <-> induced velocities <-> ``w_hat``) is solved
   by under-relaxed fixed-point iteration; ``converged`` reports whether the
   induced-velocity update fell below ``tol * (|omega| R + |V|)``.

Outputs are time- and circumferentially-averaged: the force of the fluid on the
rotor, the shaft torque about +y the motor supplies (``-`` the mean moment of
the blade forces about the hub) and the shaft power ``P = torque * omega``.
"""


from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import aero, kinematics
from .inflow import _TINY, _momentum, _station_induced, _wake_angle, recirculation_weight
from .rotor import Rotor, load_rotor

__all__ = ["Rotor", "RotorResult", "load_rotor", "evaluate", "evaluate_many"]


# ------------------------------------------------------------------------- result
@dataclass
class RotorResult:
    """One operating point: averaged loads plus per-azimuth histories.

    Attributes
    ----------
    force : ndarray (2,)
        Time-averaged force of the fluid on the rotor (Fx, Fz) [N], rotor frame.
    torque : float
        Shaft torque about +y supplied by the motor [N m].
    power : float
        Shaft power ``torque * omega`` [W].
    converged : bool
    iterations : int
    zeta : ndarray (N,)
        Schedule azimuth of the stations, in time order [rad].
    position_angle : ndarray (N,)
        Complex-plane angle of the pivot, ``position = R exp(i angle)`` [rad].
    pitch, alpha, alpha_geometric : ndarray (N,)
        Nose-out pitch, effective (lagged) and geometric 3/4-chord angle of attack [rad].
    cl, cd : ndarray (N,)
    lift, drag : ndarray (N,)
        Lift and drag of one blade [N].
    induced_velocity : ndarray (N, 2)
        Induced velocity seen by the blade (x, z) [m/s].
    blade_force : ndarray (N, 2)
        Force of the fluid on one blade (x, z) [N], including apparent mass.
    relative_speed : ndarray (N,)
        |W| at the 3/4 chord [m/s].
    wake_angle : float
        Angle of the through-flow direction w_hat (from +x toward +z) [rad].
    power_aero : float
        Mean power delivered to the fluid including pitch-linkage work [W]
        (diagnostic; equals ``power`` when the forces act at the pivot).
    """

    force: np.ndarray
    torque: float
    power: float
    converged: bool
    iterations: int
    zeta: np.ndarray
    position_angle: np.ndarray
    pitch: np.ndarray
    alpha: np.ndarray
    alpha_geometric: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    lift: np.ndarray
    drag: np.ndarray
    induced_velocity: np.ndarray
    blade_force: np.ndarray
    relative_speed: np.ndarray
    wake_angle: float
    power_aero: float

    @property
    def thrust_magnitude(self) -> float:
        """|F| [N]."""
        return float(np.hypot(*self.force))


# --------------------------------------------------------------------- the solver
def _grid(n: int):
    """Stations relative to ``w_hat`` and their streamtubes.

    Stations sit at ``psi_j = (j + 1/2) 2 pi / n`` from ``w_hat`` (uniform in
    time).  The rotor is cut into ``K = n/4`` streamtubes of equal width
    ``2R/K`` normal to ``w_hat``; a station belongs to the tube containing its
    pivot (lateral coordinate ``R sin psi``) and to the upstream half if
    ``cos psi < 0``.  Equal widths keep the edge tubes, where the blades move
    along ``w_hat``, from dividing their force by a vanishing area.

    Returns
    -------
    psi : ndarray (n,)
    b_up, b_dn : ndarray (n, K)
        0/1 incidence of stations on the upstream / downstream half-tubes.
    """
    psi = (np.arange(n) + 0.5) * (2.0 * np.pi / n)
    k = n // 4
    tube = np.clip(np.floor((np.sin(psi) + 1.0) * 0.5 * k).astype(int), 0, k - 1)
    upstream = np.cos(psi) < 0.0
    b_up = np.zeros((n, k))
    b_dn = np.zeros((n, k))
    b_up[np.arange(n)[upstream], tube[upstream]] = 1.0
    b_dn[np.arange(n)[~upstream], tube[~upstream]] = 1.0
    return psi, b_up, b_dn


def _blade_loads(rotor: Rotor, omega, phase, vinf, phiw, v_grid, psi):
    """Blade-element loads at every station for a batch of operating points.

    Parameters
    ----------
    omega, phase : ndarray (M,)
    vinf : complex ndarray (M,)
    phiw : ndarray (M,)
        Through-flow angle [rad].
    v_grid : complex ndarray (M, N)
        Induced velocity at each station [m/s].
    psi : ndarray (N,)

    Returns
    -------
    dict of ndarrays (M, N) (complex for vectors).
    """
    c, b, R = rotor.chord, rotor.span, rotor.radius
    xp = rotor.pivot_fraction * c
    spin = kinematics.spin_of(omega)
    abs_om = np.abs(omega)
    phi = phiw[:, None] + psi[None, :]
    zeta = kinematics.schedule_azimuth(phi, phase[:, None], spin[:, None])
    theta, dth = kinematics.pitch_schedule(zeta, rotor.kinematics, rotor.amp_first,
                                           rotor.amp_second, rotor.eccentricity)
    theta_dot = abs_om[:, None] * dth
    om = omega[:, None]
    p34, v34, e_le, n_hat = kinematics.chord_point_kinematics(phi, theta, theta_dot, om, R, xp - 0.75 * c)
    p14, v14, _, _ = kinematics.chord_point_kinematics(phi, theta, theta_dot, om, R, xp - 0.25 * c)
    pmid, vmid, _, _ = kinematics.chord_point_kinematics(phi, theta, theta_dot, om, R, xp - 0.5 * c)
    v_loc = vinf[:, None] + v_grid
    c_hat = -e_le                                      # leading edge -> trailing edge
    w34 = v_loc - v34
    wt = (w34 * np.conj(c_hat)).real
    wn = (w34 * np.conj(n_hat)).real
    wmag = np.hypot(wt, wn)
    time_sign = -spin                                  # d zeta = -spin d psi
    if rotor.unsteady:
        u_ref = np.maximum(wmag.mean(axis=1), _TINY)
        k1 = abs_om * c / (2.0 * u_ref)
        wn_eff = aero.apply_theodorsen_lag(wn, k1, time_sign)
    else:
        wn_eff = wn
    alpha_eff = np.arctan2(wn_eff, wt)
    alpha_geo = np.arctan2(wn, wt)
    reynolds = wmag * c / rotor.nu
    suction = aero.suction_recovery(reynolds, rotor.suction_re_low, rotor.suction_re_high)
    cl, cd = aero.section_coefficients(
        alpha_eff, reynolds, cl_alpha=rotor.cl_alpha, cd0=rotor.cd0,
        re_ref=rotor.re_ref, re_exponent=rotor.re_exponent, cd2=rotor.cd2,
        alpha_stall=rotor.alpha_stall, stall_width=rotor.stall_width, cd_max=rotor.cd_max,
        span_efficiency=rotor.span_efficiency, aspect_ratio=rotor.aspect_ratio,
        suction=suction, k_profile=rotor.k_profile)
    # Lumped-vortex element (Katz & Plotkin, Low-Speed Aerodynamics, sec. 11.1): the bound
    # vortex sits at c/4 and its strength is set by the normal wash at the 3/4-chord
    # collocation point (cl from alpha_eff), so Gamma = |W_3/4| c cl / 2 and the
    # Kutta-Joukowski force rho W_1/4 x Gamma is normal to the flow at the vortex.  Orienting
    # the lift on the 3/4-chord flow while applying it at c/4 (the former model) made a
    # lossless blade on a circle drive the shaft; with the force normal to the velocity of
    # its own point of application it does no work in still fluid.  Drag (cd on the
    # 3/4-chord dynamic pressure) acts along the c/4 flow, so it always dissipates.
    w14 = v_loc - v14
    w14mag = np.maximum(np.abs(w14), _TINY)
    to14 = np.exp(1j * (np.angle(w14) - np.angle(w34)))  # turns the 3/4-chord flow onto the c/4 flow
    ca, sa = np.cos(alpha_geo), np.sin(alpha_geo)
    q34 = 0.5 * rotor.rho * wmag * c * b
    lift, drag = q34 * w14mag * cl, q34 * wmag * cd
    lift_dir = (-sa * c_hat + ca * n_hat) * to14       # normal to the flow, sense of the 3/4 lift
    drag_dir = (ca * c_hat + sa * n_hat) * to14         # along the c/4 flow
    f_circ = lift * lift_dir + drag * drag_dir
    if rotor.added_mass:
        wn_mid = ((v_loc - vmid) * np.conj(n_hat)).real
        f_nc = (rotor.rho * np.pi * 0.25 * c * c * b
                * aero.periodic_time_derivative(wn_mid, abs_om, time_sign)) * n_hat
    else:
        f_nc = np.zeros_like(f_circ)
    return {
        "zeta": zeta, "phi": phi, "theta": theta, "alpha": alpha_eff, "alpha_geo": alpha_geo,
        "cl": cl, "cd": cd, "lift": lift, "drag": drag, "wmag": wmag,
        "f_circ": f_circ, "f_nc": f_nc, "force": f_circ + f_nc,
        "p14": p14, "v14": v14, "pmid": pmid, "vmid": vmid,
    }


def _solve(rotor: Rotor, omega, phase, vinf):
    """Converge the streamtube balance for a batch; return final loads and state."""
    m = omega.size
    n = rotor.n_azimuth
    grid = _grid(n)
    psi = grid[0]
    k_tubes = grid[1].shape[1]
    area = np.full(k_tubes, 2.0 * rotor.radius * rotor.span / k_tubes)
    state = [np.zeros((m, k_tubes), dtype=complex), np.zeros((m, k_tubes), dtype=complex),
             np.zeros(m, dtype=complex), np.zeros(m, dtype=complex)]
    scale = np.abs(omega) * rotor.radius + np.abs(vinf) + 1.0e-9
    # initial through-flow: along the free stream, or opposite the ideal force in hover
    still = np.abs(vinf) < 1.0e-6 * scale
    phiw = np.where(still, np.angle(-kinematics.ideal_force_direction(phase)), np.angle(vinf))
    converged = np.zeros(m, dtype=bool)
    iterations = np.full(m, rotor.max_iter, dtype=int)
    residual = np.zeros(m)
    relax = np.full(m, rotor.relax)
    last_change = np.full(m, np.inf)
    active = np.arange(m)
    # running sums over the second half of the iterations: unconverged points
    # (limit cycles in the vortex-ring / braking states) return the loads of
    # the cycle-averaged state instead of an arbitrary last iterate
    avg_from = rotor.max_iter // 2
    sums = [np.zeros_like(x) for x in state] + [np.zeros(m, dtype=complex)]
    count = 0
    for it in range(1, rotor.max_iter + 1):
        if active.size == 0:
            break
        a = active
        sub = tuple(x[a] for x in state)
        v_grid = _station_induced(rotor, sub, grid, vinf[a])
        loads = _blade_loads(rotor, omega[a], phase[a], vinf[a], phiw[a], v_grid, psi)
        new, change = _momentum(rotor, loads["force"], vinf[a], sub, phiw[a], grid, area,
                                relax[a][:, None])
        for x, y in zip(state, new):
            x[a] = y
        # the through-flow angle is relaxed like the velocities; its change,
        # times the induced speed, enters the residual
        target = _wake_angle(rotor, vinf[a], new, area, phiw[a])
        dphi = np.angle(np.exp(1j * (target - phiw[a])))
        phiw[a] = phiw[a] + relax[a] * dphi
        # the layout only matters through the DMST part (weight 1 - beta)
        keep = 1.0 - recirculation_weight(vinf[a], rotor.k_induced * new[3], rotor.recirculation_chi)
        speed = keep * (np.abs(new[0]).max(axis=1) + np.abs(new[2]))
        change = np.maximum(change, np.abs(dphi) * speed)
        # halve the relaxation where the update grew (oscillation), never below 0.05
        grew = change > 1.02 * last_change[a]
        relax[a] = np.where(grew, np.maximum(0.5 * relax[a], 0.05), np.minimum(relax[a] * 1.1, rotor.relax))
        last_change[a] = change
        residual[a] = change / scale[a]
        done = change < rotor.tol * scale[a]
        converged[a[done]] = True
        iterations[a[done]] = it
        active = a[~done]
        if it > avg_from:
            for acc, x in zip(sums, state):
                acc += x
            sums[-1] += np.exp(1j * phiw)
            count += 1
    if count and not converged.all():
        bad = ~converged
        for acc, x in zip(sums, state):
            x[bad] = acc[bad] / count
        phiw[bad] = np.angle(sums[-1][bad])
    v_grid = _station_induced(rotor, state, grid, vinf)
    loads = _blade_loads(rotor, omega, phase, vinf, phiw, v_grid, psi)
    loads["v_grid"] = v_grid
    loads["phiw"] = phiw
    loads["residual"] = residual
    return loads, converged, iterations


def _averages(rotor: Rotor, loads, omega):
    """Rotor-averaged force, shaft torque and power from station loads."""
    nb = rotor.n_blades
    force = nb * loads["force"].mean(axis=1)
    # moment about +y of a force F at p:  M_y = z Fx - x Fz = -Im(conj(p) F)
    m_y = -(np.conj(loads["p14"]) * loads["f_circ"]).imag - (np.conj(loads["pmid"]) * loads["f_nc"]).imag
    torque = -nb * m_y.mean(axis=1)
    power = torque * omega
    p_aero = -nb * ((np.conj(loads["f_circ"]) * loads["v14"]).real
                    + (np.conj(loads["f_nc"]) * loads["vmid"]).real).mean(axis=1)
    return force, torque, power, p_aero


def _as_batch(omega, phase, vx, vz):
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (omega, phase, vx, vz)))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(x).ravel() for x in arrays]
    return shape, flat[0], flat[1], flat[2] + 1j * flat[3]


def evaluate_many(rotor: Rotor, omega, phase, vx, vz, chunk: int = 4096) -> dict:
    """Vectorised evaluation over many operating points.

    Parameters
    ----------
    rotor : Rotor
    omega : array_like
        Signed rotor speed [rad/s].
    phase : array_like
        Phase gamma [rad].
    vx, vz : array_like
        Free stream relative to the hub in the rotor frame [m/s].
        All four are broadcast together.
    chunk : int, optional
        Points solved together (bounds memory).

    Returns
    -------
    dict
        ``fx``, ``fz`` [N], ``torque`` [N m], ``power`` [W], ``converged`` (bool),
        ``iterations`` (int), ``power_aero`` [W], ``residual`` (last induced-
        velocity update / (|omega| R + |V|)); every array has the broadcast
        shape.  Values are always finite; unconverged points keep the last
        iterate and are flagged.
    """
    shape, om, ph, vinf = _as_batch(omega, phase, vx, vz)
    out = {k: np.empty(om.size) for k in ("fx", "fz", "torque", "power", "power_aero", "residual")}
    out["converged"] = np.empty(om.size, dtype=bool)
    out["iterations"] = np.empty(om.size, dtype=int)
    for start in range(0, om.size, chunk):
        sl = slice(start, start + chunk)
        loads, conv, iters = _solve(rotor, om[sl], ph[sl], vinf[sl])
        force, torque, power, p_aero = _averages(rotor, loads, om[sl])
        out["fx"][sl], out["fz"][sl] = force.real, force.imag
        out["torque"][sl], out["power"][sl], out["power_aero"][sl] = torque, power, p_aero
        out["converged"][sl], out["iterations"][sl] = conv, iters
        out["residual"][sl] = loads["residual"]
    for key in out:
        out[key] = out[key].reshape(shape)
        if out[key].dtype.kind == "f":
            out[key] = np.nan_to_num(out[key], nan=0.0, posinf=0.0, neginf=0.0)
    return out


def _xy(z):
    return np.stack([z.real, z.imag], axis=-1)


def evaluate(rotor: Rotor, omega: float, phase: float, v_inf=(0.0, 0.0)) -> RotorResult:
    """Evaluate one operating point with full per-azimuth histories.

    Parameters
    ----------
    rotor : Rotor
    omega : float
        Signed rotor speed [rad/s].
    phase : float
        Phase gamma [rad].
    v_inf : sequence of 2 floats
        (Vx, Vz), free stream relative to the hub, rotor frame [m/s].

    Returns
    -------
    RotorResult
        Histories are sorted in time order (ascending schedule azimuth).
    """
    _, om, ph, vinf = _as_batch(omega, phase, v_inf[0], v_inf[1])
    loads, conv, iters = _solve(rotor, om, ph, vinf)
    force, torque, power, p_aero = _averages(rotor, loads, om)
    order = np.argsort(loads["zeta"][0])
    h = {k: np.asarray(v[0])[order] for k, v in loads.items() if np.ndim(v) == 2}
    return RotorResult(
        force=np.array([force[0].real, force[0].imag]), torque=float(torque[0]),
        power=float(power[0]), converged=bool(conv[0]), iterations=int(iters[0]),
        zeta=h["zeta"], position_angle=np.mod(h["phi"], 2.0 * np.pi), pitch=h["theta"],
        alpha=h["alpha"], alpha_geometric=h["alpha_geo"], cl=h["cl"], cd=h["cd"],
        lift=h["lift"], drag=h["drag"], induced_velocity=_xy(h["v_grid"]),
        blade_force=_xy(h["force"]), relative_speed=h["wmag"],
        wake_angle=float(np.mod(loads["phiw"][0], 2.0 * np.pi)), power_aero=float(p_aero[0]),
    )

