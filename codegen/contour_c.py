"""Generated C for the §8.4.3 contour laws with force specification (thesis eq. 8-20–8-28).

``contour_sources(cm, laws)`` returns the C files of a contour mechanism's controllers (one robot,
two joints, its grip point on a rigid unilateral curve; :mod:`roboadapt.runtime.contour_control`
is the Python truth model and documents every formula):

* ``<mech>_contour_kernels.c/.h`` — CasADi code built from the very expressions of
  :class:`~roboadapt.runtime.contour_control.ContourModel` (its functions are called on symbols):
  ``grip`` (the grip point p(q), world frame), ``curve`` (r(σ)), ``foot`` (the foot-point residual
  (r − p)·r′ and its σ-derivative), ``law_ct`` / ``law_ad`` (one sample of the law after σ is known:
  M, b, J of eq. 8-19, F_x of eq. 8-22 or of the adaptive row, F_y of eq. 8-25 with ε = m_y ε₀ and
  k₃ = m_y k₀ of eq. 8-27/8-28, Coulomb compensation r_f, τ = Jᵀ(F_x, F_y); the adaptive kernel
  also returns the regressor row Y).
* ``<P>.c/.h`` per law, ``P`` = ``<mech>_contour_computed_torque`` or ``<mech>_contour_adaptive``:
  caller-owned state, ``_init`` validating the configuration, ``_step`` with status codes (a
  rejected sample holds the last good torque and leaves the state untouched), ``_sense`` (the
  §8.3.2 force-sensor option), no allocation, no I/O, no globals.

One sample of ``_step`` (the sequence of :meth:`ContourController.step`):

1. σ: the foot of the grip point on the curve, Newton on (r(σ) − p)·r′(σ) = 0 from the previous
   sample's σ (on the first sample from the nearest of 129 evenly spaced points of the declared
   range), at most 50 iterations, stopping when a step is below 1e-14; ``ERR_NEWTON`` if the
   derivative vanishes, the iterate is non-finite, or the last step is still above 1e-9.
2. The law kernel; ``ERR_SINGULAR`` when |det J| < ``singular_tol``·max|J_ij|² (J = A⁻¹J_p: the
   arm's Jacobian or the contour frame degenerate), ``ERR_OUTPUT`` on any non-finite result.
3. Adaptive law: π̂_U ← π̂_U − dt Γ Y_U s (forward Euler; U: the robot's unknown standard
   parameters), after τ is formed (as the Python reference).

The contact guarantee of §8.4.3C (ε ≥ D_y + |M₁₁⁻¹M₂₁|D_x over the range) is a configuration-time
check done in Python (``check_contact_guarantee``, run by the scenario loader and the bindings);
the C code does not repeat it.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from .kernels import _silence_unused
from .mechanism_c import _MAKEFILE, MechanismCodegenError, _f

#: the generated contour laws (``generate --law``)
CONTOUR_LAWS = ("contour-computed-torque", "contour-adaptive")

STEP_CODES = [
    ("OK", 0, "τ computed, state advanced"),
    ("ERR_INPUT", -1, "a non-finite input (q, q̇, x_d, ẋ_d, ẍ_d): tau = the last good torque, state untouched"),
    ("ERR_OUTPUT", -2, "τ, F or π̂ came out non-finite: tau = the last good torque, state untouched"),
    ("ERR_NEWTON", -3, "the foot-point Newton did not converge (zero derivative, non-finite iterate, or last "
                       "step above 1e-9 after 50 iterations): tau = the last good torque, state untouched"),
    ("ERR_SINGULAR", -4, "|det J| < singular_tol·max|J_ij|² (J = A⁻¹J_p of eq. 8-19): tau = the last good "
                         "torque, state untouched"),
]

INIT_CODES = [
    ("INIT_OK", 0, "", "configuration accepted"),
    ("EINIT_DT", -1, "dt", "not a finite positive sample period"),
    ("EINIT_NONFINITE", -2, "", "NaN or ±Inf in the configuration or in pi0"),
    ("EINIT_GAIN1", -3, "g1", "K1 (computed torque) or Lambda (adaptive): not positive"),
    ("EINIT_GAIN2", -4, "g2", "K2 (computed torque) or Kd (adaptive): not positive"),
    ("EINIT_GAMMA", -5, "Gamma", "negative"),
    ("EINIT_EPS", -6, "eps_value", "negative, or eps_is_eps0 not 0 or 1"),
    ("EINIT_K0", -7, "k0", "negative"),
    ("EINIT_VEPS", -8, "v_eps", "not positive"),
    ("EINIT_MU", -9, "mu", "negative"),
    ("EINIT_SENSOR", -10, "sensor_period/sensor_alpha", "period negative, or alpha not in (0, 1]"),
    ("EINIT_SINGULAR_TOL", -11, "singular_tol", "not in (0, 1)"),
]

#: (C type, name, comment)
CONFIG_FIELDS = [
    ("double", "dt", "sample period, s (> 0)"),
    ("double", "g1", "computed torque: K1 (velocity gain); adaptive: Lambda (s = x̃̇ + Λx̃)"),
    ("double", "g2", "computed torque: K2 (position gain); adaptive: Kd"),
    ("double", "Gamma", "adaptive: adaptation gain (>= 0; 0 = no adaptation)"),
    ("double", "eps_value", "ε₀ (N/kg) if eps_is_eps0, else ε (N); >= 0"),
    ("int", "eps_is_eps0", "1: ε = m_y ε₀ (eq. 8-28); 0: ε = eps_value"),
    ("double", "k0", "bounce damping: k₃ = m_y k₀ (>= 0)"),
    ("double", "v_eps", "the Coulomb sign sgn(σ̇) is linear over |σ̇| < v_eps (> 0)"),
    ("double", "mu", "the wall's Coulomb coefficient of the friction model (>= 0)"),
    ("int", "sensor_period", "§8.3.2 force sensor: samples per update (0 = off)"),
    ("double", "sensor_alpha", "§8.3.2: filter gain α in (0, 1]"),
    ("double", "singular_tol", "relative threshold of det J, in (0, 1)"),
]

DEFAULTS = {"singular_tol": 1e-9, "v_eps": 1e-3}

#: layout of the law kernels' output vector after τ (2 values)
OUT = ["Fx", "Fy", "eps", "eps_cmd", "k3", "m_y", "ratio", "r_f", "y", "sigd", "yd", "e", "s", "detJ",
       "J00", "J01", "J10", "J11"]
NPAR = 8       # g1, g2, eps_value, eps_is_eps0, k0, v_eps, mu, delta_hat


def c_prefix(mech: str, law: str) -> str:
    return f"{mech}_{law.replace('-', '_')}"


def check_contour(cm) -> None:
    """The robot's joint count must equal the contact's coordinate count (J square): (σ, y) on a planar
    curve, 2; (σ₁, σ₂, y) on a plane in space, 3 (:mod:`roboadapt.codegen.contour_plane_c`)."""
    need = 3 if getattr(cm.k, "shape", None) == "plane" else 2
    if cm.n != need:
        raise MechanismCodegenError(f"robots[{cm.k.grip.robot}]: the contact has {need} coordinates and the contour "
                                    f"controller needs as many joints (J is {need} × {need}), this robot has {cm.n}")


def kernel_functions(cm) -> dict[str, ca.Function]:
    """Name -> CasADi Function of the contour kernels (module docstring), built from ``cm``'s own
    functions called on symbols."""
    name = cm.im.mech.name
    n, npi = cm.n, cm.model.pi.numel()
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    sig = ca.SX.sym("sig")
    xr = ca.SX.sym("xref", 3)
    pi = ca.SX.sym("pi", npi)
    par = ca.SX.sym("par", NPAR)
    _, p, _, _, _ = cm.f_meas(q, sig)
    r, dr, ddr = cm.geo(sig)
    out = {"grip": ca.Function(f"{name}_contour_grip", [q], [p], ["q"], ["p"]),
           "curve": ca.Function(f"{name}_contour_curve", [sig], [r], ["sig"], ["r"]),
           "foot": ca.Function(f"{name}_contour_foot", [q, sig], [ca.dot(r - p, dr), ca.dot(dr, dr) +
                                                                  ca.dot(r - p, ddr)], ["q", "sig"], ["f", "df"])}
    y = cm.f_meas(q, sig)[0]
    xid = cm.f_xid(q, qd, sig, y)
    sigd, yd = xid[0], xid[1]
    M, b, J, _ = cm.f_quant(q, qd, sig, y, sigd, yd, pi)
    g1, g2, ev, is0, k0, veps, mu, dh = (par[i] for i in range(NPAR))
    my = M[1, 1] - M[0, 1] ** 2 / M[0, 0]
    k3 = my * k0
    eps = ca.if_else(is0 > 0.5, my * ev, ev)
    speed = ca.norm_2(dr)
    sg = ca.fmin(ca.fmax(sigd / veps, -1.0), 1.0)
    rf = mu * speed * eps * sg
    e, ed = sig - xr[0], sigd - xr[1]
    detJ = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    ratio = M[1, 0] / M[0, 0]

    def tail(Fx, s):
        eps_cmd = eps - dh
        Fy = eps_cmd - k3 * yd + b[1] + ratio * (Fx - b[0] - rf)
        tau = ca.mtimes(J.T, ca.vertcat(Fx, Fy))
        vals = dict(Fx=Fx, Fy=Fy, eps=eps, eps_cmd=eps_cmd, k3=k3, m_y=my, ratio=ratio, r_f=rf, y=y, sigd=sigd,
                    yd=yd, e=e, s=s, detJ=detJ, J00=J[0, 0], J01=J[0, 1], J10=J[1, 0], J11=J[1, 1])
        return ca.vertcat(tau, *[vals[k] for k in OUT])

    u = xr[2] - g1 * ed - g2 * e
    o_ct = tail(M[0, 0] * u + b[0] + rf, ed)
    s = ed + g1 * e
    Y = cm.f_Y(q, qd, sig, y, sigd, yd, xr[1] - g1 * e, xr[2] - g1 * ed)
    o_ad = tail(ca.mtimes(Y, pi) - g2 * s + rf, s)
    ins, names = [q, qd, sig, xr, pi, par], ["q", "qd", "sig", "xref", "pi", "par"]
    out["law_ct"] = ca.Function(f"{name}_contour_law_ct", ins, [ca.densify(o_ct)], names, ["o"])
    out["law_ad"] = ca.Function(f"{name}_contour_law_ad", ins, [ca.densify(o_ad), ca.densify(Y.T)], names,
                                ["o", "Y"])
    return out


def kernel_sources(name: str, functions) -> dict[str, str]:
    base = f"{name}_contour_kernels"
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{base}.c", {"with_header": True, "casadi_real": "double", "casadi_int": "long",
                                            "prefix": f"{base}_", "verbose": False})
        for f in functions.values():
            cg.add(f)
        cg.generate(tmp + "/")
        c_code = Path(tmp, f"{base}.c").read_text()
        h_code = Path(tmp, f"{base}.h").read_text()
    return {f"{base}.c": _silence_unused(c_code), f"{base}.h": h_code}


_HEADER = r"""/* @P@.h — §8.4.3 contour controller (@LAW@) of @MECH@, generated by roboadapt; do not edit.
 * Force specification along a rigid unilateral contour: motion along the contour (@EQ@),
 * normal force ε = m_y ε₀ with bounce damping k₃ = m_y k₀ (eq. 8-25–8-28), Coulomb compensation,
 * τ = Jᵀ(F_x, F_y).  See docs/contour-control.md.  Caller-owned state, no allocation, no I/O. */
#ifndef @PU@_H
#define @PU@_H
#ifdef __cplusplus
extern "C" {
#endif

#define @PU@_N 2
#define @PU@_NP @NP@
#define @PU@_NOUT @NOUT@
@ENUMS@

typedef struct {
@CONFIG@
} @P@_config;

typedef struct {
  @P@_config cfg;
  double pi[@NP@];         /* model parameters π (adapted: π̂) */
  double tau[2];           /* the last good torque */
  double o[@NOUT@];        /* the last sample's kernel output: τ, then @OUTS@ */
  double Y[@NP@];          /* adaptive: the last regressor row */
  double sig;              /* the contour coordinate σ of the last sample */
  double delta_hat;        /* §8.3.2: filtered force offset δ̂ */
  double window_sum;
  int window_n;
  int have_prev;
  long steps;
  const double *arg[@SZA@];
  double *res[@SZR@];
  long iw[@SZIW@];
  double w[@SZW@];
} @P@_state;

int @P@_init(@P@_state *st, const @P@_config *cfg, const double *pi0);   /* pi0 NULL: nominal π */
int @P@_reset(@P@_state *st, const double *pi0);                          /* pi0 NULL: keep π̂ */
int @P@_step(@P@_state *st, const double *q, const double *qd, double x_d, double xd_d, double xdd_d,
             double *tau);
int @P@_sense(@P@_state *st, double rn_measured);   /* §8.3.2: the measured normal force of the last sample */
const double *@P@_estimates(const @P@_state *st);
const double *@P@_outputs(const @P@_state *st);
double @P@_sigma(const @P@_state *st);
double @P@_delta_hat(const @P@_state *st);
unsigned long @P@_config_size(void);
unsigned long @P@_state_size(void);

#ifdef __cplusplus
}
#endif
#endif
"""

_SOURCE = r"""/* @P@.c — §8.4.3 contour controller of @MECH@ (see @P@.h).  Generated by roboadapt; do not edit. */
#include <math.h>
#include <string.h>
#include "@P@.h"
#include "@MECH@_contour_kernels.h"

#define NP @NP@
#define NOUT @NOUT@
#define SZA @SZA@
#define SZR @SZR@
#define GRID 129

static const double PI_NOMINAL[NP] = {@PINOM@};
static const int UNKNOWN[NP] = {@UNK@};
static const double RANGE_LO = @LO@, RANGE_HI = @HI@;

static int kcall(@P@_state *st, int (*f)(const double **, double **, long *, double *, int),
                 const double *a0, const double *a1, const double *a2, const double *a3, const double *a4,
                 const double *a5, double *r0, double *r1)
{
  int i;
  for (i = 0; i < SZA; ++i) st->arg[i] = 0;
  for (i = 0; i < SZR; ++i) st->res[i] = 0;
  st->arg[0] = a0; st->arg[1] = a1; st->arg[2] = a2; st->arg[3] = a3; st->arg[4] = a4; st->arg[5] = a5;
  st->res[0] = r0; st->res[1] = r1;
  return f(st->arg, st->res, st->iw, st->w, 0);
}

static int all_finite(const double *x, int k)
{
  int i;
  for (i = 0; i < k; ++i) if (!isfinite(x[i])) return 0;
  return 1;
}

int @P@_init(@P@_state *st, const @P@_config *cfg, const double *pi0)
{
  const double *c = (const double *)0;
  double vals[10];
  int i;
  if (!st || !cfg) return @PU@_EINIT_NONFINITE;
  vals[0] = cfg->dt; vals[1] = cfg->g1; vals[2] = cfg->g2; vals[3] = cfg->Gamma; vals[4] = cfg->eps_value;
  vals[5] = cfg->k0; vals[6] = cfg->v_eps; vals[7] = cfg->mu; vals[8] = cfg->sensor_alpha;
  vals[9] = cfg->singular_tol;
  if (!all_finite(vals, 10)) return @PU@_EINIT_NONFINITE;
  if (pi0 && !all_finite(pi0, NP)) return @PU@_EINIT_NONFINITE;
  if (!(cfg->dt > 0)) return @PU@_EINIT_DT;
  if (!(cfg->g1 > 0)) return @PU@_EINIT_GAIN1;
  if (!(cfg->g2 > 0)) return @PU@_EINIT_GAIN2;
  if (cfg->Gamma < 0) return @PU@_EINIT_GAMMA;
  if (cfg->eps_value < 0 || (cfg->eps_is_eps0 != 0 && cfg->eps_is_eps0 != 1)) return @PU@_EINIT_EPS;
  if (cfg->k0 < 0) return @PU@_EINIT_K0;
  if (!(cfg->v_eps > 0)) return @PU@_EINIT_VEPS;
  if (cfg->mu < 0) return @PU@_EINIT_MU;
  if (cfg->sensor_period < 0 || (cfg->sensor_period > 0 && !(cfg->sensor_alpha > 0 && cfg->sensor_alpha <= 1)))
    return @PU@_EINIT_SENSOR;
  if (!(cfg->singular_tol > 0 && cfg->singular_tol < 1)) return @PU@_EINIT_SINGULAR_TOL;
  memset(st, 0, sizeof(*st));
  st->cfg = *cfg;
  c = pi0 ? pi0 : PI_NOMINAL;
  for (i = 0; i < NP; ++i) st->pi[i] = c[i];
  return @PU@_INIT_OK;
}

int @P@_reset(@P@_state *st, const double *pi0)
{
  int i;
  if (!st) return @PU@_EINIT_NONFINITE;
  if (pi0 && !all_finite(pi0, NP)) return @PU@_EINIT_NONFINITE;
  if (pi0) for (i = 0; i < NP; ++i) st->pi[i] = pi0[i];
  st->have_prev = 0; st->delta_hat = 0; st->window_sum = 0; st->window_n = 0; st->steps = 0;
  st->tau[0] = st->tau[1] = 0;
  return @PU@_INIT_OK;
}

/* the foot of the grip point on the curve (step 1 of the module's sample); 0 on success */
static int foot(@P@_state *st, const double *q, double *sig_out)
{
  double s, f, df, step = 0, p[2], r[2], best = HUGE_VAL, d;
  int i;
  if (st->have_prev) {
    s = st->sig;
  } else {                     /* the nearest of GRID points of the range */
    if (kcall(st, @MECH@_contour_grip, q, 0, 0, 0, 0, 0, p, 0)) return -1;
    s = RANGE_LO;
    for (i = 0; i < GRID; ++i) {
      double g = RANGE_LO + (RANGE_HI - RANGE_LO) * (double)i / (double)(GRID - 1);
      if (i == GRID - 1) g = RANGE_HI;
      if (kcall(st, @MECH@_contour_curve, &g, 0, 0, 0, 0, 0, r, 0)) return -1;
      d = sqrt((r[0] - p[0]) * (r[0] - p[0]) + (r[1] - p[1]) * (r[1] - p[1]));
      if (d < best) { best = d; s = g; }
    }
  }
  for (i = 0; i < 50; ++i) {
    if (kcall(st, @MECH@_contour_foot, q, &s, 0, 0, 0, 0, &f, &df)) return -1;
    if (!(df != 0) || !isfinite(f) || !isfinite(df)) return -1;
    step = -f / df;
    s += step;
    if (!isfinite(s)) return -1;
    if (fabs(step) < 1e-14) break;
  }
  if (fabs(step) > 1e-9) return -1;
  *sig_out = s;
  return 0;
}

int @P@_step(@P@_state *st, const double *q, const double *qd, double x_d, double xd_d, double xdd_d,
             double *tau)
{
  double xr[3], par[8], o[NOUT], Y[NP], sig = 0, jmax = 0, newpi[NP];
  int i, adaptive = @ADAPTIVE@;
  if (!st || !q || !qd || !tau) return @PU@_ERR_INPUT;
  xr[0] = x_d; xr[1] = xd_d; xr[2] = xdd_d;
  if (!all_finite(q, 2) || !all_finite(qd, 2) || !all_finite(xr, 3)) {
    tau[0] = st->tau[0]; tau[1] = st->tau[1];
    return @PU@_ERR_INPUT;
  }
  if (foot(st, q, &sig)) { tau[0] = st->tau[0]; tau[1] = st->tau[1]; return @PU@_ERR_NEWTON; }
  par[0] = st->cfg.g1; par[1] = st->cfg.g2; par[2] = st->cfg.eps_value; par[3] = (double)st->cfg.eps_is_eps0;
  par[4] = st->cfg.k0; par[5] = st->cfg.v_eps; par[6] = st->cfg.mu; par[7] = st->delta_hat;
  if (kcall(st, @KERNEL@, q, qd, &sig, xr, st->pi, par, o, adaptive ? Y : 0)) {
    tau[0] = st->tau[0]; tau[1] = st->tau[1];
    return @PU@_ERR_OUTPUT;
  }
  for (i = 0; i < 4; ++i) if (fabs(o[2 + @IJ00@ + i]) > jmax) jmax = fabs(o[2 + @IJ00@ + i]);
  if (!isfinite(o[2 + @IDET@]) || !(fabs(o[2 + @IDET@]) >= st->cfg.singular_tol * jmax * jmax) || !(jmax > 0)) {
    tau[0] = st->tau[0]; tau[1] = st->tau[1];
    return @PU@_ERR_SINGULAR;
  }
  for (i = 0; i < NP; ++i) newpi[i] = st->pi[i];
  if (adaptive && st->cfg.Gamma > 0)
    for (i = 0; i < NP; ++i)
      if (UNKNOWN[i]) newpi[i] = st->pi[i] - st->cfg.dt * st->cfg.Gamma * Y[i] * o[2 + @IS@];
  if (!all_finite(o, NOUT) || !all_finite(newpi, NP) || (adaptive && !all_finite(Y, NP))) {
    tau[0] = st->tau[0]; tau[1] = st->tau[1];
    return @PU@_ERR_OUTPUT;
  }
  for (i = 0; i < NP; ++i) st->pi[i] = newpi[i];
  for (i = 0; i < NOUT; ++i) st->o[i] = o[i];
  if (adaptive) for (i = 0; i < NP; ++i) st->Y[i] = Y[i];
  st->sig = sig;
  st->have_prev = 1;
  st->steps += 1;
  st->tau[0] = tau[0] = o[0];
  st->tau[1] = tau[1] = o[1];
  return @PU@_OK;
}

int @P@_sense(@P@_state *st, double rn_measured)
{
  if (!st || !isfinite(rn_measured)) return @PU@_ERR_INPUT;
  if (st->cfg.sensor_period <= 0 || !st->have_prev) return @PU@_OK;
  st->window_sum += rn_measured - st->o[2 + @IEPSCMD@];
  st->window_n += 1;
  if (st->window_n >= st->cfg.sensor_period) {
    double a = st->cfg.sensor_alpha;
    st->delta_hat = (1 - a) * st->delta_hat + a * (st->window_sum / (double)st->window_n);
    st->window_sum = 0;
    st->window_n = 0;
  }
  return @PU@_OK;
}

const double *@P@_estimates(const @P@_state *st) { return st->pi; }
const double *@P@_outputs(const @P@_state *st) { return st->o; }
double @P@_sigma(const @P@_state *st) { return st->sig; }
double @P@_delta_hat(const @P@_state *st) { return st->delta_hat; }
unsigned long @P@_config_size(void) { return (unsigned long)sizeof(@P@_config); }
unsigned long @P@_state_size(void) { return (unsigned long)sizeof(@P@_state); }
"""


def _enums(PU: str) -> str:
    lines = ["/* status codes of _step */", "enum {"]
    lines += [f"  {PU}_{s} = {v},   /* {m} */" for s, v, m in STEP_CODES]
    lines += ["};", "/* return codes of _init/_reset */", "enum {"]
    lines += [f"  {PU}_{s} = {v},   /* {f + ': ' if f else ''}{m} */" for s, v, f, m in INIT_CODES]
    return "\n".join(lines + ["};"])


def controller_sources(cm, law: str, functions) -> dict[str, str]:
    name = cm.im.mech.name
    P = c_prefix(name, law)
    PU = P.upper()
    work = {"arg": max(max(f.sz_arg() for f in functions.values()), 6),
            "res": max(max(f.sz_res() for f in functions.values()), 2),
            "iw": max(max(f.sz_iw() for f in functions.values()), 1),
            "w": max(max(f.sz_w() for f in functions.values()), 1)}
    npi = cm.model.pi.numel()
    unknown = set(cm.unknown)
    sub = {"@P@": P, "@PU@": PU, "@MECH@": name, "@LAW@": law, "@NP@": str(npi), "@NOUT@": str(2 + len(OUT)),
           "@OUTS@": ", ".join(OUT), "@SZA@": str(work["arg"]), "@SZR@": str(work["res"]),
           "@SZIW@": str(work["iw"]), "@SZW@": str(work["w"]),
           "@EQ@": "adaptive, eq. 8-8–8-10 on σ" if law == "contour-adaptive" else "computed torque, eq. 8-22",
           "@ENUMS@": _enums(PU),
           "@CONFIG@": "\n".join(f"  {t} {n};   /* {c} */" for t, n, c in CONFIG_FIELDS),
           "@PINOM@": ", ".join(_f(float(v)) for v in cm.pi_nominal),
           "@UNK@": ", ".join("1" if i in unknown else "0" for i in range(npi)),
           "@LO@": _f(float(cm.range[0])), "@HI@": _f(float(cm.range[1])),
           "@ADAPTIVE@": "1" if law == "contour-adaptive" else "0",
           "@KERNEL@": f"{name}_contour_{'law_ad' if law == 'contour-adaptive' else 'law_ct'}",
           "@IJ00@": str(OUT.index("J00")), "@IDET@": str(OUT.index("detJ")), "@IS@": str(OUT.index("s")),
           "@IEPSCMD@": str(OUT.index("eps_cmd"))}
    h, c = _HEADER, _SOURCE
    for k, v in sub.items():
        h, c = h.replace(k, v), c.replace(k, v)
    return {f"{P}.h": h, f"{P}.c": c}


def contour_sources(cm, laws, cflags: str) -> dict[str, str]:
    """Every file (name -> text) of a contour mechanism's generated folder but the manifest."""
    check_contour(cm)
    for law in laws:
        if law not in CONTOUR_LAWS:
            raise MechanismCodegenError(f"--law: {law!r} is not a contour law ({' | '.join(CONTOUR_LAWS)})")
    functions = kernel_functions(cm)
    files = kernel_sources(cm.im.mech.name, functions)
    for law in laws:
        files.update(controller_sources(cm, law, functions))
    files["Makefile"] = _MAKEFILE.replace("@R@", cm.im.mech.name).replace("@CFLAGS@", cflags).replace(
        "θ-space controllers", "contour controllers").replace("docs/mechanism-c.md", "docs/contour-control.md")
    return files


def write_contour(mech_path, laws, out_dir, progress=None) -> list[Path]:
    """Generate a contour mechanism's controllers into ``out_dir`` (atomic replacement and manifest as the
    crank mechanisms); ``laws`` None: both contour laws."""
    from roboadapt.runtime.contour_control import ContourModel
    from roboadapt.symbolic.integrated import build_integrated
    from roboadapt.symbolic.mechanism import load

    from .generate import CFLAGS, check_out_dir, replace_folder
    from .mechanism_c import _manifest

    say = progress or (lambda stage: None)
    out_dir = check_out_dir(Path(out_dir))
    say("integrated model")
    im = build_integrated(load(mech_path))
    laws = list(laws) if laws else list(CONTOUR_LAWS)
    say("contour kernels and controllers")
    from roboadapt.runtime.contour_plane import PlaneContourModel, is_plane_mechanism
    if is_plane_mechanism(im.mech):      # a plane in space: codegen/contour_plane_c.py
        from .contour_plane_c import plane_sources
        files = plane_sources(PlaneContourModel(im), laws, CFLAGS)
    else:
        files = contour_sources(ContourModel(im), laws, CFLAGS)
    pairs = [(law, "none") for law in laws]
    return replace_folder(out_dir, files, lambda folder: _manifest(im, pairs, folder, mech_path))

