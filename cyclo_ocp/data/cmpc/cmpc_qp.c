/* cmpc_qp: DAQP 0.5.0 called directly (cmpc_qp.h), so that the working set of one sample can
 * start the next (a warm start; CasADi's conic interface always starts DAQP cold). */
#include "cmpc_qp.h"
#include "api.h"

#define SENSE_ACTIVE 1
#define SENSE_LOWER 2
#define SENSE_EQUALITY 5   /* active and immutable */

static int solve_once(int n, int m, const double* H, const double* f, const double* A,
                      const double* bl, const double* bu, int* sense, double* x, int* iterations) {
  DAQPProblem qp;
  DAQPSettings settings;
  DAQPWorkspace work = {0};
  DAQPResult res = {0};
  int flag, i;
#ifdef CMPC_QP_BEFORE_SOLVE
  CMPC_QP_BEFORE_SOLVE();
#endif
  daqp_default_settings(&settings);
  settings.primal_tol = 1e-9;
  qp.n = n; qp.m = m; qp.ms = n;
  qp.H = (double*)H; qp.f = (double*)f; qp.A = (double*)A;
  qp.blower = (double*)bl; qp.bupper = (double*)bu; qp.sense = sense;
  work.settings = &settings;
  res.x = x;
  res.lam = 0;
  flag = setup_daqp(&qp, &work, 0);
  if (flag < 0) { free_daqp_ldp(&work); return flag; }   /* DAQP freed its workspace, not always its LDP */
  daqp_solve(&res, &work);
  /* the final working set, for the next call */
  for (i = 0; i < m; ++i) sense[i] = (bl[i] == bu[i]) ? SENSE_EQUALITY : 0;
  for (i = 0; i < work.n_active; ++i) {
    int j = work.WS[i];
    if (sense[j] != SENSE_EQUALITY) sense[j] = SENSE_ACTIVE | (work.sense[j] & SENSE_LOWER);
  }
  if (iterations) *iterations = res.iter;
  work.settings = 0;
  free_daqp_workspace(&work);
  free_daqp_ldp(&work);
  return res.exitflag;
}

int cmpc_qp_solve(int n, int m, const double* H, const double* f, const double* A,
                  const double* bl, const double* bu, int* sense, int warm,
                  double* x, int* iterations) {
  int i, flag;
  for (i = 0; i < m; ++i) {
    int s = warm ? (sense[i] & (SENSE_ACTIVE | SENSE_LOWER)) : 0;
    if (bl[i] == bu[i]) s = SENSE_EQUALITY;
    else if ((s & SENSE_ACTIVE) && !(s & SENSE_LOWER) && !(bu[i] < 1e30)) s = 0;   /* no upper bound */
    else if ((s & SENSE_ACTIVE) && (s & SENSE_LOWER) && !(bl[i] > -1e30)) s = 0;  /* no lower bound */
    sense[i] = s;
  }
  flag = solve_once(n, m, H, f, A, bl, bu, sense, x, iterations);
  if (warm && flag < 0) {   /* the warm start refused or failed: cold */
    for (i = 0; i < m; ++i) sense[i] = (bl[i] == bu[i]) ? SENSE_EQUALITY : 0;
    flag = solve_once(n, m, H, f, A, bl, bu, sense, x, iterations);
  }
  return flag;
}
