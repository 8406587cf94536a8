"""Collocation points, polynomial bases and the per-interval collocation matrices.

All schemes are written on the unit interval tau in [0, 1] (t = t_k + h_k * tau) in one
common linear form so the transcription does not need to know which scheme it uses.
With the interval's *node* states ``X = [x(0), x(tau_1), ..., x(tau_m)]`` (nx x (m+1)) and
the dynamics evaluated at the same nodes ``F = [f_0, ..., f_m]``, the collocation defects are::

    X @ A - h * F @ W = 0          (nx x m)
    x(1)  = X @ end                (state at the interval end)
    int_0^h L dt ~= h * (L_nodes @ quad)

* Legendre-Gauss-Radau (right Radau, tau_m = 1) and Legendre-Gauss: the state is the
  degree-K Lagrange polynomial through ``[0, tau_1..tau_K]``; ``A[r, j] = l_r'(tau_j)``,
  ``W`` selects f at tau_j, ``quad`` are the Gauss/Radau weights (Betts 2010, sec. 4.5;
  Kelly 2017, sec. 9; Garg et al. 2010). Orders at mesh points: Radau 2K-1, Gauss 2K;
  stage order K.
* Hermite-Simpson (separated form, Betts 2010 eq. 4.104-4.105; Kelly 2017 sec. 4)::

      x_m = (x_0 + x_1) / 2 + h / 8 * (f_0 - f_1)
      x_1 = x_0 + h / 6 * (f_0 + 4 f_m + f_1)

  nodes ``[0, 1/2, 1]``; the state is the cubic Hermite polynomial through
  (x_0, f_0), (x_1, f_1); order 4 at mesh points, 3 in between.

Controls live at the nodes where f is evaluated (``unodes``): the collocation points for
Radau/Gauss, ``[0, 1/2, 1]`` for Hermite-Simpson.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

import numpy as np
from numpy.polynomial import legendre as npleg

SCHEMES = ("radau", "legendre", "hermite-simpson")
_ALIASES = {
    "radau": "radau",
    "lgr": "radau",
    "legendre": "legendre",
    "gauss": "legendre",
    "lg": "legendre",
    "hermite-simpson": "hermite-simpson",
    "hermite_simpson": "hermite-simpson",
    "hs": "hermite-simpson",
}


# --------------------------------------------------------------------------- points
def legendre_gauss_points(degree: int) -> np.ndarray:
    """Legendre-Gauss points on (0, 1): roots of P_K mapped from [-1, 1].

    Parameters
    ----------
    degree : int
        Number of points K >= 1.

    Returns
    -------
    numpy.ndarray
        Sorted points, shape (K,).
    """
    s, _ = npleg.leggauss(int(degree))
    return np.sort((s + 1.0) / 2.0)


def legendre_gauss_radau_points(degree: int) -> np.ndarray:
    """Right-sided Legendre-Gauss-Radau points on (0, 1], last point exactly 1.

    The flipped LGR points are the roots of P_{K-1}(s) - P_K(s) on [-1, 1].

    Parameters
    ----------
    degree : int
        Number of points K >= 1.

    Returns
    -------
    numpy.ndarray
        Sorted points, shape (K,), ``tau[-1] == 1``.
    """
    k = int(degree)
    if k == 1:
        return np.array([1.0])
    coeffs = np.zeros(k + 1)
    coeffs[k - 1], coeffs[k] = 1.0, -1.0
    s = np.sort(np.real(npleg.legroots(coeffs)))
    tau = (s + 1.0) / 2.0
    tau[-1] = 1.0  # the root s = 1 is exact; remove round-off
    return tau


# --------------------------------------------------------------------------- bases
def lagrange_factors(nodes, r: int, t):
    """``l_r(t) = prod_{s != r} (t - z_s) / (z_r - z_s)`` for numbers, arrays or CasADi symbols."""
    z = np.asarray(nodes, dtype=float)
    out = 1.0
    for s in range(z.size):
        if s != r:
            out = out * (t - z[s]) / (z[r] - z[s])
    return out


def lagrange_basis(nodes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Lagrange basis polynomials through ``nodes`` evaluated at ``t``.

    Returns
    -------
    numpy.ndarray
        ``L[i, r] = l_r(t_i)``, shape (len(t), len(nodes)).
    """
    z = np.asarray(nodes, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    return np.column_stack([np.broadcast_to(lagrange_factors(z, r, t), t.shape) for r in range(z.size)]) \
        if z.size else np.ones((t.size, 0))


def lagrange_basis_derivative(nodes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Derivatives d l_r / d tau of the Lagrange basis through ``nodes`` at ``t``.

    Returns
    -------
    numpy.ndarray
        ``dL[i, r] = l_r'(t_i)``, shape (len(t), len(nodes)).
    """
    z = np.asarray(nodes, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m = z.size
    out = np.zeros((t.size, m))
    for r in range(m):
        for q in range(m):
            if q == r:
                continue
            term = np.full(t.size, 1.0 / (z[r] - z[q]))
            for s in range(m):
                if s not in (r, q):
                    term *= (t - z[s]) / (z[r] - z[s])
            out[:, r] += term
    return out


def lagrange_integrals(nodes: np.ndarray) -> np.ndarray:
    """Integrals over [0, 1] of the Lagrange basis through ``nodes`` (quadrature weights)."""
    z = np.asarray(nodes, dtype=float)
    # Gauss quadrature with ceil((deg+1)/2) points is exact for the degree len(z)-1 basis.
    s, w = npleg.leggauss(z.size // 2 + 2)
    return (w / 2.0) @ lagrange_basis(z, (s + 1.0) / 2.0)


def hermite_cubic(tau: np.ndarray, x0, x1, f0, f1, h: float):
    """Cubic Hermite polynomial on tau in [0, 1] and its time derivative.

    Parameters
    ----------
    tau : array_like, shape (n,)
        Local times.
    x0, x1 : array_like, shape (nx,) or (n, nx)
        End values (one interval, or one row per evaluation point).
    f0, f1 : array_like, shape (nx,) or (n, nx)
        End time derivatives dx/dt (per second).
    h : float or array_like, shape (n,)
        Interval length(s) (s).

    Returns
    -------
    x, xdot : numpy.ndarray, shape (n, nx)
    """
    s = np.atleast_1d(np.asarray(tau, dtype=float))[:, None]
    h = np.asarray(h, dtype=float)
    h = h[:, None] if h.ndim == 1 else h
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    x = h00 * x0 + h10 * h * f0 + h01 * x1 + h11 * h * f1
    d00, d10 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1
    d01, d11 = -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    xdot = (d00 * x0 + d01 * x1) / h + d10 * f0 + d11 * f1
    return x, xdot


# --------------------------------------------------------------------------- scheme
@dataclass(frozen=True)
class CollocationScheme:
    """Per-interval collocation data on the unit interval (see module docstring).

    Attributes
    ----------
    name : str
        ``'radau'``, ``'legendre'`` or ``'hermite-simpson'``.
    degree : int
        Number of collocation points K (Radau/Gauss); 3 (the cubic) for Hermite-Simpson.
    tau : numpy.ndarray, shape (m,)
        Points where the state is a decision variable besides tau = 0.
    A, W : numpy.ndarray, shape (m+1, m)
        Defect matrices: ``X @ A - h * F @ W = 0``.
    end : numpy.ndarray, shape (m+1,)
        Weights giving x(1) from the node states.
    quad : numpy.ndarray, shape (m+1,)
        Quadrature weights over the nodes (sum to 1).
    unodes : numpy.ndarray
        Nodes where f, L and the controls are evaluated.
    f_index : numpy.ndarray of int
        Indices of ``unodes`` among the nodes ``[0, *tau]``.
    path_uindex : numpy.ndarray of int
        For each ``tau[j]``, the index of the same point in ``unodes``.
    order_mesh : int
        Theoretical order of the global error at mesh points.
    """

    name: str
    degree: int
    tau: np.ndarray
    A: np.ndarray
    W: np.ndarray
    end: np.ndarray
    quad: np.ndarray
    unodes: np.ndarray
    f_index: np.ndarray
    path_uindex: np.ndarray
    order_mesh: int
    nodes: np.ndarray = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "nodes", np.concatenate([[0.0], self.tau]))

    @property
    def n_colloc(self) -> int:
        """Number of state decision vectors per interval besides the mesh state."""
        return self.tau.size

    @property
    def end_is_node(self) -> bool:
        """True when tau = 1 is a collocation point (Radau, Hermite-Simpson)."""
        return bool(np.isclose(self.tau[-1], 1.0))

    # ---- control polynomial (continuous controls) --------------------------------
    def control_weights(self, tau) -> np.ndarray:
        """Weights on the control node values giving u(tau), shape (len(tau), n_unodes)."""
        return lagrange_basis(self.unodes, tau)


def _lagrange_scheme(name: str, degree: int) -> CollocationScheme:
    if degree < 1:
        raise ValueError("collocation degree must be >= 1")
    tau = legendre_gauss_radau_points(degree) if name == "radau" else legendre_gauss_points(degree)
    nodes = np.concatenate([[0.0], tau])
    A = lagrange_basis_derivative(nodes, tau).T  # A[r, j] = l_r'(tau_j)
    W = np.vstack([np.zeros((1, degree)), np.eye(degree)])
    end = lagrange_basis(nodes, [1.0])[0]
    # Gauss / Radau quadrature uses only the collocation points (node 0 weight zero).
    quad = np.concatenate([[0.0], lagrange_integrals(tau)])
    order = 2 * degree - 1 if name == "radau" else 2 * degree
    idx = np.arange(degree)
    return CollocationScheme(name, degree, tau, A, W, end, quad, tau.copy(), idx + 1, idx, order)


def _hermite_simpson_scheme() -> CollocationScheme:
    tau = np.array([0.5, 1.0])
    A = np.array([[-0.5, -1.0], [1.0, 0.0], [-0.5, 1.0]])
    W = np.array([[1 / 8, 1 / 6], [0.0, 4 / 6], [-1 / 8, 1 / 6]])
    end = np.array([0.0, 0.0, 1.0])
    quad = np.array([1 / 6, 4 / 6, 1 / 6])  # Simpson's rule
    unodes = np.array([0.0, 0.5, 1.0])
    return CollocationScheme(
        "hermite-simpson", 3, tau, A, W, end, quad, unodes, np.arange(3), np.array([1, 2]), 4
    )


def make_scheme(name: str = "radau", degree: int | None = 3) -> CollocationScheme:
    """Build a collocation scheme.

    Parameters
    ----------
    name : str
        ``'radau'`` (default, aliases ``'lgr'``), ``'legendre'`` (``'gauss'``) or
        ``'hermite-simpson'`` (``'hs'``).
    degree : int, optional
        Number of collocation points for Radau/Gauss (default 3). Hermite-Simpson is
        always the cubic scheme; only ``None`` or 3 are accepted for it.

    Returns
    -------
    CollocationScheme
    """
    key = _ALIASES.get(str(name).lower())
    if key is None:
        raise ValueError(f"unknown collocation scheme {name!r}; choose from {SCHEMES}")
    if key == "hermite-simpson":
        if degree not in (None, 3):
            raise ValueError("Hermite-Simpson is the cubic scheme; degree must be 3 or None")
        return _hermite_simpson_scheme()
    return _lagrange_scheme(key, 3 if degree is None else int(degree))


def uniform_mesh(n_intervals: int) -> np.ndarray:
    """Mesh fractions of ``n_intervals`` equal intervals (sum to 1)."""
    return np.full(int(n_intervals), 1.0 / int(n_intervals))


def normalize_mesh(mesh) -> np.ndarray:
    """Validate mesh fractions (all positive) and rescale them to sum exactly to 1."""
    m = np.asarray(mesh, dtype=float).ravel()
    if m.size < 1 or np.any(m <= 0) or not np.all(np.isfinite(m)):
        raise ValueError("mesh fractions must be positive and finite")
    if abs(m.sum() - 1.0) > 1e-6:
        raise ValueError(f"mesh fractions must sum to 1 (got {m.sum():.8g})")
    return m / m.sum()


# --------------------------------------------------------------------------- control parameterisation
def bernstein_basis(degree: int, t) -> np.ndarray:
    """Bernstein polynomials ``b_r(t) = C(d, r) t^r (1 - t)^(d - r)`` on [0, 1].

    Returns
    -------
    numpy.ndarray
        ``B[i, r] = b_r(t_i)``, shape (len(t), degree + 1).
    """
    d = int(degree)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    return np.column_stack([comb(d, r) * t**r * (1.0 - t) ** (d - r) for r in range(d + 1)])


def bernstein_basis_derivative(degree: int, t) -> np.ndarray:
    """``d b_r / dt = d (b_{r-1, d-1} - b_{r, d-1})``, shape (len(t), degree + 1)."""
    d = int(degree)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if d == 0:
        return np.zeros((t.size, 1))
    low = np.hstack([np.zeros((t.size, 1)), bernstein_basis(d - 1, t), np.zeros((t.size, 1))])
    return d * (low[:, :-1] - low[:, 1:])


@dataclass(frozen=True)
class ControlBasis:
    """How the control varies inside an interval: ``u(tau) = C @ b(tau)``, tau in [0, 1].

    ``'constant'``: one value per interval. ``'bernstein'``: a polynomial of ``degree`` in
    Bernstein form; its coefficients are the decision variables and are bounded by the
    control bounds, so by the convex-hull property ``u_lb <= u(tau) <= u_ub`` holds at
    every tau, not only at the nodes (Farouki 2012, "The Bernstein polynomial basis: a
    centennial retrospective", sec. 2). The end values are the first and last
    coefficients, so continuity across mesh points is one linear equality. ``'lagrange'``
    (read-only, older solution files): the interpolating polynomial through ``nodes``.

    Attributes
    ----------
    kind : {'constant', 'bernstein', 'lagrange'}
    degree : int
    nodes : tuple of float
        Lagrange nodes (only for ``'lagrange'``).
    """

    kind: str
    degree: int = 0
    nodes: tuple = ()

    @property
    def n_coef(self) -> int:
        return len(self.nodes) if self.kind == "lagrange" else (1 if self.kind == "constant" else self.degree + 1)

    def values(self, tau) -> np.ndarray:
        """Basis values, shape (len(tau), n_coef)."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        if self.kind == "constant":
            return np.ones((tau.size, 1))
        if self.kind == "lagrange":
            return lagrange_basis(np.asarray(self.nodes), tau)
        return bernstein_basis(self.degree, tau)

    def derivatives(self, tau) -> np.ndarray:
        """d b / d tau, shape (len(tau), n_coef)."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        if self.kind == "constant":
            return np.zeros((tau.size, 1))
        if self.kind == "lagrange":
            return lagrange_basis_derivative(np.asarray(self.nodes), tau)
        return bernstein_basis_derivative(self.degree, tau)

    def symbolic(self, tau):
        """Basis values as a CasADi column of the symbol ``tau`` (for integrators)."""
        import casadi as ca

        if self.kind == "constant":
            return ca.DM.ones(1)
        if self.kind == "lagrange":
            return ca.vertcat(*[lagrange_factors(self.nodes, r, tau) for r in range(len(self.nodes))])
        d = self.degree
        return ca.vertcat(*[comb(d, r) * tau**r * (1 - tau) ** (d - r) for r in range(d + 1)])

    def fit_points(self) -> np.ndarray:
        """Interior points at which samples determine the coefficients (n_coef of them)."""
        n = self.n_coef
        return (np.arange(n) + 0.5) / n

    def greville(self) -> np.ndarray:
        """Abscissae associated with the coefficients (r / d; the midpoint for a constant)."""
        if self.kind == "constant":
            return np.array([0.0])
        if self.kind == "lagrange":
            return np.asarray(self.nodes, float)
        return np.arange(self.degree + 1) / max(self.degree, 1)
