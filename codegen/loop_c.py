"""The whole closed loop in C: ``<P>_loop.c/.h`` for one generated controller ``<P>``.

One call of ``<P>_loop_run`` runs N controller samples of the closed loop that
:func:`roboadapt.runtime.simulate.run` drives sample by sample from Python, and writes the log
into caller-provided buffers.  It calls the generated controller (``<P>_step`` and its
accessors) and the generated plant (``<robot>_plant_advance``) and adds, per sample k
(t_k = k·Δ, zero-order hold):

1. the desired trajectory q_d, q̇_d, q̈_d at t_k: the sinusoids of eq. 3-23, the
   point-to-point quintics with rests (eq. 3-24, erratum 4), the finite Fourier series of
   ``roboadapt excite`` (§4.4), or an expression trajectory
   compiled to C separately (:func:`trajectory_sources`), called through a function pointer;
2. the measurement: encoder quantization q_m = δ·rint(q/δ) and the tachometer (white noise
   added to q̇, then a cascade of first-order filters x ← a·x + (1 − a)·u, a = e^{−ωh},
   updated after every plant substep and once at t = 0, starting settled);
3. with ``delivered``, the plant's delivered torque handed to the controller
   (``<P>_set_measured_torque``, erratum 11);
4. τ_k = ``<P>_step``(t_k, q_m, q̇_m, q_d, q̇_d, q̈_d); a negative return (a rejected sample)
   stops the loop, a positive one (a note, e.g. â held at a bound) does not;
5. the computation delay: a queue of ``delay_whole`` whole samples, and, with
   ``delay_late`` = f·nsub > 0, the newest torque arriving ``delay_late`` substeps into the
   sample;
6. the log row (every ``decimate``-th sample, the last sample, and the sample at which the loop
   diverges): t, q, q̇, q_d, q̇_d, τ, the applied and the delivered torque, â, s, e, ‖P‖, λ;
7. ``nsub`` plant substeps of h (saturation and actuator dynamics are the plant's), each
   followed by a tachometer update;
8. the divergence test of the Python loop: q not finite, max |q̇| > 1e4 (a NaN q̇ does not
   count, as numpy's max propagates it), or H losing positive definiteness in a substep.

Every operation is the one the Python loop performs, in the same order and in the same
precision, so that the logs are bit-identical (``tests/test_compiled_loop.py``): the constants
that Python computes once (δ, the tachometer's coefficients, h = Δ/nsub, the quintics' cycle and duration) are
passed in rather than recomputed; Python's float ``%`` and ``//`` are reproduced exactly;
``pow`` is called through a volatile exponent so that the compiler cannot replace pow(x, 2) by
x·x where Python calls libm.  The velocity noise is not generated in C: it is the sequence of
numpy's ``Generator.normal`` for the scenario's seed, passed in by the caller (one buffer per
call; ``noise = NULL`` when there is no noise).

The loop allocates nothing: the tachometer and delay-queue work arrays are the caller's, and
so are the log buffers (any of which may be NULL: not logged).  Every state is in the
caller-owned ``<P>_loop_state``, which embeds the controller and the plant states.
"""
from __future__ import annotations

import casadi as ca

from .laws import ADAPTATIONS, c_name

TRAJ_SINUSOID, TRAJ_P2P_CLOSED, TRAJ_P2P_OPEN, TRAJ_EXPRESSION, TRAJ_FOURIER = 0, 1, 2, 3, 4
STATUS_RUNNING, STATUS_DIVERGED, STATUS_INDEFINITE, STATUS_CONTROLLER = 0, 1, 2, 3

#: fields of <P>_loop_config (C type, name, array length or None, comment); the ctypes
#: mirror in runtime/compiled_loop.py is built from this list and checked against sizeof.
LOOP_CONFIG_FIELDS = [
    ("double", "dt", None, "controller sample period Δ, s"),
    ("double", "h", None, "plant substep (Δ/nsub, as Python computes it)"),
    ("int", "nsub", None, "plant RK4 substeps per sample (>= 1)"),
    ("int", "delay_whole", None, "whole samples of computation delay"),
    ("int", "delay_late", None, "substeps into the sample before the newest torque arrives (0: none)"),
    ("int", "delivered", None, "1: the controller's prediction error is fed the delivered torque"),
    ("double", "enc_delta", None, "encoder quantum δ, rad (<= 0: no quantization)"),
    ("int", "tach_poles", None, "tachometer first-order filters (0: none)"),
    ("const double *", "tach_coef", None, "4·tach_poles: phi, g_prev, g_new, g_noise (sensors.tachometer_coefficients)"),
    ("int", "noise", None, "1: velocity noise from the buffer passed to _run (and _init)"),
    ("int", "noise_hold", None, "plant substeps per noise draw (>= 1, divides nsub)"),
    ("int", "traj", None, "0 sinusoid, 1 point-to-point closed, 2 point-to-point open, 3 expression, 4 fourier"),
    ("double", "offset", "N", "sinusoid: q_d = offset + amplitude (1 - cos ωt); fourier: c"),
    ("double", "amplitude", "N", ""),
    ("double", "omega", "N", ""),
    ("const double *", "waypoints", None, "point-to-point: n_waypoints rows of N (caller-owned)"),
    ("int", "n_waypoints", None, ""),
    ("double", "move_time", None, ""),
    ("double", "rest_time", None, ""),
    ("double", "cycle", None, "legs × (move_time + rest_time)"),
    ("double", "duration", None, "cycle × repeat"),
    ("int", "harmonics", None, "fourier: K"),
    ("const double *", "kw", None, "fourier: k·ω, k = 1..K (caller-owned, as Python computes it)"),
    ("const double *", "fsin", None, "fourier: S, N rows of K (caller-owned)"),
    ("const double *", "fcos", None, "fourier: C, N rows of K (caller-owned)"),
    ("fn", "expr", None, "expression trajectory: int f(double t, double *q, double *qd, double *qdd)"),
    ("int", "decimate", None, "log every decimate-th sample (>= 1), and always the last one"),
    ("long", "last_sample", None, "index of the run's last sample (always logged)"),
    ("int", "gain_varies", None, "0: P is constant, ‖P‖ is computed once"),
    ("double", "err_scale", "N", "position error to display units for the statistics: 180/π (revolute, "
                                 "degrees) or 1 (prismatic, metres)"),
]


def _fields_c(n: int) -> str:
    out = []
    for ctype, name, length, comment in LOOP_CONFIG_FIELDS:
        if ctype == "fn":
            decl = f"  int (*{name})(double t, double *q, double *qd, double *qdd);"
        else:
            sep = "" if ctype.endswith("*") else " "
            decl = f"  {ctype}{sep}{name}{'' if length is None else '[' + str(n) + ']'};"
        out.append(decl.ljust(44) + (f" /* {comment} */" if comment else ""))
    return "\n".join(out)


_H = r"""/* @L@.h — the closed loop of controller @P@ against the @R@ plant, N samples per call.
 * Generated by roboadapt (codegen/loop_c.py); see @L@.c for what one sample does.
 *
 *   @L@_init(&st, &lcfg, &ccfg, a0, &pcfg, q0, qd0, tach_work, delay_work, noise0)
 *       copies the three configurations, initialises the plant at (q0, qd0), the controller
 *       (returns its nonzero init code if it rejects ccfg), the delay queue (zeros) and the
 *       tachometer (started settled at qd0 + noise0, n values, or NULL).  tach_work holds
 *       (max(tach_poles, 1) + 1)·N doubles, delay_work (delay_whole + (delay_late > 0) + 1)·N; both
 *       stay the caller's and must outlive the state.
 *   @L@_run(&st, nsteps, noise, &log)
 *       runs up to nsteps samples from where the last call stopped; noise holds
 *       nsteps·(nsub/noise_hold)·N values (NULL without noise); log rows are appended (row r at offset r·n
 *       of each buffer; NULL buffers are not written).  Returns the samples run; stops early
 *       when the loop diverges (see _status).
 *   @L@_status(&st)     0 running, 1 plant state diverged, 2 H lost positive definiteness,
 *                       3 the controller step returned a negative code (_controller_code)
 *   @L@_stop_time(&st)  t of the divergence (t_k + Δ), as the Python loop reports it
 *   @L@_samples(&st), @L@_rows(&st)   samples run and log rows written so far
 *   @L@_stats(&st, out) full-rate statistics over every sample, also when decimating:
 *       with e = (q − q_d)·err_scale (display units: deg or m), out[0..N) the first peak
 *       |e| signed, [N..2N) Σ e² summed sample after sample, [2N..3N) peak |τ| (N m or N)
 *   @L@_controller(&st), @L@_plant(&st)   the embedded states
 */
#ifndef @LU@_H
#define @LU@_H

#include "@P@.h"
#include "@R@_plant.h"

typedef struct {
@FIELDS@
} @L@_config;

typedef struct {
  double *t, *q, *qd, *q_d, *qd_d, *tau, *tau_applied, *tau_delivered;
  double *a_hat, *s, *e, *gain_norm, *forgetting;
} @L@_log;

typedef struct {
  @L@_config cfg;
  @P@_state ctrl;
  @R@_plant_state plant;
  double *tach;                  /* tachometer filter states (caller's work array) */
  double *ring;                  /* delay queue (caller's work array) */
  int ring_len, ring_head, tach_started;
  long k, rows;
  int status, controller_code;
  double stop_time;
  double gnorm, lambda_ct;
  int gnorm_ok;
  double err_peak[@N@], err_sumsq[@N@], tau_peak[@N@];
} @L@_state;

int @L@_init(@L@_state *st, const @L@_config *lcfg, const @P@_config *ccfg, const double *a0,
             const @R@_plant_config *pcfg, const double *q0, const double *qd0,
             double *tach_work, double *delay_work, const double *noise0);
long @L@_run(@L@_state *st, long nsteps, const double *noise, const @L@_log *log);
int @L@_status(const @L@_state *st);
int @L@_controller_code(const @L@_state *st);
double @L@_stop_time(const @L@_state *st);
long @L@_samples(const @L@_state *st);
long @L@_rows(const @L@_state *st);
void @L@_stats(const @L@_state *st, double *out);
@P@_state *@L@_controller(@L@_state *st);
@R@_plant_state *@L@_plant(@L@_state *st);
unsigned long @L@_state_size(void);
unsigned long @L@_config_size(void);
unsigned long @L@_log_size(void);

#endif
"""

_C = r"""/* @L@.c — see @L@.h.  Generated by roboadapt (codegen/loop_c.py).
 *
 * One sample, exactly as runtime/simulate.py does it (same operations, same order):
 * trajectory at t_k = k·Δ; q_m = encoder(q); q̇_m = tachometer output; [measured torque];
 * τ = step(...); delay queue; log row; nsub × (plant substep, tachometer update);
 * divergence test.
 */
#include <math.h>
#include <string.h>
#include "@L@.h"
#include "@R@_kernels.h"

#define N @N@
#define MR @M@

unsigned long @L@_state_size(void) { return (unsigned long)sizeof(@L@_state); }
unsigned long @L@_config_size(void) { return (unsigned long)sizeof(@L@_config); }
unsigned long @L@_log_size(void) { return (unsigned long)sizeof(@L@_log); }
int @L@_status(const @L@_state *st) { return st->status; }
int @L@_controller_code(const @L@_state *st) { return st->controller_code; }
double @L@_stop_time(const @L@_state *st) { return st->stop_time; }
long @L@_samples(const @L@_state *st) { return st->k; }
long @L@_rows(const @L@_state *st) { return st->rows; }
@P@_state *@L@_controller(@L@_state *st) { return &st->ctrl; }
@R@_plant_state *@L@_plant(@L@_state *st) { return &st->plant; }

void @L@_stats(const @L@_state *st, double *out)
{
  int i;
  for (i = 0; i < N; ++i) {
    out[i] = st->err_peak[i];
    out[N + i] = st->err_sumsq[i];
    out[2 * N + i] = st->tau_peak[i];
  }
}

/* libm pow with an exponent the compiler cannot see (Python's float ** calls libm pow; GCC
   would turn pow(x, 2.0) into x*x) */
static double py_pow(double x, double y)
{
  volatile double yy = y;
  return pow(x, yy);
}

/* Python's float a % b and a // b (CPython's float_divmod) */
static double py_mod(double a, double b)
{
  double mod = fmod(a, b);
  if (mod != 0.0) {
    if ((b < 0.0) != (mod < 0.0)) mod += b;
  } else {
    mod = copysign(0.0, b);
  }
  return mod;
}

static double py_floordiv(double a, double b)
{
  double mod = fmod(a, b), div = (a - mod) / b, fl;
  if (mod != 0.0 && ((b < 0.0) != (mod < 0.0))) div -= 1.0;
  if (div != 0.0) {
    fl = floor(div);
    if (div - fl > 0.5) fl += 1.0;
  } else {
    fl = copysign(0.0, a / b);
  }
  return fl;
}

/* quintic move a → b (eq. 3-24, erratum 4), as runtime/trajectories.PointToPoint._quintic */
static void quintic(const @L@_config *c, const double *a, const double *b, double tl,
                    double *q, double *qd, double *qdd)
{
  const double T = c->move_time, tau = tl / T;
  const double s = 10.0 * py_pow(tau, 3.0) - 15.0 * py_pow(tau, 4.0) + 6.0 * py_pow(tau, 5.0);
  const double sd = (30.0 * py_pow(tau, 2.0) - 60.0 * py_pow(tau, 3.0) + 30.0 * py_pow(tau, 4.0)) / T;
  const double sdd = (60.0 * tau - 180.0 * py_pow(tau, 2.0) + 120.0 * py_pow(tau, 3.0)) / py_pow(T, 2.0);
  int i;
  for (i = 0; i < N; ++i) {
    const double d = b[i] - a[i];
    q[i] = a[i] + d * s;
    qd[i] = d * sd;
    qdd[i] = d * sdd;
  }
}

static void hold(const double *p, double *q, double *qd, double *qdd)
{
  int i;
  for (i = 0; i < N; ++i) {
    q[i] = p[i];
    qd[i] = 0.0;
    qdd[i] = 0.0;
  }
}

/* q_d, q̇_d, q̈_d at t (runtime/trajectories.py); returns nonzero if an expression failed */
static int trajectory(const @L@_config *c, double t, double *q, double *qd, double *qdd)
{
  int i;
  if (c->traj == 0) {          /* eq. 3-23: offset + A (1 − cos ωt) */
    for (i = 0; i < N; ++i) {
      const double cw = cos(c->omega[i] * t), sw = sin(c->omega[i] * t);
      q[i] = c->offset[i] + c->amplitude[i] * (1.0 - cw);
      qd[i] = c->amplitude[i] * c->omega[i] * sw;
      qdd[i] = c->amplitude[i] * (c->omega[i] * c->omega[i]) * cw;
    }
    return 0;
  }
  if (c->traj == 1) {          /* closed: A → B → … → A, each move followed by a rest */
    const int legs = c->n_waypoints;
    double tc, tl;
    long k;
    if (c->duration > 0.0) {
      double x = (0.0 > t) ? 0.0 : t;
      const double y = c->duration - 1e-12;
      x = (y < x) ? y : x;
      tc = py_mod(x, c->cycle);
    } else {
      tc = 0.0;
    }
    k = (long)py_floordiv(tc, c->move_time + c->rest_time);
    if (k > legs - 1) k = legs - 1;
    tl = tc - (double)k * (c->move_time + c->rest_time);
    if (t >= c->duration) hold(c->waypoints, q, qd, qdd);
    else if (tl >= c->move_time) hold(c->waypoints + ((k + 1) % legs) * N, q, qd, qdd);
    else quintic(c, c->waypoints + k * N, c->waypoints + ((k + 1) % legs) * N, tl, q, qd, qdd);
    return 0;
  }
  if (c->traj == 2) {          /* open: A → B → …, then hold the last waypoint */
    const int last = c->n_waypoints - 1;
    long k = (long)py_floordiv((0.0 > t) ? 0.0 : t, c->move_time + c->rest_time);
    double tl;
    if (k > last - 1) k = last - 1;
    tl = t - (double)k * (c->move_time + c->rest_time);
    if (tl >= c->move_time || t >= c->duration)
      hold(c->waypoints + (t >= c->duration ? last : k + 1) * N, q, qd, qdd);
    else
      quintic(c, c->waypoints + k * N, c->waypoints + (k + 1) * N, (0.0 > tl) ? 0.0 : tl, q, qd, qdd);
    return 0;
  }
  if (c->traj == 4) {          /* q_i = c_i + Σ_k S_ik sin(kωt) + C_ik cos(kωt) */
    const int K = c->harmonics;
    int k;
    for (i = 0; i < N; ++i) {
      const double *S = c->fsin + i * K, *C = c->fcos + i * K;
      double ss = 0.0, sc = 0.0, ds = 0.0, dc = 0.0, as = 0.0, ac = 0.0;
      for (k = 0; k < K; ++k) {
        const double w = c->kw[k], sn = sin(w * t), cs = cos(w * t), w2 = w * w;
        ss += S[k] * sn;
        sc += C[k] * cs;
        ds += S[k] * (w * cs);
        dc += C[k] * (w * sn);
        as += S[k] * (w2 * sn);
        ac += C[k] * (w2 * cs);
      }
      q[i] = c->offset[i] + ss + sc;
      qd[i] = ds - dc;
      qdd[i] = -(as + ac);
    }
    return 0;
  }
  return c->expr(t, q, qd, qdd);
}

/* tachometer (runtime/sensors.py): exact discretization of the cascade over the substep for the
 * velocity linear between its ends plus the noise held:
 * x_i <- sum_{j<=i} phi[i-j] x_j + g_prev[i] qd(t) + g_new[i] qd(t+h) + g_noise[i] nu.
 * tach[0 .. P·N) the stages, tach[P·N .. (P+1)·N) the previous velocity. */
static void tach_update(@L@_state *st, const double *qd, const double *noise)
{
  const @L@_config *c = &st->cfg;
  const int P = c->tach_poles;
  double *prev = st->tach + (P > 0 ? P : 1) * N;
  int i, p, q;
  if (!st->tach_started) {     /* start settled at qd + noise */
    for (p = 0; p < (P > 0 ? P : 1); ++p)
      for (i = 0; i < N; ++i) st->tach[p * N + i] = qd[i] + (noise ? noise[i] : 0.0);
    for (i = 0; i < N; ++i) prev[i] = qd[i];
    st->tach_started = 1;
    return;
  }
  if (P == 0) {
    for (i = 0; i < N; ++i) st->tach[i] = qd[i] + (noise ? noise[i] : 0.0);
  } else {
    const double *phi = c->tach_coef, *gp = phi + P, *gn = phi + 2 * P, *gz = phi + 3 * P;
    for (p = P - 1; p >= 0; --p)          /* top down: stage p reads the old stages q <= p */
      for (i = 0; i < N; ++i) {
        double acc = 0.0;
        for (q = 0; q <= p; ++q) acc = acc + phi[p - q] * st->tach[q * N + i];
        acc = acc + gp[p] * prev[i];
        acc = acc + gn[p] * qd[i];
        acc = acc + gz[p] * (noise ? noise[i] : 0.0);
        st->tach[p * N + i] = acc;
      }
  }
  for (i = 0; i < N; ++i) prev[i] = qd[i];
}

int @L@_init(@L@_state *st, const @L@_config *lcfg, const @P@_config *ccfg, const double *a0,
             const @R@_plant_config *pcfg, const double *q0, const double *qd0,
             double *tach_work, double *delay_work, const double *noise0)
{
  int rc, i;
  memset(st, 0, sizeof(*st));
  st->cfg = *lcfg;
  @R@_plant_init(&st->plant, pcfg, q0, qd0);
  rc = @P@_init(&st->ctrl, ccfg, a0);
  if (rc != 0) return rc;
  st->tach = tach_work;
  st->ring = delay_work;
  st->ring_len = lcfg->delay_whole + (lcfg->delay_late > 0 ? 1 : 0);
  for (i = 0; i < (st->ring_len + 1) * N; ++i) st->ring[i] = 0.0;
  tach_update(st, qd0, lcfg->noise ? noise0 : 0);
  return 0;
}

static void put(double *dst, long row, int k, const double *src)
{
  if (dst) memcpy(dst + row * k, src, sizeof(double) * (size_t)k);
}

/* one log row: the plant's q, q̇ and delivered torque before the sample's substeps, the
   trajectory, the commanded and applied torques, and the controller's signals after its step */
static void log_row(@L@_state *st, const @L@_log *log, double t, const double *q, const double *qd,
                    const double *q_d, const double *qd_d, const double *tau, const double *tau_app,
                    const double *tau_deliv)
{
  const long r = st->rows;
  if (log->t) log->t[r] = t;
  put(log->q, r, N, q);
  put(log->qd, r, N, qd);
  put(log->q_d, r, N, q_d);
  put(log->qd_d, r, N, qd_d);
  put(log->tau, r, N, tau);
  put(log->tau_applied, r, N, tau_app);
  put(log->tau_delivered, r, N, tau_deliv);
  put(log->a_hat, r, MR, @P@_estimates(&st->ctrl));
  put(log->s, r, N, @P@_s(&st->ctrl));
  put(log->e, r, N, @P@_prediction_error(&st->ctrl));
  if (log->gain_norm) {
    if (st->cfg.gain_varies || !st->gnorm_ok) {
      st->gnorm = @P@_gain_norm(&st->ctrl);
      st->gnorm_ok = 1;
    }
    log->gain_norm[r] = st->gnorm;
  }
  if (log->forgetting) log->forgetting[r] = @P@_forgetting(&st->ctrl);
  st->rows = r + 1;
}

long @L@_run(@L@_state *st, long nsteps, const double *noise, const @L@_log *log)
{
  const @L@_config *c = &st->cfg;
  const int nsub = c->nsub, late = c->delay_late, cap = st->ring_len + 1;
  long done;
  double qd_des[N], qdd_des[N], qddd_des[N], q_m[N], qd_m[N], tau[N];
  double q_prev[N], qd_prev[N], ta_prev[N], app_prev[N];
  int i, j, logged = 0;
  for (done = 0; done < nsteps && st->status == 0; ++done) {
    const double t = (double)st->k * c->dt;
    const double *tach_out = st->tach + (c->tach_poles > 0 ? c->tach_poles - 1 : 0) * N;
    const double *tau_app, *tau_next;
    int rc;
    if (trajectory(c, t, qd_des, qdd_des, qddd_des) != 0) {
      st->status = 3;
      st->controller_code = -100;
      st->stop_time = t;
      break;
    }
    for (i = 0; i < N; ++i) {
      q_m[i] = c->enc_delta > 0.0 ? c->enc_delta * rint(st->plant.q[i] / c->enc_delta) : st->plant.q[i];
      qd_m[i] = tach_out[i];
    }
    if (c->delivered) @P@_set_measured_torque(&st->ctrl, st->plant.tau_a);
    rc = @P@_step(&st->ctrl, t, q_m, qd_m, qd_des, qdd_des, qddd_des, tau);
    if (rc < 0) {                /* a rejected sample; positive codes (e.g. at a bound) are notes */
      st->status = 3;
      st->controller_code = rc;
      st->stop_time = t;
      break;
    }
    /* queue.append(τ); τ_applied = queue.pop(0); τ_next = queue[0] */
    memcpy(st->ring + ((st->ring_head + st->ring_len) % cap) * N, tau, sizeof(tau));
    tau_app = st->ring + st->ring_head * N;
    st->ring_head = (st->ring_head + 1) % cap;
    tau_next = late ? st->ring + st->ring_head * N : tau_app;
    for (i = 0; i < N; ++i) {
      const double err = (st->plant.q[i] - qd_des[i]) * c->err_scale[i];   /* display units */
      if (fabs(err) > fabs(st->err_peak[i])) st->err_peak[i] = err;
      st->err_sumsq[i] += err * err;
      if (fabs(tau[i]) > st->tau_peak[i]) st->tau_peak[i] = fabs(tau[i]);
    }
    logged = st->k % c->decimate == 0 || st->k == c->last_sample;
    if (logged) {
      log_row(st, log, t, st->plant.q, st->plant.qd, qd_des, qdd_des, tau, tau_app, st->plant.tau_a);
    } else if (c->decimate > 1) {   /* kept for a row at a divergence */
      memcpy(q_prev, st->plant.q, sizeof(q_prev));
      memcpy(qd_prev, st->plant.qd, sizeof(qd_prev));
      memcpy(ta_prev, st->plant.tau_a, sizeof(ta_prev));
      memcpy(app_prev, tau_app, sizeof(app_prev));
    }
    for (j = 0; j < nsub; ++j) {
      const double *u = (j < late || !late) ? tau_app : tau_next;
      if (@R@_plant_advance(&st->plant, u, c->h, 1) != 0) {
        st->status = 2;
        break;
      }
      tach_update(st, st->plant.qd, noise ? noise + (done * (nsub / c->noise_hold) + j / c->noise_hold) * N : 0);
    }
    if (st->status == 0) {
      int finite = 1, nan_qd = 0;
      double vmax = 0.0;
      for (i = 0; i < N; ++i) {
        if (!isfinite(st->plant.q[i])) finite = 0;
        if (isnan(st->plant.qd[i])) nan_qd = 1;
        if (fabs(st->plant.qd[i]) > vmax) vmax = fabs(st->plant.qd[i]);
      }
      if (!finite || (!nan_qd && vmax > 1e4)) st->status = 1;
    }
    if (st->status != 0) {
      st->stop_time = t + c->dt;
      /* the log always ends with the last sample run */
      if (!logged) log_row(st, log, t, q_prev, qd_prev, qd_des, qdd_des, tau, app_prev, ta_prev);
    }
    st->k += 1;
  }
  return done;
}
"""


_CT_H = r"""
/* continuous-time mode (law @LAW@, adaptation @ADAPT@): the closed loop
   x = (q, q̇, τ_a, â) integrated as one ODE by classical RK4 with nct steps per log interval
   Δ = lcfg.dt, the law evaluated continuously (no sampling, no hold).  Uses the trajectory,
   decimate and log of the loop config; sensors, delay and noise must be off. */
long @L@_ct_run(@L@_state *st, long nsteps, int nct, const @L@_log *log);
"""

_CT_C = r"""
/* ------------------------------------------------------------------ continuous-time mode */
#define XF (3 * N + MR)            /* offset of the prediction filters' states */
#define XG (XF@CT_NX_PRED@)       /* offset of the gain's information matrix Q = P⁻¹ */
#define XZ (XG@CT_NX_GAIN@)       /* offset of ∫q̃ (integral law) */
#define NX (XZ@CT_NX_INT@)

static void ct_matvec(const double *A, const double *x, double *y, int n)
{
  int i, j;
  for (i = 0; i < n; ++i) {
    double acc = 0.0;
    for (j = 0; j < n; ++j) acc += A[i * n + j] * x[j];
    y[i] = acc;
  }
}

static double ct_sgn(double x) { return (x > 0.0) - (x < 0.0); }

/* λ_min of a symmetric MR×MR matrix by cyclic Jacobi rotations (the gain norm ‖P‖ = 1/λ_min(Q)) */
static double ct_lambda_min(const double *Q)
{
  double A[MR * MR > 0 ? MR * MR : 1], lo;
  int i, j, k, sweep;
  memcpy(A, Q, sizeof(double) * MR * MR);
  for (sweep = 0; sweep < 60; ++sweep) {
    double off = 0.0, diag = 0.0;
    for (i = 0; i < MR; ++i) {
      diag += A[i * MR + i] * A[i * MR + i];
      for (j = i + 1; j < MR; ++j) off += A[i * MR + j] * A[i * MR + j];
    }
    if (off <= 1e-30 * diag) break;
    for (i = 0; i < MR; ++i)
      for (j = i + 1; j < MR; ++j) {
        const double apq = A[i * MR + j];
        double th, t, cs, sn;
        if (apq == 0.0) continue;
        th = (A[j * MR + j] - A[i * MR + i]) / (2.0 * apq);
        t = (th >= 0.0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1.0));
        cs = 1.0 / sqrt(t * t + 1.0);
        sn = t * cs;
        for (k = 0; k < MR; ++k) {      /* A ← Jᵀ A J */
          const double aki = A[k * MR + i], akj = A[k * MR + j];
          A[k * MR + i] = cs * aki - sn * akj;
          A[k * MR + j] = sn * aki + cs * akj;
        }
        for (k = 0; k < MR; ++k) {
          const double aik = A[i * MR + k], ajk = A[j * MR + k];
          A[i * MR + k] = cs * aik - sn * ajk;
          A[j * MR + k] = sn * aik + cs * ajk;
        }
      }
  }
  lo = A[0];
  for (i = 1; i < MR; ++i) if (A[i * MR + i] < lo) lo = A[i * MR + i];
  return lo;
}

/* solve Q x = b for a symmetric positive definite Q (Cholesky); returns -1 if Q is not */
static int ct_spd_solve(const double *Q, const double *b, double *x)
{
  double L[MR * MR > 0 ? MR * MR : 1];
  int i, j, k;
  for (j = 0; j < MR; ++j) {
    double d = Q[j * MR + j];
    for (k = 0; k < j; ++k) d -= L[j * MR + k] * L[j * MR + k];
    if (!(d > 0.0)) return -1;
    L[j * MR + j] = sqrt(d);
    for (i = j + 1; i < MR; ++i) {
      double v = Q[i * MR + j];
      for (k = 0; k < j; ++k) v -= L[i * MR + k] * L[j * MR + k];
      L[i * MR + j] = v / L[j * MR + j];
    }
  }
  for (i = 0; i < MR; ++i) {
    double v = b[i];
    for (k = 0; k < i; ++k) v -= L[i * MR + k] * x[k];
    x[i] = v / L[i * MR + i];
  }
  for (i = MR - 1; i >= 0; --i) {
    double v = x[i];
    for (k = i + 1; k < MR; ++k) v -= L[k * MR + i] * x[k];
    x[i] = v / L[i * MR + i];
  }
  return 0;
}

@CT_YTS@

/* the continuous closed loop at (t, x): dx, and the logged signals τ, s, delivered torque,
   prediction error e and the estimate in use â (for PI-type adaptation â = â₀ − Γ₁Yᵀs, the
   state being â₀).  q̇_r = q̇_d − Λq̃ [− Λ₂z], q̈_r = q̈_d − Λq̃̇ [− Λ₂q̃], s = q̇ − q̇_r
   (eq. 3-1..3-3, 3-36) as the sampled controller forms them for every law; the law (@LAW@)
   then gives τ, minus the stiction term; the plant q̈ = H⁻¹(τ_a − C q̇ − g − F) with the
   plant's saturation and first-order actuators τ̇_a = ω_a(sat τ − τ_a); the adaptation
   (@ADAPT@) gives â̇ (or â̇₀), the filters' and the gain's derivatives. */
static int ct_eval(@L@_state *st, double t, const double *x, double *dx, double *tau, double *s, double *deliv,
                   double *e, double *ahat)
{
  const @P@_config *c = &st->ctrl.cfg;
  const @R@_plant_config *pc = &st->plant.cfg;
  const double *q = x, *qd = x + N, *ta = x + 2 * N, *a = x + 3 * N;
  double qdes[N], qddes[N], qdddes[N], qt[N], qtd[N], qdr[N], qddr[N], tmp[N], u[N];
  const double *arg[@SZ_ARG@];
  double *res[@SZ_RES@];
  int i;
  (void)arg; (void)res; (void)a; (void)qdr; (void)qddr; (void)ct_sgn; (void)ct_lambda_min; (void)ct_spd_solve;
  (void)ct_yts;
  if (trajectory(&st->cfg, t, qdes, qddes, qdddes) != 0) return -2;
  for (i = 0; i < N; ++i) {
    qt[i] = q[i] - qdes[i];
    qtd[i] = qd[i] - qddes[i];
  }
  ct_matvec(c->Lambda, qt, tmp, N);
  for (i = 0; i < N; ++i) qdr[i] = qddes[i] - tmp[i];
  ct_matvec(c->Lambda, qtd, tmp, N);
  for (i = 0; i < N; ++i) qddr[i] = qdddes[i] - tmp[i];
@CT_INTEGRAL@
  for (i = 0; i < N; ++i) s[i] = qd[i] - qdr[i];
@CT_ESTIMATE@
@CT_LAW@
  for (i = 0; i < N; ++i) {
    const double m = pc->tau_max[i];
    tau[i] -= c->stiction[i] * ct_sgn(s[i]);
    u[i] = tau[i];
    if (m > 0.0 && u[i] > m) u[i] = m;
    if (m > 0.0 && u[i] < -m) u[i] = -m;
    dx[i] = qd[i];
    if (pc->actuator_bandwidth > 0.0) {
      dx[2 * N + i] = pc->actuator_bandwidth * (u[i] - ta[i]);
      deliv[i] = ta[i];
    } else {
      dx[2 * N + i] = 0.0;
      deliv[i] = u[i];
    }
    e[i] = 0.0;
  }
@CT_ADAPT@
  return @R@_plant_accel(&st->plant, q, qd, deliv, dx + N);
}

long @L@_ct_run(@L@_state *st, long nsteps, int nct, const @L@_log *log)
{
  const @L@_config *c = &st->cfg;
  const double h = c->dt / (double)nct;
  double x[NX], k1[NX], k2[NX], k3[NX], k4[NX], xt[NX], tau[N], s[N], deliv[N], e[N], ahat[MR > 0 ? MR : 1];
  long done;
  int i, j;
  for (i = 0; i < N; ++i) {
    x[i] = st->plant.q[i];
    x[N + i] = st->plant.qd[i];
    x[2 * N + i] = st->plant.tau_a[i];
  }
  for (i = 0; i < MR; ++i) x[3 * N + i] = st->ctrl.@CT_ASTATE@[i];
@CT_LOAD@
  for (done = 0; done < nsteps && st->status == 0; ++done) {
    const double t0 = (double)st->k * c->dt;
    double qdes[N], qddes[N], qdddes[N];
    if (ct_eval(st, t0, x, k1, tau, s, deliv, e, ahat) != 0) { st->status = 2; st->stop_time = t0; break; }
    (void)trajectory(c, t0, qdes, qddes, qdddes);
    for (i = 0; i < N; ++i) {
      const double err = (x[i] - qdes[i]) * c->err_scale[i];   /* display units */
      if (fabs(err) > fabs(st->err_peak[i])) st->err_peak[i] = err;
      st->err_sumsq[i] += err * err;
      if (fabs(tau[i]) > st->tau_peak[i]) st->tau_peak[i] = fabs(tau[i]);
    }
    if (st->k % c->decimate == 0 || st->k == c->last_sample) {
      const long r = st->rows;
      if (log->t) log->t[r] = t0;
      put(log->q, r, N, x);
      put(log->qd, r, N, x + N);
      put(log->q_d, r, N, qdes);
      put(log->qd_d, r, N, qddes);
      put(log->tau, r, N, tau);
      put(log->tau_applied, r, N, tau);
      put(log->tau_delivered, r, N, deliv);
      put(log->a_hat, r, MR, ahat);
      put(log->s, r, N, s);
      put(log->e, r, N, e);
      if (log->gain_norm) {
@CT_GNORM@
        log->gain_norm[r] = st->gnorm;
      }
      if (log->forgetting) log->forgetting[r] = @CT_LAMBDA_LOG@;
      st->rows = r + 1;
    }
    for (j = 0; j < nct && st->status == 0; ++j) {
      const double t = t0 + (double)j * h;
      if ((j > 0 && ct_eval(st, t, x, k1, tau, s, deliv, e, ahat) != 0)) { st->status = 2; break; }
      for (i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
      if (ct_eval(st, t + 0.5 * h, xt, k2, tau, s, deliv, e, ahat) != 0) { st->status = 2; break; }
      for (i = 0; i < NX; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
      if (ct_eval(st, t + 0.5 * h, xt, k3, tau, s, deliv, e, ahat) != 0) { st->status = 2; break; }
      for (i = 0; i < NX; ++i) xt[i] = x[i] + h * k3[i];
      if (ct_eval(st, t + h, xt, k4, tau, s, deliv, e, ahat) != 0) { st->status = 2; break; }
      for (i = 0; i < NX; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
@CT_CLAMP@
    }
    if (st->status == 0) {
      int finite = 1;
      double vmax = 0.0;
      for (i = 0; i < N; ++i) {
        if (!isfinite(x[i])) finite = 0;
        if (fabs(x[N + i]) > vmax) vmax = fabs(x[N + i]);
      }
      if (!finite || vmax > 1e4) st->status = 1;
    }
    if (st->status != 0) st->stop_time = t0 + c->dt;
    st->k += 1;
  }
  for (i = 0; i < N; ++i) {
    st->plant.q[i] = x[i];
    st->plant.qd[i] = x[N + i];
    st->plant.tau_a[i] = x[2 * N + i];
  }
  for (i = 0; i < MR; ++i) st->ctrl.@CT_ASTATE@[i] = x[3 * N + i];
@CT_STORE@
  return done;
}
"""

#: the control laws in continuous time (the signals of ct_eval; ``aeff`` the estimate in use)
_CT_LAW = {
    "slotine-li": r"""  /* τ = Y(q, q̇, q̇_r, q̈_r) â − K_d s (eq. 3-11/3-14) */
  arg[0] = q; arg[1] = qd; arg[2] = qdr; arg[3] = qddr; arg[4] = aeff;
  res[0] = tau;
  (void)@R@_tau_hat(arg, res, st->ctrl.iw, st->ctrl.w, 0);
  ct_matvec(c->Kd, s, tmp, N);
  for (i = 0; i < N; ++i) tau[i] -= tmp[i];""",
    "slotine-li-lambda-h": r"""  /* K_d = λĤ: τ = Y_m(q, q̇, q̇_r, q̈_r, λ) â (eq. 3-32) */
  arg[0] = q; arg[1] = qd; arg[2] = qdr; arg[3] = qddr; arg[4] = &c->lambda_h; arg[5] = aeff;
  res[0] = tau;
  (void)@R@_tau_hat_m(arg, res, st->ctrl.iw, st->ctrl.w, 0);""",
    "computed-torque": r"""  /* τ = Ĥ(q̈_d − K_d q̃̇ − K_p q̃) + Ĉq̇ + ĝ + F̂ = Y(q, q̇, q̇, v) â (§5.4) */
  {
    double v[N], tmp2[N];
    ct_matvec(c->Kp, qt, tmp, N);
    ct_matvec(c->Kd, qtd, tmp2, N);
    for (i = 0; i < N; ++i) v[i] = qdddes[i] - tmp2[i] - tmp[i];
    arg[0] = q; arg[1] = qd; arg[2] = qd; arg[3] = v; arg[4] = aeff;
    res[0] = tau;
    (void)@R@_tau_hat(arg, res, st->ctrl.iw, st->ctrl.w, 0);
  }""",
    "pd": r"""  /* τ = −K_p q̃ − K_d q̃̇ (§3.4.4) */
  ct_matvec(c->Kp, qt, tmp, N);
  for (i = 0; i < N; ++i) tau[i] = -tmp[i];
  ct_matvec(c->Kd, qtd, tmp, N);
  for (i = 0; i < N; ++i) tau[i] -= tmp[i];""",
}
_CT_LAW["slotine-li-integral"] = _CT_LAW["slotine-li"]

#: Yᵀs (Y_mᵀs for the K_d = λĤ law, eq. 3-33) by the reverse-mode kernel
_CT_YTS = {
    "slotine-li-lambda-h": r"""static void ct_yts(@L@_state *st, const double *q, const double *qd, const double *qdr, const double *qddr,
                   const double *s, double *out)
{
  const double *arg[@SZ_ARG@];
  double *res[@SZ_RES@];
  arg[0] = q; arg[1] = qd; arg[2] = qdr; arg[3] = qddr; arg[4] = &st->ctrl.cfg.lambda_h; arg[5] = s;
  res[0] = out;
  (void)@R@_Ymts(arg, res, st->ctrl.iw, st->ctrl.w, 0);
}""",
    "": r"""static void ct_yts(@L@_state *st, const double *q, const double *qd, const double *qdr, const double *qddr,
                   const double *s, double *out)
{
  const double *arg[@SZ_ARG@];
  double *res[@SZ_RES@];
  arg[0] = q; arg[1] = qd; arg[2] = qdr; arg[3] = qddr; arg[4] = s;
  res[0] = out;
  (void)@R@_Yts(arg, res, st->ctrl.iw, st->ctrl.w, 0);
}""",
}

#: integral law (eq. 3-36): z = ∫q̃ is a state, ż = q̃
_CT_INTEGRAL = r"""  {
    const double *z = x + XZ;
    ct_matvec(c->Lambda2, z, tmp, N);
    for (i = 0; i < N; ++i) qdr[i] -= tmp[i];
    ct_matvec(c->Lambda2, qt, tmp, N);
    for (i = 0; i < N; ++i) {
      qddr[i] -= tmp[i];
      dx[XZ + i] = qt[i];
    }
  }"""

#: the estimate in use: the state â, or for PI-type adaptation â = â₀ − Γ₁Yᵀs (eq. 3-35)
_CT_ESTIMATE = {
    False: "  double *aeff = ahat;\n  for (i = 0; i < MR; ++i) aeff[i] = a[i];",
    True: r"""  double *aeff = ahat;
  {
    double ys[MR > 0 ? MR : 1], g1[MR > 0 ? MR : 1];
    ct_yts(st, q, qd, qdr, qddr, s, ys);
    ct_matvec(c->Gamma1, ys, g1, MR);
    for (i = 0; i < MR; ++i) aeff[i] = a[i] - g1[i];
  }""",
}

#: â̇ = −P(χ_s Yᵀs_Δ + χ_e Wᵀe) (eq. 3-12, 3-33, 3-35, 6-9, 7-1), the rate zeroed where it points
#: out of the bounds (§5.4; â is clamped after each RK4 step); s_Δ: the dead zone of §5.3
_CT_ADAPT = {
    "none": "  for (i = 0; i < MR; ++i) dx[3 * N + i] = 0.0;",
    "drive": r"""  {
    double drive[MR > 0 ? MR : 1], g[MR > 0 ? MR : 1];
@CT_WDECL@
    for (i = 0; i < MR; ++i) drive[i] = 0.0;
@CT_TRACK@
@CT_PRED@
@CT_PTIMES@
    for (i = 0; i < MR; ++i) {
      double r = -g[i];
      if (c->use_bounds && ((a[i] >= c->a_max[i] && r > 0.0) || (a[i] <= c->a_min[i] && r < 0.0))) r = 0.0;
      dx[3 * N + i] = r;
    }
  }""",
}

_CT_TRACK = r"""    {
      double sd[N];
      for (i = 0; i < N; ++i) sd[i] = (fabs(s[i]) < c->deadzone[i]) ? 0.0 : s[i];
      ct_yts(st, q, qd, qdr, qddr, sd, drive);
    }"""

#: the prediction error (eq. 6-9, 7-2): W = λ_f(Y_p − F[Y_p]) + F[Y_b],
#: y = F[τ] − (λ_f(p0 − F[p0]) + F[b0]), e = Wâ − y, the filters F = λ_f/(p + λ_f) as
#: states: d/dt F[u] = λ_f(u − F[u]); the drive gets Wᵀe
_CT_PRED = r"""    {
      double Yp[N * MR], p0[N], Yb[N * MR], b0[N];
      const double *fYp = x + XF, *fYb = fYp + N * MR, *fp0 = fYb + N * MR, *fb0 = fp0 + N, *ftau = fb0 + N;
      double *dfYp = dx + XF, *dfYb = dfYp + N * MR, *dfp0 = dfYb + N * MR, *dfb0 = dfp0 + N, *dftau = dfb0 + N;
      const double lf = c->lambda_f;
      const double *fed = st->cfg.delivered ? deliv : tau;
      int j;
      arg[0] = q; arg[1] = qd;
      res[0] = Yp; res[1] = p0;
      (void)@R@_Yp(arg, res, st->ctrl.iw, st->ctrl.w, 0);
      res[0] = Yb; res[1] = b0;
      (void)@R@_Yb(arg, res, st->ctrl.iw, st->ctrl.w, 0);
      for (i = 0; i < N * MR; ++i) {
        W[i] = lf * (Yp[i] - fYp[i]) + fYb[i];
        dfYp[i] = lf * (Yp[i] - fYp[i]);
        dfYb[i] = lf * (Yb[i] - fYb[i]);
      }
      for (i = 0; i < N; ++i) {
        double ei = -(ftau[i] - (lf * (p0[i] - fp0[i]) + fb0[i]));
        for (j = 0; j < MR; ++j) ei += W[i + N * j] * aeff[j];
        e[i] = ei;
        dfp0[i] = lf * (p0[i] - fp0[i]);
        dfb0[i] = lf * (b0[i] - fb0[i]);
        dftau[i] = lf * (fed[i] - ftau[i]);
      }
      for (j = 0; j < MR; ++j)
        for (i = 0; i < N; ++i) drive[j] += W[i + N * j] * e[i];
    }"""

#: the filter states live in the controller's fields between calls; F[Y_p], F[p0] start at
#: their values at t = 0, F[Y_b], F[b0], F[τ] at 0 (as the sampled controller does)
_CT_LOAD = r"""  if (st->k == 0) {
    const double *arg[@SZ_ARG@];
    double *res[@SZ_RES@], p0[N];
    arg[0] = st->plant.q; arg[1] = st->plant.qd;
    res[0] = st->ctrl.fYp; res[1] = p0;
    (void)@R@_Yp(arg, res, st->ctrl.iw, st->ctrl.w, 0);
    for (i = 0; i < N * MR; ++i) st->ctrl.fYb[i] = 0.0;
    for (i = 0; i < N; ++i) { st->ctrl.fp0[i] = p0[i]; st->ctrl.fb0[i] = 0.0; st->ctrl.ftau[i] = 0.0; }
  }
  for (i = 0; i < N * MR; ++i) { x[XF + i] = st->ctrl.fYp[i]; x[XF + N * MR + i] = st->ctrl.fYb[i]; }
  for (i = 0; i < N; ++i) {
    x[XF + 2 * N * MR + i] = st->ctrl.fp0[i];
    x[XF + 2 * N * MR + N + i] = st->ctrl.fb0[i];
    x[XF + 2 * N * MR + 2 * N + i] = st->ctrl.ftau[i];
  }"""

#: the gain in information form Q = P⁻¹ as states, then g = P·drive by a Cholesky solve:
#: SLS Q̇ = WᵀW (eq. 6-16); EFLS Q̇ = −λ₀Q + WᵀW (eq. 6-22); BGF the same with
#: λ = λ₀(1 − ‖P‖/k₀) ≥ 0 (eq. 6-26, 7-4/7-5); CF d/dt(Q − K(t)⁻¹) = −λ₀(Q − K(t)⁻¹) + WᵀW with
#: K(t) = k(t)K₀, k(t) = k_end + (1 − k_end)e^{−t/k_tau} (eq. 6-33, 7-6, 6-36/6-37);
#: constant (gradient, CG, the gradient estimator): g = Γ·drive
_CT_INFO = r"""    {
      const double *Qx = x + XG;
      double *dQ = dx + XG, lam = @LAM@;
      int j, k;
      if (lam < 0.0) lam = 0.0;
      if (ct_spd_solve(Qx, drive, g) != 0) return -1;
      for (i = 0; i < MR; ++i)
        for (j = 0; j < MR; ++j) {
          double ww = 0.0;
          for (k = 0; k < N; ++k) ww += W[k + N * i] * W[k + N * j];
          dQ[i * MR + j] = -lam * Qx[i * MR + j] + ww;
        }
      st->lambda_ct = lam;
    }"""
_CT_GAIN = {
    "constant": "    ct_matvec(c->Gamma, drive, g, MR);",
    "sls": _CT_INFO.replace("@LAM@", "0.0"),
    "efls": _CT_INFO.replace("@LAM@", "c->lambda0"),
    "bgf": _CT_INFO.replace("@LAM@", "c->lambda0 * (1.0 - 1.0 / (ct_lambda_min(Qx) * c->k0))"),
    "cf": r"""    {
      const double *Qx = x + XG;
      double *dQ = dx + XG, kt = 1.0, dinvk = 0.0;
      int j, k;
      if (c->k_end != 1.0) {
        const double ex = exp(-t / c->k_tau);
        kt = c->k_end + (1.0 - c->k_end) * ex;
        dinvk = (1.0 - c->k_end) * ex / c->k_tau / (kt * kt);   /* d/dt 1/k(t) */
      }
      if (ct_spd_solve(Qx, drive, g) != 0) return -1;
      for (i = 0; i < MR; ++i)
        for (j = 0; j < MR; ++j) {
          double ww = 0.0;
          for (k = 0; k < N; ++k) ww += W[k + N * i] * W[k + N * j];
          dQ[i * MR + j] = -c->lambda0 * (Qx[i * MR + j] - st->ctrl.K0inv[i * MR + j] / kt) + ww
                           + dinvk * st->ctrl.K0inv[i * MR + j];
        }
      st->lambda_ct = c->lambda0;
    }""",
}

_CT_STORE = r"""  for (i = 0; i < N * MR; ++i) { st->ctrl.fYp[i] = x[XF + i]; st->ctrl.fYb[i] = x[XF + N * MR + i]; }
  for (i = 0; i < N; ++i) {
    st->ctrl.fp0[i] = x[XF + 2 * N * MR + i];
    st->ctrl.fb0[i] = x[XF + 2 * N * MR + N + i];
    st->ctrl.ftau[i] = x[XF + 2 * N * MR + 2 * N + i];
  }"""

_CT_CLAMP = r"""      if (st->ctrl.cfg.use_bounds)
        for (i = 0; i < MR; ++i) {
          if (x[3 * N + i] > st->ctrl.cfg.a_max[i]) x[3 * N + i] = st->ctrl.cfg.a_max[i];
          if (x[3 * N + i] < st->ctrl.cfg.a_min[i]) x[3 * N + i] = st->ctrl.cfg.a_min[i];
        }"""


def _ct_pairs() -> tuple[tuple[str, str], ...]:
    from .laws import CONTROL_LAWS, LawError, check_combination
    out = []
    for law in CONTROL_LAWS:
        for adaptation in ADAPTATIONS:
            try:
                check_combination(law, adaptation)
            except LawError:
                continue
            out.append((law, adaptation))
    return tuple(out)


#: (law, adaptation) pairs with a continuous-time mode: every valid combination
CT_LAWS = _ct_pairs()


def loop_prefix(robot: str, law: str, adaptation: str) -> str:
    return c_name(robot, law, adaptation) + "_loop"


def loop_sources(robot: str, law: str, adaptation: str, n: int, m: int, sizes: dict | None = None) -> dict[str, str]:
    """Text of ``<P>_loop.h`` and ``<P>_loop.c`` for the controller ``<P>`` of (law, adaptation);
    with the kernels' work ``sizes`` (codegen.kernels.work_sizes) and a pair of :data:`CT_LAWS`,
    also the continuous-time mode ``<P>_loop_ct_run``."""
    ADAPTATIONS[adaptation]  # KeyError for an unknown name (callers validate first)
    P = c_name(robot, law, adaptation)
    L = P + "_loop"
    subs = {"@FIELDS@": _fields_c(n), "@L@": L, "@LU@": L.upper(), "@P@": P, "@R@": robot,
            "@N@": str(n), "@M@": str(m)}
    h, c = _H, _C
    if sizes is not None and (law, adaptation) in CT_LAWS:
        h = h.replace("\n#endif", _CT_H + "\n#endif")
        ad = ADAPTATIONS[adaptation]
        pred, gain = ad.prediction, ad.gain
        ls = pred and gain != "constant"          # the gain is a state (Q = P⁻¹)
        integral = law == "slotine-li-integral"
        adapt = _CT_ADAPT["none"] if adaptation == "none" else (
            _CT_ADAPT["drive"].replace("@CT_TRACK@", _CT_TRACK if ad.tracking else "")
            .replace("@CT_PRED@", _CT_PRED if pred else "")
            .replace("@CT_WDECL@", "    double W[N * MR];" if pred else "")
            .replace("@CT_PTIMES@", _CT_GAIN[gain]))
        gnorm = ("        st->gnorm = 1.0 / ct_lambda_min(x + XG);" if ls else
                 "        if (!st->gnorm_ok) { st->gnorm = @P@_gain_norm(&st->ctrl); st->gnorm_ok = 1; }")
        load = (_CT_LOAD if pred else "") + (
            "\n  for (i = 0; i < MR * MR; ++i) x[XG + i] = st->ctrl.Q[i];" if ls else "") + (
            "\n  for (i = 0; i < N; ++i) x[XZ + i] = st->ctrl.z[i];" if integral else "")
        store = (_CT_STORE if pred else "") + (
            "\n  for (i = 0; i < MR * MR; ++i) st->ctrl.Q[i] = x[XG + i];" if ls else "") + (
            "\n  for (i = 0; i < N; ++i) st->ctrl.z[i] = x[XZ + i];" if integral else "")
        if ad.pi_type:   # the estimate in use at the final state, as the sampled controller keeps it
            store += ("\n  if (ct_eval(st, (double)st->k * c->dt, x, k1, tau, s, deliv, e, ahat) == 0)"
                      "\n    for (i = 0; i < MR; ++i) st->ctrl.a[i] = ahat[i];")
        c = c + (_CT_C.replace("@CT_LAW@", _CT_LAW[law]).replace("@CT_ADAPT@", adapt)
                 .replace("@CT_YTS@", _CT_YTS["slotine-li-lambda-h" if law == "slotine-li-lambda-h" else ""])
                 .replace("@CT_INTEGRAL@", _CT_INTEGRAL if integral else "")
                 .replace("@CT_ESTIMATE@", _CT_ESTIMATE[ad.pi_type])
                 .replace("@CT_ASTATE@", "a0" if ad.pi_type else "a")
                 .replace("@CT_CLAMP@", _CT_CLAMP if adaptation != "none" else "")
                 .replace("@CT_NX_PRED@", " + 2 * N * MR + 3 * N" if pred else "")
                 .replace("@CT_NX_GAIN@", " + MR * MR" if ls else "")
                 .replace("@CT_NX_INT@", " + N" if integral else "")
                 .replace("@CT_GNORM@", gnorm)
                 .replace("@CT_LAMBDA_LOG@", "st->lambda_ct" if ls else "0.0")
                 .replace("@CT_LOAD@", load).replace("@CT_STORE@", store))
        subs.update({"@SZ_ARG@": str(sizes["arg"]), "@SZ_RES@": str(sizes["res"]), "@LAW@": law, "@ADAPT@": adaptation})
    for k, v in subs.items():
        h, c = h.replace(k, v), c.replace(k, v)
    return {f"{L}.h": h, f"{L}.c": c}


def trajectory_sources(name: str, texts: list[str], n: int) -> dict[str, str]:
    """An expression trajectory compiled to C: ``int <name>(double t, double *q, double *qd,
    double *qdd)``, from CasADi code generation of q_d(t) and its first two derivatives
    (taken by CasADi's algorithmic differentiation; the Python loop takes them symbolically
    with sympy, so the two agree to rounding, not bit for bit).  The work arrays are on the
    stack: no global state."""
    from roboadapt.symbolic import expressions as ex
    from roboadapt.symbolic.kinematics import CASADI_FUNCS
    import math
    import tempfile
    from pathlib import Path

    t = ca.SX.sym("t")
    env = {"t": t, "pi": math.pi}
    q = ca.vertcat(*[ex.evaluate(ex.parse(x, ["t"]), env, CASADI_FUNCS, float) for x in texts])
    qd = ca.jacobian(q, t)
    qdd = ca.jacobian(qd, t)
    f = ca.Function(f"{name}_f", [t], [ca.densify(q), ca.densify(qd), ca.densify(qdd)])
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}_f.c", {"with_header": False, "casadi_real": "double",
                                              "casadi_int": "long", "prefix": f"{name}_",
                                              "verbose": False})
        cg.add(f)
        cg.generate(tmp + "/")
        code = Path(tmp, f"{name}_f.c").read_text()
    from .kernels import _silence_unused
    code = _silence_unused(code)
    wrapper = f"""
/* q_d(t), q̇_d(t), q̈_d(t) of the scenario's expression trajectory (n = {n}) */
int {name}(double t, double *q, double *qd, double *qdd)
{{
  const double *arg[{max(f.sz_arg(), 1)}];
  double *res[{max(f.sz_res(), 3)}];
  long iw[{max(f.sz_iw(), 1)}];
  double w[{max(f.sz_w(), 1)}];
  arg[0] = &t;
  res[0] = q; res[1] = qd; res[2] = qdd;
  return {name}_f(arg, res, iw, w, 0);
}}
"""
    return {f"{name}.c": code + wrapper}
