"""Momentum balance of the double-multiple-streamtube inflow (Glauert's vector form per half-tube).

Each half-tube's time-averaged blade force sets its induced velocity through the
mass-flow speed; in the descent cone, where free stream and induced velocity nearly
cancel, a smooth mass-flow speed and a blend toward Glauert's single-disc inflow keep
the solution unique (details in docs/propeller_reference.md).
"""

from __future__ import annotations

import numpy as np

_TINY = 1.0e-12


def mass_flow_speed(a2, k, delta):
    """Smooth mass-flow speed ``U(|V0 + v|, |v|)`` of the momentum balance.

    ``U^2 = (a^2 + k^2)/2 + sqrt(((a^2 - k^2)/2)^2 + (delta k^2)^2) - delta k^2``
    with ``a = |V0 + v|`` (Glauert's through-flow speed) and ``k = |v|``.  It is a
    smooth maximum of ``a`` and ``k`` that is *exact* in hover (``a = k`` gives
    ``U = k``) and tends to Glauert's ``U = a`` in the working and windmill states
    (``a >> k``) and to the hover value ``U = k`` in the turbulent-wake states
    (``a << k``); ``delta = 0`` is the hard patch ``max(a, k)``.  For
    ``0 < delta < 1``, ``h(k) = k U`` is strictly increasing with
    ``dh/dk >= c(delta) U`` (``c = 0.26`` at ``delta = 0.5``, checked numerically
    over all inflow angles), so the induced velocity is a Lipschitz function of
    the load.  The hard patch has ``dh/dk = 0`` at the edge of the windmill
    branch (descent at twice the hover induced velocity), where ``|v|`` grows
    like a square root of the load -- the vertical tangent of the classical
    momentum-theory curve in the vortex-ring state.

    Parameters
    ----------
    a2 : ndarray
        ``|V0 + v|^2`` [m^2/s^2].
    k : ndarray
        ``|v|`` [m/s].
    delta : float

    Returns
    -------
    ndarray
        ``U`` [m/s] (``>= sqrt(1 - delta) max(a, k)``).
    """
    b = k * k
    d = 0.5 * (a2 - b)
    u2 = 0.5 * (a2 + b) + np.sqrt(d * d + (delta * b) ** 2) - delta * b
    return np.sqrt(np.maximum(u2, 0.0))


def _half_tube_speed(q, v0, fhat, kappa0, delta=0.0, n_iter=40):
    """Solve ``kappa * U(|v0 + kappa fhat|, kappa) = q`` for ``kappa >= 0``.

    ``U`` is :func:`mass_flow_speed`; the left side is continuous and strictly
    increasing in ``kappa`` and ``kappa = sqrt(q) / (1 - delta)^(1/4)`` brackets
    the root from above, so a safeguarded Newton iteration always converges.

    Parameters
    ----------
    q : ndarray
        ``|f| / (2 rho A)`` [m^2/s^2].
    v0 : complex ndarray
        Velocity entering the half-tube [m/s].
    fhat : complex ndarray
        Unit direction of the force on the fluid.
    kappa0 : ndarray
        Warm start [m/s].
    delta : float
        Smoothing of :func:`mass_flow_speed`.

    Returns
    -------
    ndarray
        ``kappa = |v|`` [m/s].
    """
    lo = np.zeros_like(q)
    hi = np.sqrt(q) * (1.0 - delta) ** -0.25 * (1.0 + 1.0e-9)
    k = np.clip(kappa0, lo, hi)
    cpar = (v0 * np.conj(fhat)).real
    v2 = (v0 * np.conj(v0)).real
    scale = q + _TINY
    delta2 = delta * delta
    for _ in range(n_iter):
        a2 = np.maximum(k * k + 2.0 * cpar * k + v2, 0.0)
        b = k * k
        d = 0.5 * (a2 - b)
        sq = np.sqrt(d * d + delta2 * b * b)
        u = np.sqrt(np.maximum(0.5 * (a2 + b) + sq - delta * b, 0.0))
        h = k * u - q
        if np.max(np.abs(h) / scale) < 1.0e-13:
            break
        # d(U^2)/dk with d(a^2)/dk = 2 (k + cpar), d(k^2)/dk = 2 k
        with np.errstate(divide="ignore", invalid="ignore"):
            du2 = (2.0 * k + cpar) + (d * cpar + 2.0 * delta2 * b * k) / np.maximum(sq, _TINY) \
                - 2.0 * delta * k
            dh = u + k * du2 / (2.0 * np.maximum(u, _TINY))
        hi = np.where(h > 0.0, k, hi)
        lo = np.where(h <= 0.0, k, lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            kn = k - h / dh
        bad = ~np.isfinite(kn) | (kn <= lo) | (kn >= hi)
        k = np.where(bad, 0.5 * (lo + hi), kn)
    return k


def recirculation_weight(vinf, v_disc, chi0):
    """Weight ``beta`` of the uniform single-disc inflow (recirculating states).

    ``chi = |V_inf + v| / (|V_inf| + |v|)`` measures how much of the free stream
    and the induced flow actually passes *through* the rotor: 1 in hover, in
    climb and in strong cross or windmill flow, 0 when the free stream cancels
    the induced velocity (descent at about the hover induced velocity: the
    vortex-ring state, where the flow recirculates through the rotor and the
    wake is not convected away).  The DMST's upstream/downstream split and its
    streamtube layout along the through-flow direction need a through-flow, so
    the rotor blends to Glauert's uniform-inflow disc, which has neither (and on
    which the empirical vortex-ring inflow curves of helicopter theory are
    built): ``beta = 1 - smoothstep(chi / chi0)``, C^2 in the velocities.

    Parameters
    ----------
    vinf, v_disc : complex ndarray
        Free stream and uniform (Glauert) induced velocity [m/s].
    chi0 : float
        ``beta = 0`` for ``chi >= chi0``.

    Returns
    -------
    ndarray in [0, 1]
    """
    w = np.abs(vinf + v_disc)
    den = np.abs(vinf) + np.abs(v_disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(den > _TINY, w / (np.maximum(den, _TINY) * chi0), 1.0)
    x = np.clip(x, 0.0, 1.0)
    return 1.0 - x * x * (3.0 - 2.0 * x)


def _momentum(rotor, force, vinf, state, phiw, grid, area, relax):
    """One relaxed update of the induced velocities.

    Classic DMST along the through-flow direction ``w_hat``: each half-tube
    balances the *streamwise* component of the blade force it contains
    (Paraschivoiu); the component normal to ``w_hat``, summed over the rotor,
    sets a uniform lateral induced velocity through Glauert's momentum
    relation on the whole projected area 2 R b.  (Balancing the normal
    component tube by tube would put the large radial lift of the edge
    stations onto vanishing tube areas.)

    Parameters
    ----------
    In parallel the whole-rotor force sets Glauert's uniform single-disc
    induced velocity ``v_g`` (area 2 R b, inflow ``V_inf``), which the stations
    see with the weight :func:`recirculation_weight` (recirculating states).
    Every balance uses the smooth mass-flow speed :func:`mass_flow_speed`.

    Parameters
    ----------
    state : tuple (v_u, v_d, v_lat, v_g)
        Complex induced velocities: per upstream / downstream half-tube (M, K),
        the lateral uniform part (M,) and the single-disc value (M,) [m/s].

    Returns
    -------
    new_state : tuple
    change : ndarray (M,)
        Largest unrelaxed change of the induced velocity seen by the stations
        (the DMST part weighted by ``1 - beta``) [m/s].
    """
    v_u, v_d, v_lat, v_g = state
    delta = rotor.momentum_smoothing
    _, b_up, b_dn = grid
    ki = rotor.k_induced
    share = rotor.n_blades / rotor.n_azimuth          # blades x fraction of time in one tube
    two_rho_a = 2.0 * rotor.rho * area[None, :]
    w_hat = np.exp(1j * phiw)[:, None]

    def tube_target(f_fluid, v0, v_old):
        f_par = (f_fluid * np.conj(w_hat)).real
        fhat = np.where(f_par >= 0.0, 1.0, -1.0) * w_hat
        kappa = _half_tube_speed(np.abs(f_par) / two_rho_a, v0, fhat, np.abs(v_old), delta)
        return kappa * fhat

    vinf2 = vinf[:, None]
    base = vinf2 + ki * v_lat[:, None]
    tu = tube_target(-share * (force @ b_up), base, v_u)
    v_u_new = v_u + relax * (tu - v_u)
    td = tube_target(-share * (force @ b_dn), base + 2.0 * ki * v_u_new, v_d)
    v_d_new = v_d + relax * (td - v_d)
    # lateral (normal to w_hat) force of the whole rotor -> uniform induced velocity
    f_total = -rotor.n_blades * force.mean(axis=1)
    n_hat = 1j * w_hat[:, 0]
    f_perp = (f_total * np.conj(n_hat)).real
    lat_dir = np.where(f_perp >= 0.0, 1.0, -1.0) * n_hat
    vbar = (v_u_new * area[None, :]).sum(axis=1) / area.sum()
    q_lat = np.abs(f_perp) / (2.0 * rotor.rho * area.sum())
    kappa_lat = _half_tube_speed(q_lat, vinf + ki * vbar, lat_dir, np.abs(v_lat), delta)
    t_lat = kappa_lat * lat_dir
    v_lat_new = v_lat + relax[:, 0] * (t_lat - v_lat)
    # Glauert's uniform single disc on the whole rotor force
    f_abs = np.abs(f_total)
    g_dir = np.where(f_abs > _TINY, f_total / np.maximum(f_abs, _TINY), 1.0)
    kappa_g = _half_tube_speed(f_abs / (2.0 * rotor.rho * area.sum()), vinf, g_dir, np.abs(v_g), delta)
    t_g = kappa_g * g_dir
    v_g_new = v_g + relax[:, 0] * (t_g - v_g)
    keep = 1.0 - recirculation_weight(vinf, ki * v_g_new, rotor.recirculation_chi)
    change = np.maximum.reduce([keep * np.max(np.abs(tu - v_u), axis=1),
                                keep * np.max(np.abs(td - v_d), axis=1),
                                keep * np.abs(t_lat - v_lat), np.abs(t_g - v_g)])
    return (v_u_new, v_d_new, v_lat_new, v_g_new), change


def _station_induced(rotor, state, grid, vinf):
    """Induced velocity seen by the blade at each station (x k_induced).

    ``(1 - beta)`` times the DMST value plus ``beta`` times the single-disc value,
    ``beta`` = :func:`recirculation_weight`.
    """
    v_u, v_d, v_lat, v_g = state
    _, b_up, b_dn = grid
    v_grid = v_u @ b_up.T + (2.0 * v_u + v_d) @ b_dn.T
    beta = recirculation_weight(vinf, rotor.k_induced * v_g, rotor.recirculation_chi)[:, None]
    return rotor.k_induced * ((1.0 - beta) * (v_grid + v_lat[:, None]) + beta * v_g[:, None])


def _wake_angle(rotor, vinf, state, area, phiw_old):
    """Through-flow angle: direction of V_inf + mean induced velocity at the upstream half
    (the DMST and single-disc values blended as in :func:`_station_induced`)."""
    v_u, _, v_lat, v_g = state
    vbar = (v_u * area[None, :]).sum(axis=1) / area.sum()
    beta = recirculation_weight(vinf, rotor.k_induced * v_g, rotor.recirculation_chi)
    w = vinf + rotor.k_induced * ((1.0 - beta) * (vbar + v_lat) + beta * v_g)
    return np.where(np.abs(w) > 1.0e-9, np.angle(w), phiw_old)
