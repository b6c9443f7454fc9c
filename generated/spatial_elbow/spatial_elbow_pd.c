/* spatial_elbow_pd.c — see spatial_elbow_pd.h for the API, the laws and their discretization. */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "spatial_elbow_pd.h"
#include "spatial_elbow_kernels.h"

#define N 3
#define M 15
#define MR 15  /* real number of adapted parameters (M is at least 1 for array sizes) */
#define NM (N > M ? N : M)
#define SYM_RTOL 1e-10

static void kernel(int (*f)(const double **, double **, long *, double *, int),
                   const double **arg, double **res, spatial_elbow_pd_state *st)
{
  (void)f(arg, res, st->iw, st->w, 0);
}

/* Yᵀs (or Y_mᵀs for the K_d = λĤ law) by one reverse-mode pass, never forming Y */
static void yts(spatial_elbow_pd_state *st, const double *q, const double *qd, const double *qdr,
                const double *qddr, const double *s, double *out)
{
  const double *arg[6];
  double *res[2];
  arg[0] = q; arg[1] = qd; arg[2] = qdr; arg[3] = qddr; arg[4] = s;
  res[0] = out;
  kernel(spatial_elbow_Yts, arg, res, st);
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
static void gamma_times(const spatial_elbow_pd_state *st, const double *x, double *y)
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
static void save(spatial_elbow_pd_state *st)
{
  memcpy(st->bak.s, st->s, sizeof(st->s));
}

static void restore(spatial_elbow_pd_state *st)
{
  memcpy(st->s, st->bak.s, sizeof(st->s));
}

/* a rejected sample: the last good torque, the given status */
static int reject(const spatial_elbow_pd_state *st, double *tau, int status)
{
  int i;
  for (i = 0; i < N; ++i) tau[i] = st->tau_prev[i];
  return status;
}

int spatial_elbow_pd_n(void) { return N; }
int spatial_elbow_pd_m(void) { return MR; }
unsigned long spatial_elbow_pd_state_size(void) { return (unsigned long)sizeof(spatial_elbow_pd_state); }
unsigned long spatial_elbow_pd_config_size(void) { return (unsigned long)sizeof(spatial_elbow_pd_config); }
const double *spatial_elbow_pd_estimates(const spatial_elbow_pd_state *st) { return st->a; }
const double *spatial_elbow_pd_s(const spatial_elbow_pd_state *st) { return st->s; }
const double *spatial_elbow_pd_prediction_error(const spatial_elbow_pd_state *st) { return st->e; }
const double *spatial_elbow_pd_gain(const spatial_elbow_pd_state *st) { return st->P; }
double spatial_elbow_pd_gain_norm(const spatial_elbow_pd_state *st) { return sym_norm2(st->P); }
double spatial_elbow_pd_forgetting(const spatial_elbow_pd_state *st) { return st->lambda; }
int spatial_elbow_pd_set_measured_torque(spatial_elbow_pd_state *st, const double *tau)
{
  int i;
  for (i = 0; i < N; ++i) st->tau_meas[i] = tau[i];
  st->use_meas = 1;
  return all_finite(tau, N) ? SPATIAL_ELBOW_PD_OK : SPATIAL_ELBOW_PD_ERR_INPUT;
}

/* the checks of _init, in the order of their codes' precedence (see the header) */
static int validate(const spatial_elbow_pd_config *cfg, const double *a0)
{
  int i;
  (void)i;
  if (!(cfg->dt > 0.0) || !isfinite(cfg->dt)) return SPATIAL_ELBOW_PD_EINIT_DT;
  if (!all_finite(cfg->Kp, N*N)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->Kd, N*N)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->Lambda, N*N)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->Lambda2, N*N)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(&cfg->lambda_h, 1)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->Gamma, MR*MR)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->Gamma1, MR*MR)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(&cfg->lambda_f, 1)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(&cfg->lambda0, 1)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(&cfg->k0, 1)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->K0, MR*MR)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(&cfg->k_end, 1)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(&cfg->k_tau, 1)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->deadzone, N)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!all_finite(cfg->stiction, N)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!no_nan(cfg->a_min, MR)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (!no_nan(cfg->a_max, MR)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (a0 && !all_finite(a0, MR)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  if (spd_check(N, cfg->Kp)) return SPATIAL_ELBOW_PD_EINIT_KP;
  if (spd_check(N, cfg->Kd)) return SPATIAL_ELBOW_PD_EINIT_KD;
  for (i = 0; i < N; ++i) if (cfg->stiction[i] < 0.0) return SPATIAL_ELBOW_PD_EINIT_NEGATIVE;
  return SPATIAL_ELBOW_PD_INIT_OK;
}

/* state from st->cfg (already validated) and the estimates a (NULL: zeros); the rest of the
   state is zero on entry */
static int setup(spatial_elbow_pd_state *st, const double *a)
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

  (void)L; (void)spd_inverse; (void)spd_solve; (void)kernel; (void)yts; (void)gamma_times; (void)gain_mv;
  (void)no_nan;
  st->pnorm = sym_norm2(st->P);
  st->k = 0;
  return SPATIAL_ELBOW_PD_INIT_OK;
}

int spatial_elbow_pd_init(spatial_elbow_pd_state *st, const spatial_elbow_pd_config *cfg, const double *a0)
{
  int rc;
  memset(st, 0, sizeof(*st));
  rc = validate(cfg, a0);
  if (rc != SPATIAL_ELBOW_PD_INIT_OK) return rc;
  st->cfg = *cfg;
  rc = setup(st, a0);
  if (rc != SPATIAL_ELBOW_PD_INIT_OK) memset(st, 0, sizeof(*st));
  return rc;
}

int spatial_elbow_pd_reset(spatial_elbow_pd_state *st, const double *a0)
{
  double a[M];
  int i;
  for (i = 0; i < M; ++i) a[i] = 0.0;
  for (i = 0; i < MR; ++i) a[i] = a0 ? a0[i] : st->a[i];
  if (!all_finite(a, MR)) return SPATIAL_ELBOW_PD_EINIT_NONFINITE;
  memset(&st->t, 0, sizeof(*st) - offsetof(spatial_elbow_pd_state, t));
  return setup(st, a);
}

int spatial_elbow_pd_step(spatial_elbow_pd_state *st, double t, const double *q, const double *qd,
             const double *q_d, const double *qd_d, const double *qdd_d, double *tau)
{
  const spatial_elbow_pd_config *c = &st->cfg;
  const double dt = c->dt;
  const double *arg[6];
  double *res[2];
  double qt[N], qtd[N], qdr[N], qddr[N], tmp[N], tmp2[N];
  double drive[M], adot[M];
  int i, j, k, status = SPATIAL_ELBOW_PD_OK, bound = 0;
  (void)arg; (void)res; (void)drive; (void)adot; (void)k; (void)tmp2;
  (void)dt; (void)qddr; (void)qdr; (void)j; (void)bound;
  /* ---- inputs: a non-finite one rejects the sample before anything is changed ---- */
  if (!isfinite(t)) return reject(st, tau, SPATIAL_ELBOW_PD_ERR_INPUT);
  for (i = 0; i < N; ++i)
    if (!isfinite(q[i]) || !isfinite(qd[i]) || !isfinite(q_d[i]) || !isfinite(qd_d[i]) ||
        !isfinite(qdd_d[i]) || (st->use_meas && !isfinite(st->tau_meas[i])))
      return reject(st, tau, SPATIAL_ELBOW_PD_ERR_INPUT);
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
  gain_mv(st->diag_Kp, c->Kp, qt, tmp);
  gain_mv(st->diag_Kd, c->Kd, qtd, tmp2);
  for (i = 0; i < N; ++i) tau[i] = -tmp[i] - tmp2[i];
  for (i = 0; i < N; ++i) tau[i] -= c->stiction[i] * sgn(st->s[i]);

  /* ---- adaptation ---- */
  for (i = 0; i < MR; ++i) drive[i] = 0.0;

  /* ---- outputs: a non-finite one (or a failed factorization) rolls the sample back ---- */
  if (status == SPATIAL_ELBOW_PD_OK) {
    if (!all_finite(tau, N) || !all_finite(st->a, MR) || !all_finite(st->a0, MR)) status = SPATIAL_ELBOW_PD_ERR_OUTPUT;

  }
  if (status != SPATIAL_ELBOW_PD_OK) {
    restore(st);
    return reject(st, tau, status);
  }
  for (i = 0; i < N; ++i) st->tau_prev[i] = tau[i];
  st->t = t;
  st->k += 1;
  return bound ? SPATIAL_ELBOW_PD_AT_BOUND : SPATIAL_ELBOW_PD_OK;
}

