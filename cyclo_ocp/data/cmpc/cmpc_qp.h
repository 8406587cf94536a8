/* cmpc_qp: one dense QP by DAQP 0.5.0, cold or warm-started from a working set.
 * Written by cyclo_ocp; used by the C library (cmpc.c) and by the Python backend (ctypes). */
#ifndef CMPC_QP_H
#define CMPC_QP_H

/* min 0.5 x'Hx + f'x  s.t.  bl <= [x; A x] <= bu, with the first n of the m rows the simple
 * bounds of x. H (n x n) and A ((m - n) x n) dense, row-major; infinite bounds as +-inf.
 *
 * sense (m ints): on entry, with warm != 0, the working set to start from (bit 1: active,
 * bit 2: at its lower bound), as returned by the previous call (shifted by the caller if it
 * wants); on return, the final working set in the same form. Rows with bl == bu are held as
 * equalities. A warm start that DAQP refuses (an overdetermined initial set) is retried cold.
 * Returns DAQP's exit flag (1: optimal); x (n) the solution, iterations the active-set
 * iterations (may be NULL). Settings: DAQP's defaults with primal_tol 1e-9 (as CasADi's
 * conic('daqp') sets them). */
int cmpc_qp_solve(int n, int m, const double* H, const double* f, const double* A,
                  const double* bl, const double* bu, int* sense, int warm,
                  double* x, int* iterations);

#endif
