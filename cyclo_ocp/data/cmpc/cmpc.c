/* cmpc: the step API of cmpc.h around the CasADi-generated functions of cmpc_gen.c
 * (cg_rti: the QP data of one real-time iteration; cg_shift, cg_ekf_predict, cg_ekf_update)
 * and the QP solver call of cmpc_qp.c. Written by cyclo_ocp; see cmpc.h. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "cmpc.h"
#include "cmpc_gen.h"
#include "cmpc_qp.h"

#define NX CMPC_NX
#define NU CMPC_NU
#define NH CMPC_N
#define NP CMPC_NP
#define NCP CMPC_NCP
#define NZ CMPC_NZ
#define QN CMPC_QP_VARIABLES
#define QM (CMPC_QP_VARIABLES + CMPC_QP_ROWS)
#define NV (CMPC_NB * CMPC_NU)
#define NM ((NX + 1) * NH)        /* rows of the least-squares residuals' condensed Jacobian */
#define NFIX CMPC_QP_FIXED_ROWS   /* the octagon and rate rows (constants), above the soft rows */

/* ---- the QP solver's arena (cmpc_alloc.h): bump allocation, reset before each QP */
static unsigned char* arena = 0;
static size_t arena_used = 0, arena_cap = 0, arena_hw = 0;

void* cmpc_arena_alloc(size_t n) {
  size_t start = (arena_used + 15u) & ~(size_t)15u;
  if (!arena || start + n > arena_cap) return 0;
  arena_used = start + n;
  if (arena_used > arena_hw) arena_hw = arena_used;
  return arena + start;
}
void cmpc_arena_free(void* p) { (void)p; }
void cmpc_arena_reset(void) { arena_used = 0; }
long cmpc_arena_high_water(void) { return (long)arena_hw; }

typedef int (*cg_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);

struct cmpc {
  double X[NX * (NH + 1)], U[NU * NH], u_prev[NU];
  double bounds[2 * NU + 2 * NCP];          /* lo, hi, omega_max, health */
  double z[NZ], Pc[NZ * NZ];
  double Xn[NX * (NH + 1)], Un[NU * NH], u0[NU], cost, zn[NZ], Pn[NZ * NZ];
  double P[NP * NH], P_last[NP];
  /* the QP of one step (rti_function's outputs) and DAQP's working set between the steps */
  double qM[NM * NV], qMr[NV], qv[NM], qH[QN * QN], qg[QN], qAt[QN * CMPC_QP_ROWS], qlb[QM], qub[QM];
  double Gd[NX * NH], cgap[NX * NH], G[NX * NH * NV], qz[QN];
  int sense[QM], sense_tmp[QM], warm, warm_ok, qp_iter;
  int fresh;
  int mem[4];
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real* w;
};

static const int cp_slots[2 * (NCP > 0 ? NCP : 1)] = CMPC_CP_SLOTS;
static const double lo0[NU] = CMPC_LO, hi0[NU] = CMPC_HI;
static const double wmax0[NCP > 0 ? NCP : 1] = CMPC_OMEGA_MAX;
static const int block_of[NH] = CMPC_BLOCK_OF;
static const int qp_var_perm[QN] = CMPC_QP_VAR_PERM, qp_row_perm[CMPC_QP_ROWS] = CMPC_QP_ROW_PERM;
static const double a_fixed[NFIX > 0 ? NFIX * QN : 1] = CMPC_A_FIXED;   /* row-major */

static void work_size(int (*wk)(casadi_int*, casadi_int*, casadi_int*, casadi_int*),
                      casadi_int* a, casadi_int* r, casadi_int* i, casadi_int* w) {
  casadi_int sa, sr, si, sw;
  wk(&sa, &sr, &si, &sw);
  if (sa > *a) *a = sa;
  if (sr > *r) *r = sr;
  if (si > *i) *i = si;
  if (sw > *w) *w = sw;
}

cmpc_t* cmpc_init(void) {
  casadi_int sa = 0, sr = 0, si = 0, sw = 0;
  cmpc_t* c;
  work_size(cg_rti_work, &sa, &sr, &si, &sw);
  work_size(cg_shift_work, &sa, &sr, &si, &sw);
  work_size(cg_ekf_predict_work, &sa, &sr, &si, &sw);
  work_size(cg_ekf_update_work, &sa, &sr, &si, &sw);
  c = (cmpc_t*)calloc(1, sizeof(cmpc_t));
  if (!c) return 0;
  c->arg = (const casadi_real**)calloc((size_t)sa + 1, sizeof(casadi_real*));
  c->res = (casadi_real**)calloc((size_t)sr + 1, sizeof(casadi_real*));
  c->iw = (casadi_int*)calloc((size_t)si + 1, sizeof(casadi_int));
  c->w = (casadi_real*)calloc((size_t)sw + 1, sizeof(casadi_real));
  if (!arena) {
    arena = (unsigned char*)malloc(CMPC_ARENA_BYTES);
    arena_cap = arena ? CMPC_ARENA_BYTES : 0;
  }
  if (!c->arg || !c->res || !c->iw || !c->w || !arena) { cmpc_free(c); return 0; }
  cg_rti_incref(); cg_shift_incref(); cg_ekf_predict_incref(); cg_ekf_update_incref();
  c->mem[0] = cg_rti_checkout();
  c->mem[1] = cg_shift_checkout();
  c->mem[2] = cg_ekf_predict_checkout();
  c->mem[3] = cg_ekf_update_checkout();
  memcpy(c->bounds, lo0, sizeof lo0);
  memcpy(c->bounds + NU, hi0, sizeof hi0);
  memcpy(c->bounds + 2 * NU, wmax0, NCP * sizeof(double));
  for (int k = 0; k < NCP; ++k) c->bounds[2 * NU + NCP + k] = 1.0;
  c->warm = CMPC_QP_WARM_START;
  memcpy(c->qAt, a_fixed, (size_t)NFIX * QN * sizeof(double));   /* cg_rti writes the soft rows below */
  return c;
}

void cmpc_free(cmpc_t* c) {
  if (!c) return;
  free(c->arg); free(c->res); free(c->iw); free(c->w);
  free(c);
}

double* cmpc_plan_X(cmpc_t* c) { return c->X; }
double* cmpc_plan_U(cmpc_t* c) { return c->U; }
double* cmpc_u_prev(cmpc_t* c) { return c->u_prev; }
double* cmpc_bounds(cmpc_t* c) { return c->bounds; }
double* cmpc_ekf_z(cmpc_t* c) { return c->z; }
double* cmpc_ekf_P(cmpc_t* c) { return c->Pc; }

void cmpc_initialise(cmpc_t* c, const double* x_hat, const double* u_guess) {
  c->warm_ok = 0;
  for (int k = 0; k <= NH; ++k) memcpy(c->X + NX * k, x_hat, NX * sizeof(double));
  for (int i = 0; i < NU; ++i) c->u_prev[i] = u_guess ? u_guess[i] : 0.0;
  for (int k = 0; k < NH; ++k) {
    double* uk = c->U + NU * k;
    memcpy(uk, c->u_prev, NU * sizeof(double));
    for (int j = 0; j < NCP; ++j) {   /* a stopped rotor is a stationary point: spin the guess up */
      int ia = cp_slots[2 * j], ib = cp_slots[2 * j + 1];
      if (hypot(uk[ia], uk[ib]) < CMPC_SPIN_UP) { uk[ia] = CMPC_SPIN_UP; uk[ib] = 0.0; }
    }
  }
}

static int all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
  return 1;
}

int cmpc_rti(cmpc_t* c, const double* x_hat, const double* P, const double* Xref,
             const double* Uref, double* u, double* cost) {
  const double* b = c->bounds;
  const double *lo = b, *hi = b + NU;
  int flag;
  c->arg[0] = x_hat; c->arg[1] = c->X; c->arg[2] = c->U; c->arg[3] = c->u_prev;
  c->arg[4] = P; c->arg[5] = Xref; c->arg[6] = Uref;       /* NULL reads as zeros */
  c->arg[7] = b; c->arg[8] = b + NU; c->arg[9] = b + 2 * NU; c->arg[10] = b + 2 * NU + NCP;
  c->res[0] = c->qM; c->res[1] = c->qH; c->res[2] = c->qv; c->res[3] = c->qg; c->res[4] = c->qAt + QN * NFIX;
  c->res[5] = c->qlb; c->res[6] = c->qub; c->res[7] = c->Gd; c->res[8] = c->cgap; c->res[9] = c->G;
  c->res[10] = &c->cost;
  cg_rti(c->arg, c->res, c->iw, c->w, c->mem[0]);
  /* g = g_rest + M'v on the moves (M column-major: each a contiguous dot product) */
  for (int j = 0; j < NV; ++j) {
    const double* mj = c->qM + NM * j;
    double s = 0.0;
    for (int r = 0; r < NM; ++r) s += mj[r] * c->qv[r];
    c->qg[j] += s;
  }
  /* H = Hc + M'M on the moves, row by row of M (each an update of the upper half whose
   * inner loop runs along contiguous memory and vectorises), then mirrored */
  for (int r = 0; r < NM; ++r) {
    double* row = c->qMr;
    for (int i = 0; i < NV; ++i) row[i] = c->qM[r + NM * i];
    for (int j = 0; j < NV; ++j) {
      const double a = row[j];
      double* hj = c->qH + QN * j;
      if (a == 0.0) continue;        /* M is block-lower-triangular: about half its entries are 0 */
      for (int i = 0; i <= j; ++i) hj[i] += a * row[i];
    }
  }
  for (int j = 0; j < NV; ++j)
    for (int i = 0; i < j; ++i) c->qH[j + QN * i] = c->qH[i + QN * j];
  arena_used = 0;
  flag = cmpc_qp_solve(QN, QM, c->qH, c->qg, c->qAt, c->qlb, c->qub, c->sense,
                       c->warm && c->warm_ok, c->qz, &c->qp_iter);
  c->warm_ok = flag == 1 && all_finite(c->qz, QN);
  if (flag != 1) return 1;                                           /* QP failed */
  if (!c->warm_ok) return 2;
  /* the plan: X_{k+1} + (Gam_k dx0 + G_k dV) + c_k, the controls moved by their block's step */
  memcpy(c->Xn, x_hat, NX * sizeof(double));
  for (int k = 0; k < NH; ++k)
    for (int i = 0; i < NX; ++i) {
      int r = NX * k + i;
      double gz = 0.0;
      for (int j = 0; j < NV; ++j) gz += c->G[r + NX * NH * j] * c->qz[j];
      c->Xn[NX * (k + 1) + i] = c->X[NX * (k + 1) + i] + ((c->Gd[r] + gz) + c->cgap[r]);
    }
  for (int k = 0; k < NH; ++k)
    for (int i = 0; i < NU; ++i) {
      double v = c->U[NU * k + i] + c->qz[NU * block_of[k] + i];
      c->Un[NU * k + i] = v < lo[i] ? lo[i] : (v > hi[i] ? hi[i] : v);
    }
  memcpy(c->u0, c->Un, NU * sizeof(double));
  if (!all_finite(c->Xn, NX * (NH + 1)) || !all_finite(c->Un, NU * NH)) return 2;
  memcpy(c->X, c->Xn, sizeof c->X);
  memcpy(c->U, c->Un, sizeof c->U);
  memcpy(c->u_prev, c->u0, sizeof c->u_prev);
  if (u) memcpy(u, c->u0, sizeof c->u0);
  if (cost) *cost = c->cost;
  return 0;
}

void cmpc_qp_shift(cmpc_t* c) {
  if (!c->warm_ok) return;
  for (int i = 0; i < QN; ++i) c->sense_tmp[i] = c->sense[qp_var_perm[i]];
  for (int i = 0; i < CMPC_QP_ROWS; ++i) c->sense_tmp[QN + i] = c->sense[QN + qp_row_perm[i]];
  memcpy(c->sense, c->sense_tmp, sizeof c->sense);
}

int cmpc_qp_iterations(const cmpc_t* c) { return c->qp_iter; }

void cmpc_set_qp_warm_start(cmpc_t* c, int on) { c->warm = on != 0; }

void cmpc_shift(cmpc_t* c, const double* p_last) {
  c->arg[0] = c->X; c->arg[1] = c->U; c->arg[2] = p_last;
  c->res[0] = c->Xn; c->res[1] = c->Un;
  cg_shift(c->arg, c->res, c->iw, c->w, c->mem[1]);
  memcpy(c->X, c->Xn, sizeof c->X);
  memcpy(c->U, c->Un, sizeof c->U);
  cmpc_qp_shift(c);
}

void cmpc_ekf_reset(cmpc_t* c, const double* x0, const double* current) {
  memcpy(c->z, x0, NX * sizeof(double));
  for (int i = 0; i < 3; ++i) c->z[NX + i] = current ? current[i] : 0.0;
  memset(c->Pc, 0, sizeof c->Pc);
  for (int i = 0; i < NZ; ++i) c->Pc[i * NZ + i] = i < NX ? CMPC_EKF_P0_STATE : CMPC_EKF_P0_CURRENT;
}

static void ekf_store(cmpc_t* c) {
  memcpy(c->z, c->zn, sizeof c->z);
  memcpy(c->Pc, c->Pn, sizeof c->Pc);
}

void cmpc_ekf_update(cmpc_t* c, const double* y) {
  c->arg[0] = c->z; c->arg[1] = c->Pc; c->arg[2] = y;
  c->res[0] = c->zn; c->res[1] = c->Pn;
  cg_ekf_update(c->arg, c->res, c->iw, c->w, c->mem[3]);
  ekf_store(c);
}

void cmpc_ekf_predict(cmpc_t* c, const double* u, const double* p) {
  c->arg[0] = c->z; c->arg[1] = c->Pc; c->arg[2] = u; c->arg[3] = p;
  c->res[0] = c->zn; c->res[1] = c->Pn;
  cg_ekf_predict(c->arg, c->res, c->iw, c->w, c->mem[2]);
  ekf_store(c);
}

void cmpc_reset(cmpc_t* c, const double* y0, const double* u_guess) {
  cmpc_ekf_reset(c, y0, 0);
  cmpc_initialise(c, c->z, u_guess);
  c->fresh = 1;
}

static void stage_parameters(const cmpc_t* c, const double* v, const double* a, double* p) {
  for (int i = 0; i < 3; ++i) {
    p[i] = c->z[NX + i] + (v ? v[i] : 0.0);
    p[3 + i] = a ? a[i] : 0.0;
  }
  for (int k = 0; k < NCP; ++k) p[6 + k] = c->bounds[2 * NU + NCP + k];
}

int cmpc_step(cmpc_t* c, const double* y, const double* wave, const double* Xref,
              const double* Uref, double* u) {
  double x_hat[NX];
  if (!c->fresh) cmpc_ekf_update(c, y);
  c->fresh = 0;
  for (int k = 0; k < NH; ++k)
    stage_parameters(c, wave ? wave + 6 * k : 0, wave ? wave + 6 * k + 3 : 0, c->P + NP * k);
  memcpy(c->P_last, c->P + NP * (NH - 1), sizeof c->P_last);
  memcpy(x_hat, c->z, sizeof x_hat);
  return cmpc_rti(c, x_hat, c->P, Xref, Uref, u, 0);
}

void cmpc_advance(cmpc_t* c, const double* u_applied, const double* wave_v, const double* wave_a) {
  double p[NP];
  stage_parameters(c, wave_v, wave_a, p);
  cmpc_ekf_predict(c, u_applied, p);
  memcpy(c->u_prev, u_applied, sizeof c->u_prev);   /* the rate limits start from what was applied */
  cmpc_shift(c, c->P_last);
}

void cmpc_set_cp_fault(cmpc_t* c, int k) {
  if (k < 0 || k >= NCP) return;
  for (int s = 0; s < 2; ++s) {
    int i = cp_slots[2 * k + s];
    c->bounds[i] = -CMPC_FAULT_BOX;
    c->bounds[NU + i] = CMPC_FAULT_BOX;
    for (int j = 0; j < NH; ++j) c->U[NU * j + i] = 0.0;
    c->u_prev[i] = 0.0;
  }
  c->bounds[2 * NU + k] = CMPC_FAULT_BOX;
  c->bounds[2 * NU + NCP + k] = 0.0;
}
