/* one_link_slotine_li_composite_bgf.c — see one_link_slotine_li_composite_bgf.h for the API, the laws and their discretization. */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "one_link_slotine_li_composite_bgf.h"
#include "one_link_kernels.h"

#define N 1
#define M 1
#define MR 1  /* real number of adapted parameters (M is at least 1 for array sizes) */
#define NM (N > M ? N : M)
#define SYM_RTOL 1e-10

static void kernel(int (*f)(const double **, double **, long *, double *, int),
                   const double **arg, double **res, one_link_slotine_li_composite_bgf_state *st)
{
  (void)f(arg, res, st->iw, st->w, 0);
}

/* Yᵀs (or Y_mᵀs for the K_d = λĤ law) by one reverse-mode pass, never forming Y */
static void yts(one_link_slotine_li_composite_bgf_state *st, const double *q, const double *qd, const double *qdr,
                const double *qddr, const double *s, double *out)
{
  const double *arg[6];
  double *res[2];
  arg[0] = q; arg[1] = qd; arg[2] = qdr; arg[3] = qddr; arg[4] = s;
  res[0] = out;
  kernel(one_link_Yts, arg, res, st);
}

/* y = A x, A row-major r×c */
static void matvec(int r, int c, const double *A, const double *x, double *y)
{
  int i, j;
  for (i = 0; i < r; ++i) {
    double acc = 0.0;
    for (j = 0; j < c; ++j) acc += A[i * c + j] * x[j];
    y[i] = acc;
  }
}

/* Cholesky factorization (lower, in place) of an n×n row-major SPD matrix; returns 0 or -1 */
static int cholesky(int n, double *A)
{
  int i, j, k;
  for (j = 0; j < n; ++j) {
    double d = A[j * n + j];
    for (k = 0; k < j; ++k) d -= A[j * n + k] * A[j * n + k];
    if (!(d > 0.0) || !isfinite(d)) return -1;
    d = sqrt(d);
    A[j * n + j] = d;
    for (i = j + 1; i < n; ++i) {
      double v = A[i * n + j];
      for (k = 0; k < j; ++k) v -= A[i * n + k] * A[j * n + k];
      A[i * n + j] = v / d;
    }
  }
  return 0;
}

/* solve L Lᵀ x = b with the Cholesky factor L (lower, row-major) */
static void chol_solve(int n, const double *L, const double *b, double *x)
{
  int i, k;
  for (i = 0; i < n; ++i) {
    double v = b[i];
    for (k = 0; k < i; ++k) v -= L[i * n + k] * x[k];
    x[i] = v / L[i * n + i];
  }
  for (i = n - 1; i >= 0; --i) {
    double v = x[i];
    for (k = i + 1; k < n; ++k) v -= L[k * n + i] * x[k];
    x[i] = v / L[i * n + i];
  }
}

/* solve A x = b for SPD A by Cholesky (L is scratch); returns 0 or -1 */
static int spd_solve(int n, const double *A, double *L, const double *b, double *x)
{
  memcpy(L, A, sizeof(double) * (size_t)(n * n));
  if (cholesky(n, L) != 0) return -1;
  chol_solve(n, L, b, x);
  return 0;
}

/* inverse of an SPD matrix by Cholesky: Ainv = A⁻¹ (both n×n; L is scratch), exactly symmetric */
static int spd_inverse(int n, const double *A, double *L, double *Ainv)
{
  int i, j;
  memcpy(L, A, sizeof(double) * (size_t)(n * n));
  if (cholesky(n, L) != 0) return -1;
  for (j = 0; j < n; ++j) {
    double e[M], x[M];
    for (i = 0; i < n; ++i) e[i] = (i == j) ? 1.0 : 0.0;
    chol_solve(n, L, e, x);
    for (i = 0; i < n; ++i) Ainv[i * n + j] = x[i];
  }
  for (i = 0; i < n; ++i)
    for (j = i + 1; j < n; ++j) {
      double v = 0.5 * (Ainv[i * n + j] + Ainv[j * n + i]);
      Ainv[i * n + j] = v;
      Ainv[j * n + i] = v;
    }
  return 0;
}

/* ‖P‖₂ = λ_max(P) of the symmetric P by cyclic Jacobi rotations (exact to rounding; the
   power method can underestimate it when eigenvalues cluster, which would let BGF overshoot k0) */
static double sym_norm2(const double *P)
{
  double A[M * M];
  int sweep, p, q, i;
  double best;
  memcpy(A, P, sizeof(A));
  for (sweep = 0; sweep < 30; ++sweep) {
    double off = 0.0, diag = 0.0;
    for (p = 0; p < MR; ++p) {
      diag += A[p * MR + p] * A[p * MR + p];
      for (q = p + 1; q < MR; ++q) off += A[p * MR + q] * A[p * MR + q];
    }
    if (!(off > 1e-26 * diag)) break;   /* off-diagonal below 1e-13 of the diagonal */
    for (p = 0; p < MR; ++p)
      for (q = p + 1; q < MR; ++q) {
        double apq = A[p * MR + q], theta, t, cs, sn;
        if (apq == 0.0) continue;
        theta = (A[q * MR + q] - A[p * MR + p]) / (2.0 * apq);
        t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
        cs = 1.0 / sqrt(t * t + 1.0);
        sn = t * cs;
        for (i = 0; i < MR; ++i) {          /* A ← A J (columns p, q) */
          double aip = A[i * MR + p], aiq = A[i * MR + q];
          A[i * MR + p] = cs * aip - sn * aiq;
          A[i * MR + q] = sn * aip + cs * aiq;
        }
        for (i = 0; i < MR; ++i) {          /* A ← Jᵀ A (rows p, q) */
          double api = A[p * MR + i], aqi = A[q * MR + i];
          A[p * MR + i] = cs * api - sn * aqi;
          A[q * MR + i] = sn * api + cs * aqi;
        }
      }
  }
  best = 0.0;
  for (i = 0; i < MR; ++i) if (A[i * MR + i] > best) best = A[i * MR + i];
  return best;
}

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }

/* y = A x for an n×n gain; diagonal gains (detected at init) cost O(n) */
static void gain_mv(int diag, const double *A, const double *x, double *y)
{
  int i;
  if (diag) {
    for (i = 0; i < N; ++i) y[i] = A[i * N + i] * x[i];
  } else {
    matvec(N, N, A, x, y);
  }
}

static int is_diagonal(int n, const double *A)
{
  int i;
  for (i = 0; i < n * n; ++i)
    if (i % (n + 1) != 0 && A[i] != 0.0) return 0;
  return 1;
}

/* y = Γ x for the constant adaptation gain; Γ diagonal (detected at init) costs O(m) */
static void gamma_times(const one_link_slotine_li_composite_bgf_state *st, const double *x, double *y)
{
  int i;
  if (st->gamma_diag) {
    for (i = 0; i < MR; ++i) y[i] = st->cfg.Gamma[i * MR + i] * x[i];
  } else {
    matvec(MR, MR, st->cfg.Gamma, x, y);
  }
}

/* 1 if all k values are finite */
static int all_finite(const double *x, int k)
{
  int i;
  for (i = 0; i < k; ++i) if (!isfinite(x[i])) return 0;
  return 1;
}

/* 1 if none of the k values is NaN (±Inf allowed: the parameter bounds) */
static int no_nan(const double *x, int k)
{
  int i;
  for (i = 0; i < k; ++i) if (isnan(x[i])) return 0;
  return 1;
}

/* 0 if the n×n A is symmetric (|A_ij − A_ji| ≤ SYM_RTOL·max|A|) and positive definite
   (Cholesky of the whole symmetrized matrix, not one triangle), else -1 */
static int spd_check(int n, const double *A)
{
  double L[NM * NM], amax = 0.0;
  int i, j;
  for (i = 0; i < n * n; ++i) if (fabs(A[i]) > amax) amax = fabs(A[i]);
  for (i = 0; i < n; ++i)
    for (j = i + 1; j < n; ++j)
      if (fabs(A[i * n + j] - A[j * n + i]) > SYM_RTOL * amax) return -1;
  for (i = 0; i < n; ++i)
    for (j = 0; j < n; ++j) L[i * n + j] = 0.5 * (A[i * n + j] + A[j * n + i]);
  return cholesky(n, L);
}

/* the state a step changes: saved before it, restored when it is rejected */
static void save(one_link_slotine_li_composite_bgf_state *st)
{
  memcpy(st->bak.s, st->s, sizeof(st->s));
  memcpy(st->bak.a, st->a, sizeof(st->a));
  memcpy(st->bak.e, st->e, sizeof(st->e));
  memcpy(st->bak.fYp, st->fYp, sizeof(st->fYp));
  memcpy(st->bak.fYb, st->fYb, sizeof(st->fYb));
  memcpy(st->bak.fp0, st->fp0, sizeof(st->fp0));
  memcpy(st->bak.fb0, st->fb0, sizeof(st->fb0));
  memcpy(st->bak.ftau, st->ftau, sizeof(st->ftau));
  memcpy(st->bak.pYp, st->pYp, sizeof(st->pYp));
  memcpy(st->bak.pYb, st->pYb, sizeof(st->pYb));
  memcpy(st->bak.pp0, st->pp0, sizeof(st->pp0));
  memcpy(st->bak.pb0, st->pb0, sizeof(st->pb0));
  memcpy(st->bak.W, st->W, sizeof(st->W));
  memcpy(st->bak.Q, st->Q, sizeof(st->Q));
  memcpy(st->bak.P, st->P, sizeof(st->P));
  st->bak.pnorm = st->pnorm;
  st->bak.lambda = st->lambda;
}

static void restore(one_link_slotine_li_composite_bgf_state *st)
{
  memcpy(st->s, st->bak.s, sizeof(st->s));
  memcpy(st->a, st->bak.a, sizeof(st->a));
  memcpy(st->e, st->bak.e, sizeof(st->e));
  memcpy(st->fYp, st->bak.fYp, sizeof(st->fYp));
  memcpy(st->fYb, st->bak.fYb, sizeof(st->fYb));
  memcpy(st->fp0, st->bak.fp0, sizeof(st->fp0));
  memcpy(st->fb0, st->bak.fb0, sizeof(st->fb0));
  memcpy(st->ftau, st->bak.ftau, sizeof(st->ftau));
  memcpy(st->pYp, st->bak.pYp, sizeof(st->pYp));
  memcpy(st->pYb, st->bak.pYb, sizeof(st->pYb));
  memcpy(st->pp0, st->bak.pp0, sizeof(st->pp0));
  memcpy(st->pb0, st->bak.pb0, sizeof(st->pb0));
  memcpy(st->W, st->bak.W, sizeof(st->W));
  memcpy(st->Q, st->bak.Q, sizeof(st->Q));
  memcpy(st->P, st->bak.P, sizeof(st->P));
  st->pnorm = st->bak.pnorm;
  st->lambda = st->bak.lambda;
}

/* a rejected sample: the last good torque, the given status */
static int reject(const one_link_slotine_li_composite_bgf_state *st, double *tau, int status)
{
  int i;
  for (i = 0; i < N; ++i) tau[i] = st->tau_prev[i];
  return status;
}

int one_link_slotine_li_composite_bgf_n(void) { return N; }
int one_link_slotine_li_composite_bgf_m(void) { return MR; }
unsigned long one_link_slotine_li_composite_bgf_state_size(void) { return (unsigned long)sizeof(one_link_slotine_li_composite_bgf_state); }
unsigned long one_link_slotine_li_composite_bgf_config_size(void) { return (unsigned long)sizeof(one_link_slotine_li_composite_bgf_config); }
const double *one_link_slotine_li_composite_bgf_estimates(const one_link_slotine_li_composite_bgf_state *st) { return st->a; }
const double *one_link_slotine_li_composite_bgf_s(const one_link_slotine_li_composite_bgf_state *st) { return st->s; }
const double *one_link_slotine_li_composite_bgf_prediction_error(const one_link_slotine_li_composite_bgf_state *st) { return st->e; }
const double *one_link_slotine_li_composite_bgf_gain(const one_link_slotine_li_composite_bgf_state *st) { return st->P; }
double one_link_slotine_li_composite_bgf_gain_norm(const one_link_slotine_li_composite_bgf_state *st) { return sym_norm2(st->P); }
double one_link_slotine_li_composite_bgf_forgetting(const one_link_slotine_li_composite_bgf_state *st) { return st->lambda; }
int one_link_slotine_li_composite_bgf_set_measured_torque(one_link_slotine_li_composite_bgf_state *st, const double *tau)
{
  int i;
  for (i = 0; i < N; ++i) st->tau_meas[i] = tau[i];
  st->use_meas = 1;
  return all_finite(tau, N) ? ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_OK : ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_ERR_INPUT;
}

/* the checks of _init, in the order of their codes' precedence (see the header) */
static int validate(const one_link_slotine_li_composite_bgf_config *cfg, const double *a0)
{
  int i;
  (void)i;
  if (!(cfg->dt > 0.0) || !isfinite(cfg->dt)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_DT;
  if (!all_finite(cfg->Kp, N*N)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->Kd, N*N)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->Lambda, N*N)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->Lambda2, N*N)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(&cfg->lambda_h, 1)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->Gamma, MR*MR)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->Gamma1, MR*MR)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(&cfg->lambda_f, 1)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(&cfg->lambda0, 1)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(&cfg->k0, 1)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->K0, MR*MR)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(&cfg->k_end, 1)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(&cfg->k_tau, 1)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->deadzone, N)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!all_finite(cfg->stiction, N)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!no_nan(cfg->a_min, MR)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (!no_nan(cfg->a_max, MR)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (a0 && !all_finite(a0, MR)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  if (spd_check(N, cfg->Kd)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_KD;
  if (spd_check(N, cfg->Lambda)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_LAMBDA;
  for (i = 0; i < N; ++i) if (cfg->stiction[i] < 0.0) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NEGATIVE;
  for (i = 0; i < N; ++i) if (cfg->deadzone[i] < 0.0) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NEGATIVE;
  if (spd_check(MR, cfg->Gamma)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_GAMMA;
  if (cfg->use_bounds)
    for (i = 0; i < MR; ++i)
      if (!(cfg->a_min[i] <= cfg->a_max[i])) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_BOUNDS;
  if (!(cfg->lambda_f > 0.0)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_LAMBDA_F;
  if (cfg->lambda0 < 0.0) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_LAMBDA0;
  if (!(cfg->k0 > 0.0)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_K0_BOUND;
  if (sym_norm2(cfg->Gamma) > cfg->k0 * (1.0 + 1e-12)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_P0_ABOVE_K0;   /* ‖P(0)‖ ≤ k₀ (§6.3) */
  if (!(cfg->lambda0 * cfg->dt < 1.0)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_LAMBDA0_DT;
  return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_INIT_OK;
}

/* state from st->cfg (already validated) and the estimates a (NULL: zeros); the rest of the
   state is zero on entry */
static int setup(one_link_slotine_li_composite_bgf_state *st, const double *a)
{
  int i;
  double L[M * M];
  for (i = 0; i < MR; ++i) {
    st->a[i] = a ? a[i] : 0.0;
    st->a0[i] = st->a[i];
  }
  memcpy(st->P, st->cfg.Gamma, sizeof(st->P));
  st->gamma_diag = is_diagonal(MR, st->cfg.Gamma);
  st->diag_Kp = is_diagonal(N, st->cfg.Kp);
  st->diag_Kd = is_diagonal(N, st->cfg.Kd);
  st->diag_Lambda = is_diagonal(N, st->cfg.Lambda);
  st->diag_Lambda2 = is_diagonal(N, st->cfg.Lambda2);
  if (spd_inverse(MR, st->cfg.Gamma, L, st->Q) != 0) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_GAMMA;

  (void)L; (void)spd_inverse; (void)spd_solve; (void)kernel; (void)yts; (void)gamma_times; (void)gain_mv;
  (void)no_nan;
  st->pnorm = sym_norm2(st->P);
  st->k = 0;
  return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_INIT_OK;
}

int one_link_slotine_li_composite_bgf_init(one_link_slotine_li_composite_bgf_state *st, const one_link_slotine_li_composite_bgf_config *cfg, const double *a0)
{
  int rc;
  memset(st, 0, sizeof(*st));
  rc = validate(cfg, a0);
  if (rc != ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_INIT_OK) return rc;
  st->cfg = *cfg;
  rc = setup(st, a0);
  if (rc != ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_INIT_OK) memset(st, 0, sizeof(*st));
  return rc;
}

int one_link_slotine_li_composite_bgf_reset(one_link_slotine_li_composite_bgf_state *st, const double *a0)
{
  double a[M];
  int i;
  for (i = 0; i < M; ++i) a[i] = 0.0;
  for (i = 0; i < MR; ++i) a[i] = a0 ? a0[i] : st->a[i];
  if (!all_finite(a, MR)) return ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_EINIT_NONFINITE;
  memset(&st->t, 0, sizeof(*st) - offsetof(one_link_slotine_li_composite_bgf_state, t));
  return setup(st, a);
}

int one_link_slotine_li_composite_bgf_step(one_link_slotine_li_composite_bgf_state *st, double t, const double *q, const double *qd,
             const double *q_d, const double *qd_d, const double *qdd_d, double *tau)
{
  const one_link_slotine_li_composite_bgf_config *c = &st->cfg;
  const double dt = c->dt;
  const double *arg[6];
  double *res[2];
  double qt[N], qtd[N], qdr[N], qddr[N], tmp[N], tmp2[N];
  double drive[M], adot[M];
  int i, j, k, status = ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_OK, bound = 0;
  (void)arg; (void)res; (void)drive; (void)adot; (void)k; (void)tmp2;
  (void)dt; (void)qddr; (void)qdr; (void)j; (void)bound;
  /* ---- inputs: a non-finite one rejects the sample before anything is changed ---- */
  if (!isfinite(t)) return reject(st, tau, ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_ERR_INPUT);
  for (i = 0; i < N; ++i)
    if (!isfinite(q[i]) || !isfinite(qd[i]) || !isfinite(q_d[i]) || !isfinite(qd_d[i]) ||
        !isfinite(qdd_d[i]) || (st->use_meas && !isfinite(st->tau_meas[i])))
      return reject(st, tau, ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_ERR_INPUT);
  save(st);
  for (i = 0; i < N; ++i) {
    qt[i] = q[i] - q_d[i];
    qtd[i] = qd[i] - qd_d[i];
  }
  /* reference velocity and acceleration (eq. 3-1, 3-2; 3-36) */
  gain_mv(st->diag_Lambda, c->Lambda, qt, tmp);
  gain_mv(st->diag_Lambda, c->Lambda, qtd, tmp2);
  for (i = 0; i < N; ++i) {
    qdr[i] = qd_d[i] - tmp[i];
    qddr[i] = qdd_d[i] - tmp2[i];
  }

  for (i = 0; i < N; ++i) st->s[i] = qd[i] - qdr[i];

  /* ---- control law ---- */

  arg[0] = q; arg[1] = qd; arg[2] = qdr; arg[3] = qddr; arg[4] = st->a;
  res[0] = tau;
  kernel(one_link_tau_hat, arg, res, st);
  gain_mv(st->diag_Kd, c->Kd, st->s, tmp);
  for (i = 0; i < N; ++i) tau[i] -= tmp[i];
  for (i = 0; i < N; ++i) tau[i] -= c->stiction[i] * sgn(st->s[i]);

  /* ---- adaptation ---- */
  for (i = 0; i < MR; ++i) drive[i] = 0.0;
  /* tracking-error drive Yᵀs_Δ (eq. 3-12 / 3-33), dead zone on s (§5.3) */
  {
    double sd[N], ys[M];
    for (i = 0; i < N; ++i) sd[i] = (fabs(st->s[i]) < c->deadzone[i]) ? 0.0 : st->s[i];
    yts(st, q, qd, qdr, qddr, sd, ys);
    for (j = 0; j < MR; ++j) drive[j] += ys[j];
  }
  /* prediction-error drive Wᵀe (eq. 6-9, 7-1, 7-2) */
  {
    double Yp[N * M], p0[N], Yb[N * M], b0[N], y[N];
    double *W = st->W;
    const double al = exp(-c->lambda_f * dt);
    const double b_now = 1.0 - (1.0 - al) / (c->lambda_f * dt), b_prev = (1.0 - al) / (c->lambda_f * dt) - al;
    arg[0] = q; arg[1] = qd;
    res[0] = Yp; res[1] = p0;
    kernel(one_link_Yp, arg, res, st);
    res[0] = Yb; res[1] = b0;
    kernel(one_link_Yb, arg, res, st);
    if (st->k == 0) {             /* F[Y_p], F[p0] start at their first samples, F[Y_b], F[b0] at 0 */
      for (i = 0; i < N * MR; ++i) { st->fYp[i] = Yp[i]; st->fYb[i] = 0.0; }
      for (i = 0; i < N; ++i) { st->fp0[i] = p0[i]; st->fb0[i] = 0.0; }
    } else {                      /* first-order hold between the previous and this sample */
      for (i = 0; i < N * MR; ++i) {
        st->fYp[i] = al * st->fYp[i] + b_now * Yp[i] + b_prev * st->pYp[i];
        st->fYb[i] = al * st->fYb[i] + b_now * Yb[i] + b_prev * st->pYb[i];
      }
      for (i = 0; i < N; ++i) {
        st->fp0[i] = al * st->fp0[i] + b_now * p0[i] + b_prev * st->pp0[i];
        st->fb0[i] = al * st->fb0[i] + b_now * b0[i] + b_prev * st->pb0[i];
      }
    }
    for (i = 0; i < N * MR; ++i) {
      st->pYp[i] = Yp[i];
      st->pYb[i] = Yb[i];
      W[i] = c->lambda_f * (Yp[i] - st->fYp[i]) + st->fYb[i];
    }
    for (i = 0; i < N; ++i) {
      double e;
      st->pp0[i] = p0[i];
      st->pb0[i] = b0[i];
      y[i] = st->ftau[i] - (c->lambda_f * (p0[i] - st->fp0[i]) + st->fb0[i]);
      e = -y[i];
      for (j = 0; j < MR; ++j) e += W[i + N * j] * st->a[j];
      st->e[i] = e;
    }
    for (j = 0; j < MR; ++j) {
      double acc = 0.0;
      for (i = 0; i < N; ++i) acc += W[i + N * j] * st->e[i];
      drive[j] += acc;
    }
    /* F[τ]: the torque is held over the sample (zero-order hold), filtered exactly */
    for (i = 0; i < N; ++i)
      st->ftau[i] = al * st->ftau[i] + (1.0 - al) * (st->use_meas ? st->tau_meas[i] : tau[i]);
  }
  /* â ← â + Δ·(−P drive), with the bounds of §5.4 */
  {
    double A[M * M], L[M * M];
    const double *W = st->W;
    for (i = 0; i < MR; ++i)
      for (j = 0; j < MR; ++j) {
        double ww = 0.0;
        for (k = 0; k < N; ++k) ww += W[k + N * i] * W[k + N * j];
        A[i * MR + j] = st->Q[i * MR + j] + dt * ww;
      }
    if (spd_solve(MR, A, L, drive, adot) != 0) {   /* P⁻¹ + ΔWᵀW not positive definite */
      status = ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_ERR_GAIN;
      for (j = 0; j < MR; ++j) adot[j] = 0.0;
    }
  }
  for (j = 0; j < MR; ++j) {
    double r = -adot[j];
    double *aj = st->a + j;
    if (c->use_bounds && ((*aj >= c->a_max[j] && r > 0.0) || (*aj <= c->a_min[j] && r < 0.0))) {
      r = 0.0;
      bound = 1;
    }
    *aj += dt * r;
    if (c->use_bounds) {
      if (*aj > c->a_max[j]) { *aj = c->a_max[j]; bound = 1; }
      if (*aj < c->a_min[j]) { *aj = c->a_min[j]; bound = 1; }
    }
  }
  /* ---- gain update (after the estimate used this sample's P) ---- */
    /* BGF (eq. 6-26/6-27, 7-4/7-5): λ = λ₀(1 − ‖P‖/k₀), clamped at 0 */
    st->lambda = c->lambda0 * (1.0 - st->pnorm / c->k0);
    if (st->lambda < 0.0) st->lambda = 0.0;
    {
      const double *W = st->W;
      const double f = exp(-st->lambda * dt);
      double L[M * M];
      for (i = 0; i < MR; ++i)
        for (j = 0; j < MR; ++j) {
          double ww = 0.0;
          for (k = 0; k < N; ++k) ww += W[k + N * i] * W[k + N * j];
          st->Q[i * MR + j] = f * st->Q[i * MR + j] + dt * ww;
        }
      if (spd_inverse(MR, st->Q, L, st->P) != 0) status = ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_ERR_GAIN;
      st->pnorm = sym_norm2(st->P);   /* BGF's forgetting factor needs ‖P‖ */
    }
  /* ---- outputs: a non-finite one (or a failed factorization) rolls the sample back ---- */
  if (status == ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_OK) {
    if (!all_finite(tau, N) || !all_finite(st->a, MR) || !all_finite(st->a0, MR)) status = ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_ERR_OUTPUT;
    if (!all_finite(st->P, MR * MR) || !all_finite(st->Q, MR * MR)) status = ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_ERR_OUTPUT;
  }
  if (status != ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_OK) {
    restore(st);
    return reject(st, tau, status);
  }
  for (i = 0; i < N; ++i) st->tau_prev[i] = tau[i];
  st->t = t;
  st->k += 1;
  return bound ? ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_AT_BOUND : ONE_LINK_SLOTINE_LI_COMPOSITE_BGF_OK;
}

