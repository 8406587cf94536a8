"""``mpc.backend: c``: the closed loop flown through the exported C library (ctypes).

:class:`CNMPC` and :class:`CEKF` stand in for :class:`~cyclo_ocp.nmpc.controller.NMPC`
and :class:`~cyclo_ocp.nmpc.estimator.CurrentEKF` in :func:`~cyclo_ocp.nmpc.loop.run_loop`
(the same attributes and calls), each call one function of ``libcmpc.so``
(:mod:`cyclo_ocp.nmpc.export`). The plan (``X``, ``U``, ``u_prev``) and the estimate are
numpy views of the library's own memory, so nothing is copied between the steps.
"""

from __future__ import annotations

import ctypes
import time

import numpy as np

from ..names import NX
from .controller import StepInfo
from .estimator import AugmentedState

_D = ctypes.POINTER(ctypes.c_double)


def _ptr(a: np.ndarray | None):
    if a is None:
        return None
    return a.ctypes.data_as(_D)


def _dense(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


class CLibrary:
    """``libcmpc.so`` (a loaded ``ctypes.CDLL``) with its functions typed, one context initialised."""

    def __init__(self, lib: ctypes.CDLL):
        lib.cmpc_init.restype = ctypes.c_void_p
        lib.cmpc_free.argtypes = [ctypes.c_void_p]
        for name in ("cmpc_plan_X", "cmpc_plan_U", "cmpc_u_prev", "cmpc_bounds", "cmpc_ekf_z", "cmpc_ekf_P"):
            getattr(lib, name).restype = _D
            getattr(lib, name).argtypes = [ctypes.c_void_p]
        lib.cmpc_rti.restype = ctypes.c_int
        lib.cmpc_rti.argtypes = [ctypes.c_void_p, _D, _D, _D, _D, _D, _D]
        lib.cmpc_initialise.argtypes = [ctypes.c_void_p, _D, _D]
        lib.cmpc_shift.argtypes = [ctypes.c_void_p, _D]
        lib.cmpc_qp_shift.argtypes = [ctypes.c_void_p]
        lib.cmpc_qp_iterations.restype = ctypes.c_int
        lib.cmpc_qp_iterations.argtypes = [ctypes.c_void_p]
        lib.cmpc_set_qp_warm_start.argtypes = [ctypes.c_void_p, ctypes.c_int]
        lib.cmpc_ekf_reset.argtypes = [ctypes.c_void_p, _D, _D]
        lib.cmpc_ekf_update.argtypes = [ctypes.c_void_p, _D]
        lib.cmpc_ekf_predict.argtypes = [ctypes.c_void_p, _D, _D]
        lib.cmpc_set_cp_fault.argtypes = [ctypes.c_void_p, ctypes.c_int]
        lib.cmpc_arena_high_water.restype = ctypes.c_long
        self.lib = lib
        self.ctx = lib.cmpc_init()
        if not self.ctx:
            raise RuntimeError(f"cmpc_init failed (out of memory) in {lib._name}")

    def view(self, name: str, n: int) -> np.ndarray:
        return np.ctypeslib.as_array(getattr(self.lib, name)(self.ctx), shape=(n,))

    def __del__(self):
        if getattr(self, "ctx", None):
            self.lib.cmpc_free(self.ctx)
            self.ctx = None


class CNMPC:
    """The NMPC's interface on the C library (real-time iteration only)."""

    def __init__(self, nmpc, lib: CLibrary):
        self.m, self.s, self.N, self.nu = nmpc.m, nmpc.s, nmpc.N, nmpc.nu
        self.scale = nmpc.scale
        self.nzv, self.ncv = nmpc.nzv, nmpc.ncv
        self.c = lib
        N, nu, ncp = self.N, self.nu, self.m.n_cp
        self._X = lib.view("cmpc_plan_X", NX * (N + 1)).reshape(N + 1, NX)
        self._U = lib.view("cmpc_plan_U", nu * N).reshape(N, nu)
        self._u_prev = lib.view("cmpc_u_prev", nu)
        b = lib.view("cmpc_bounds", 2 * nu + 2 * ncp)
        self.lo, self.hi = b[:nu], b[nu:2 * nu]
        self.omega_max, self.health = b[2 * nu:2 * nu + ncp], b[2 * nu + ncp:]
        self.lo[:], self.hi[:] = nmpc.lo, nmpc.hi
        self.omega_max[:], self.health[:] = nmpc.omega_max, nmpc.health
        self._u = np.zeros(nu)
        self._cost = ctypes.c_double(0.0)
        self._started = False

    # the plan, as the loop reads and writes it
    @property
    def X(self):
        return self._X if self._started else None

    @property
    def U(self):
        return self._U if self._started else None

    @property
    def u_prev(self):
        return self._u_prev

    @u_prev.setter
    def u_prev(self, value):
        self._u_prev[:] = value

    def initialise(self, x_hat, u_guess=None):
        ug = None if u_guess is None else _dense(u_guess)
        self.c.lib.cmpc_initialise(self.c.ctx, _ptr(_dense(x_hat)), _ptr(ug))
        self._started = True

    def control(self, x_hat, P, Xref, Uref=None):
        """One RTI step in C; ``StepInfo.prep_s`` is the whole step (not split in C)."""
        if self.s.mode != "rti":
            raise ValueError("the C backend runs the real-time iteration only")
        x_hat, P, Xref = _dense(x_hat), _dense(P), _dense(Xref)
        Uref = None if Uref is None else _dense(Uref)
        t0 = time.perf_counter()
        rc = self.c.lib.cmpc_rti(self.c.ctx, _ptr(x_hat), _ptr(P), _ptr(Xref), _ptr(Uref), _ptr(self._u),
                                 ctypes.byref(self._cost))
        dt = time.perf_counter() - t0
        ok = rc == 0
        info = StepInfo(ok, "ok" if ok else f"cmpc_rti returned {rc}", 1, dt, 0.0, 0.0, 0.0,
                        self._cost.value if ok else float("nan"))
        return (self._u.copy() if ok else None), info

    def shift(self, P_last=None):
        p = P_last if P_last is not None else self.m.stage_parameters(np.zeros(3), np.zeros(3))
        self.c.lib.cmpc_shift(self.c.ctx, _ptr(_dense(p)))

    def set_cp_fault(self, index: int) -> None:
        self.c.lib.cmpc_set_cp_fault(self.c.ctx, int(index))


class CEKF(AugmentedState):
    """The current EKF's interface on the C library."""

    def __init__(self, ekf, lib: CLibrary):
        self.m, self.s = ekf.m, ekf.s
        self.c = lib
        self.z = lib.view("cmpc_ekf_z", NX + 3)
        self.P = lib.view("cmpc_ekf_P", (NX + 3) ** 2).reshape(NX + 3, NX + 3)

    def reset(self, x0, current_guess=(0.0, 0.0, 0.0)):
        self.c.lib.cmpc_ekf_reset(self.c.ctx, _ptr(_dense(x0)), _ptr(_dense(current_guess)))

    def predict(self, u, v_wave=np.zeros(3), a_wave=np.zeros(3), health=None):
        p = self.m.stage_parameters(self.current + v_wave, a_wave, health)
        self.c.lib.cmpc_ekf_predict(self.c.ctx, _ptr(_dense(u)), _ptr(_dense(p)))

    def update(self, y):
        self.c.lib.cmpc_ekf_update(self.c.ctx, _ptr(_dense(y)))


def c_parts(nmpc, ekf, flags=None):
    """``(CNMPC, CEKF, build info)`` on the cached compiled library of ``nmpc`` and ``ekf``."""
    from .export import EXPORT_FLAGS, cached_library

    handle, info = cached_library(nmpc, ekf, EXPORT_FLAGS if flags is None else tuple(flags))
    lib = CLibrary(handle)
    return CNMPC(nmpc, lib), CEKF(ekf, lib), info
