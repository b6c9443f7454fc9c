"""Generated C for the θ-space laws of a crank mechanism (thesis §8.2–8.3, eq. 8-7 to 8-12).

``mechanism_sources(im, laws)`` returns the C files of a mechanism's controllers:

* ``<mech>_kernels.c/.h`` — CasADi code of the integrated model's functions
  (:mod:`roboadapt.symbolic.integrated`, reused as they are): the world position of the grip
  point that measures each coordinate (``grip<j>``), the closure Φ(q, θ) and its Jacobians
  ``closure_jac`` (∂Φ/∂q, ∂Φ/∂θ), M, C_θ, g_θ, F_θ and the regressor Y (with τ₀).
* ``<P>.c/.h`` per law — the controller, hand-written around those kernels: caller-owned
  state, ``_init`` validating the configuration, ``_step`` with status codes (a rejected
  sample holds the last good torque), ``_reset``; no allocation, no I/O, no globals.

One sample of ``_step`` (the same sequence as the Python reference
:class:`roboadapt.runtime.mechanism_control.MechanismController`, which is the truth the tests
compare with):

1. θ from the joints: for every coordinate, the angle of its first grip point about the crank
   pivot (atan2), unwrapped to the branch nearest the previous sample's θ (the middle of the
   declared range on the first sample).
2. With ``cfg.project = 1``, q is replaced by the solution of Φ(q, θ) = 0 at that θ: Newton
   q ← q − Φ_q⁻¹Φ seeded by the previous sample's solution (the measured q on the first
   sample), at most ``newton_max_iter`` iterations, converged when ‖Φ‖∞ ≤ ``newton_tol``
   (metres); else ``ERR_NEWTON``.  With ``project = 0`` (default of the bindings) the measured
   q is used as it is, as the Python reference does.
3. Z = ∂q/∂θ by the implicit-function theorem (eq. 8-2): Φ_q Z = −Φ_θ solved by LU with partial
   pivoting; a pivot |u_kk| < ``singular_tol``·max|Φ_q| is ``ERR_SINGULAR``.  θ̇ = (ZᵀZ)⁻¹Zᵀq̇
   (the least-squares inverse of q̇ = Zθ̇).
4. The motion input F (eq. 8-7/8-17 or 8-8–8-10) and the resolution τ = Q⁻¹Z[ZᵀQ⁻¹Z]⁻¹F,
   Q = diag(1/cᵢ²) (eq. 8-12).

Only cranks are supported (contours: the force specification of §8.3.2 is not generated);
a mechanism with a contour is refused with a ``path: reason`` error.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .kernels import _silence_unused

#: the θ-space laws and the adaptations each accepts
THETA_LAWS = {"theta-computed-torque": ("none",), "theta-adaptive": ("gradient", "composite-cg", "none")}

#: status codes of ``<P>_step``: (suffix, value, meaning)
STEP_CODES = [
    ("OK", 0, "τ computed, state advanced"),
    ("AT_BOUND", 1, "τ computed, state advanced; with use_bounds, at least one â_j ended the sample on "
                    "a_min_j or a_max_j"),
    ("ERR_INPUT", -1, "a non-finite input (q, q̇, θ_d, θ̇_d, θ̈_d): tau = the last good torque, state untouched"),
    ("ERR_OUTPUT", -2, "θ, Z, F, τ or â came out non-finite: tau = the last good torque, state untouched"),
    ("ERR_NEWTON", -3, "project = 1 and Newton on the closure did not reach ‖Φ‖∞ ≤ newton_tol within "
                       "newton_max_iter iterations (or met a singular Φ_q): tau = the last good torque, state untouched"),
    ("ERR_SINGULAR", -4, "Φ_q has an LU pivot below singular_tol·max|Φ_q| (Z = ∂q/∂θ undefined), or ZᵀZ or "
                         "ZᵀQ⁻¹Z is not positive definite: tau = the last good torque, state untouched"),
]

#: return codes of ``<P>_init``/``_reset``: (suffix, value, config field, reason)
INIT_CODES = [
    ("INIT_OK", 0, "", "configuration accepted"),
    ("EINIT_DT", -1, "dt", "not a finite positive sample period"),
    ("EINIT_NONFINITE", -2, "", "NaN or ±Inf in the configuration (±Inf allowed only in a_min/a_max) or in a0"),
    ("EINIT_LAMBDA", -3, "Lambda", "not symmetric positive definite"),
    ("EINIT_KD", -4, "Kd", "not symmetric positive definite"),
    ("EINIT_GAMMA", -5, "Gamma", "not symmetric positive definite"),
    ("EINIT_K1", -6, "K1", "not symmetric positive definite"),
    ("EINIT_K2", -7, "K2", "not symmetric positive definite"),
    ("EINIT_WEIGHTS", -8, "c", "a torque weight is not finite and positive"),
    ("EINIT_BOUNDS", -9, "a_min", "a_min_j > a_max_j with use_bounds"),
    ("EINIT_DEADZONE", -10, "deadzone", "a dead-zone width is negative"),
    ("EINIT_NEWTON_ITER", -11, "newton_max_iter", "not in 1..1000"),
    ("EINIT_NEWTON_TOL", -12, "newton_tol", "not finite and positive"),
    ("EINIT_SINGULAR_TOL", -13, "singular_tol", "not in (0, 1)"),
    ("EINIT_FLAG", -14, "project/use_bounds", "not 0 or 1"),
    ("EINIT_LAMBDA_F", -15, "lambda_f", "not finite and positive (composite-cg)"),
]

#: config struct: (C type, name, length expression or None, comment); lengths in N (joints),
#: N1 (coordinates θ), M (adapted base parameters, at least 1), NP (standard parameters π)
CONFIG_FIELDS = [
    ("double", "dt", None, "sample period, s (> 0)"),
    ("double", "Lambda", "N1*N1", "theta-adaptive: Λ of s = θ̃̇ + Λθ̃ (SPD)"),
    ("double", "Kd", "N1*N1", "theta-adaptive: K_d (SPD)"),
    ("double", "Gamma", "M*M", "theta-adaptive/gradient: Γ (SPD)"),
    ("double", "lambda_f", None, "theta-adaptive/composite-cg: prediction-error filter bandwidth, rad/s (> 0)"),
    ("double", "K1", "N1*N1", "theta-computed-torque: velocity gain (SPD)"),
    ("double", "K2", "N1*N1", "theta-computed-torque: position gain (SPD)"),
    ("double", "pi", "NP", "theta-computed-torque: the model's standard parameters π"),
    ("double", "c", "N", "torque weights c_i > 0 of eq. 8-12 (Q = diag(1/c_i²)), e.g. the torque limits"),
    ("double", "deadzone", "N1", "theta-adaptive/gradient, composite-cg: dead zone on s (>= 0)"),
    ("int", "use_bounds", None, "theta-adaptive/gradient, composite-cg: 1 = keep â in [a_min, a_max]"),
    ("double", "a_min", "M", "lower parameter bounds"),
    ("double", "a_max", "M", "upper parameter bounds"),
    ("int", "project", None, "1 = Newton projection of q onto the closure at the measured θ"),
    ("int", "newton_max_iter", None, "iteration cap of the projection (1..1000)"),
    ("double", "newton_tol", None, "projection converged when ‖Φ‖∞ <= newton_tol, m (> 0)"),
    ("double", "singular_tol", None, "relative LU pivot threshold for Φ_q, in (0, 1)"),
]

#: defaults the bindings and the example use (documented in docs/mechanism-c.md)
DEFAULTS = {"project": 0, "newton_max_iter": 20, "newton_tol": 1e-10, "singular_tol": 1e-6, "use_bounds": 0}

SYM_RTOL = 1e-10

KERNELS = ("closure", "closure_jac", "M", "C", "g", "Ffr", "Y", "Yp", "Yb")
#: kernels that only exist with adapted parameters
ADAPTED_KERNELS = ("Y", "Yp", "Yb")


class MechanismCodegenError(ValueError):
    """A mechanism or law that cannot be generated (bad input: ``path: reason``)."""

    def __reduce__(self):
        return (MechanismCodegenError, self.args)


def c_prefix(mech: str, law: str, adaptation: str) -> str:
    base = f"{mech}_{law.replace('-', '_')}"
    return base if adaptation == "none" else f"{base}_{adaptation.replace('-', '_')}"


def check_law(im, law: str, adaptation: str) -> None:
    """Refuse (MechanismCodegenError, ``field: reason``) what cannot be generated."""
    if law not in THETA_LAWS:
        raise MechanismCodegenError(f"--law: {law!r} is not a θ-space law (choose from: {', '.join(THETA_LAWS)})")
    if adaptation not in THETA_LAWS[law]:
        raise MechanismCodegenError(f"--adaptation: {adaptation!r} is not available with {law} "
                                    f"(choose from: {', '.join(THETA_LAWS[law])})")
    for i, k in enumerate(im.mech.constraints):
        if k.kind != "crank":
            raise MechanismCodegenError(f"constraints[{i}] ({k.name}): a {k.kind}; the generated θ-space C "
                                        "supports cranks only (contour force specification is not generated)")
    if law == "theta-adaptive" and im.base["rank"] == 0:
        raise MechanismCodegenError("parameters: the mechanism has no unknown parameter to adapt; "
                                    "use --law theta-computed-torque")


def sizes(im) -> dict:
    return {"N": sum(t.model.n for t in im.terms), "N1": im.n1, "M": max(im.base["rank"], 1),
            "NP": int(im.pi.numel()), "m": im.base["rank"]}


def _grip_function(im, j: int) -> ca.Function:
    """World (x, y) of the first grip point of coordinate j's crank, as a function of all joints q
    (the same forward kinematics as ``IntegratedModel.theta_of_q``)."""
    from roboadapt.symbolic.description import float_value
    from roboadapt.symbolic.mechanism import robot_point_function, _rot2

    mech = im.mech
    k = mech.constraints[mech.coordinates[j].constraint]
    g = k.grips[0]
    pr = mech.robots[g.robot]
    f = robot_point_function(pr.robot, g.body, g.point)
    offs = np.cumsum([0] + [t.model.n for t in im.terms])
    q = ca.SX.sym("q", int(offs[-1]))
    p = f(q[int(offs[g.robot]):int(offs[g.robot + 1])])[0]
    t = np.array([float_value(x, mech.constant_values) for x in pr.xyz[:2]])
    R = _rot2(float_value(pr.yaw, mech.constant_values))
    pw = ca.mtimes(ca.DM(R), p) + ca.DM(t)
    return ca.Function(f"{mech.name}_grip{j}", [q], [ca.densify(pw)], ["q"], ["p"])


def kernel_functions(im) -> dict[str, ca.Function]:
    """Name -> dense CasADi Function (``<mech>_<name>``) of every kernel the controllers call."""
    out = {f"grip{j}": _grip_function(im, j) for j in range(im.n1)}
    for k in KERNELS:
        if k in ADAPTED_KERNELS and im.base["rank"] == 0:
            continue
        f = im.function(k)
        outs = [ca.densify(o) for o in f.call(f.sx_in())]
        out[k] = ca.Function(f"{im.mech.name}_{k}", f.sx_in(), outs, f.name_in(), f.name_out())
    return out


def kernel_sources(im, functions) -> dict[str, str]:
    name = f"{im.mech.name}_kernels"
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True, "casadi_real": "double",
                                            "casadi_int": "long", "prefix": f"{name}_", "verbose": False})
        for f in functions.values():
            cg.add(f)
        cg.generate(tmp + "/")
        c_code = Path(tmp, f"{name}.c").read_text()
        h_code = Path(tmp, f"{name}.h").read_text()
    return {f"{name}.c": _silence_unused(c_code), f"{name}.h": h_code}


def _f(x: float) -> str:
    """A double literal that round-trips exactly."""
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "(-HUGE_VAL)"
    return repr(float(x)) if "e" in repr(float(x)) or "." in repr(float(x)) else repr(float(x)) + ".0"


def _config_c(sz: dict) -> str:
    lines = []
    for ctype, name, length, comment in CONFIG_FIELDS:
        dim = "" if length is None else "[" + _length(length, sz) + "]"
        lines.append(f"  {ctype} {name}{dim};".ljust(34) + f" /* {comment} */")
    return "\n".join(lines)


def _length(expr: str, sz: dict) -> str:
    return {"N1*N1": str(sz["N1"] ** 2), "M*M": str(sz["M"] ** 2), "NP": str(sz["NP"]), "N": str(sz["N"]),
            "N1": str(sz["N1"]), "M": str(sz["M"])}[expr]


def length_of(expr: str, sz: dict) -> int:
    return int(_length(expr, sz))


def _enums(PU: str) -> str:
    lines = ["typedef enum {"]
    lines += [f"  {PU}_{n} = {v}, /* {m} */" for n, v, m in STEP_CODES]
    lines.append(f"}} {PU.lower()}_status;")
    lines.append("")
    lines.append("typedef enum {")
    lines += [f"  {PU}_{n} = {v}, /* {fld + ': ' if fld else ''}{r} */" for n, v, fld, r in INIT_CODES]
    lines.append(f"}} {PU.lower()}_init_code;")
    return "\n".join(lines)


_HEADER = r"""/* @P@.h
 * θ-space controller `@LAW@` (adaptation `@ADAPT@`) of the mechanism `@MECH@`
 * (thesis §8.2–8.3): N = @N@ joints, N1 = @N1@ coordinate(s) θ, M = @MM@ adapted base
 * parameter(s) (@AEXPR@), NP = @NP@ standard parameters π.  Generated by roboadapt; do not edit.
 *
 * API.  All state lives in the caller-owned struct @P@_state; nothing is allocated, nothing
 * global is written, no I/O.  Matrices in @P@_config are row-major.
 *   @P@_init(&st, &cfg, a0)  validate and copy cfg; â = a0 (NULL: the document's nominal
 *                            base parameters).  Returns @PU@_INIT_OK or a negative code below
 *                            (the field it names); on refusal the state is zeroed.
 *   @P@_reset(&st, a0)       restart with the accepted cfg: no previous sample (θ unwrapped
 *                            from the middle of its range, Newton seeded by the measured q),
 *                            held torque zero; â = a0, or the current â if a0 is NULL.
 *   @P@_step(&st, q, qd, th_d, thd_d, thdd_d, tau)
 *                            one sample: q, qd (N) measured joints; θ_d, θ̇_d, θ̈_d (N1);
 *                            writes tau (N).  >= 0: this sample's torque, state advanced.
 *                            < 0: rejected, tau = the last good torque (zero before the first),
 *                            â and the previous-sample memory exactly as before the call.
 *   @P@_estimates(&st) â (M)   @P@_theta(&st) θ (N1)   @P@_theta_dot(&st) θ̇ (N1)
 *   @P@_motion_input(&st) F (N1)   @P@_Z(&st) Z (N×N1, row-major)   @P@_s(&st) s (N1)
 *   @P@_q_model(&st) the q the model was evaluated at (projected or measured, N)
 *   @P@_prediction_error(&st) e = Wâ − y (N1; composite-cg, else zeros)
 *   @P@_newton_iterations(&st)  iterations of the last projection
 *   (the accessors show the last accepted sample.)
 *
 * Config fields read by this law (the others are ignored): @FIELDS@.
 *
 * Per sample (see docs/mechanism-c.md):
 *   1. θ_j = atan2 of crank j's first grip point about its pivot, unwrapped to the branch
 *      nearest the previous θ_j (first sample: the middle of the declared range).
 *   2. project = 1: Newton q ← q − Φ_q⁻¹Φ(q, θ) from the previous sample's q (first sample:
 *      the measured q), at most newton_max_iter steps, converged when ‖Φ‖∞ <= newton_tol.
 *   3. Z = ∂q/∂θ from Φ_q Z = −Φ_θ (implicit-function theorem, eq. 8-2; LU with partial
 *      pivoting, ERR_SINGULAR when a pivot |u_kk| < singular_tol·max|Φ_q|);
 *      θ̇ = (ZᵀZ)⁻¹Zᵀq̇.
 *   4. Motion input F, θ̃ = θ − θ_d:
 *        theta-computed-torque (eq. 8-7, 8-17): F = M(θ)u + C_θθ̇ + g_θ + F_θ with the model π,
 *                              u = θ̈_d − K1 θ̃̇ − K2 θ̃;
 *        theta-adaptive (eq. 8-8–8-10): s = θ̃̇ + Λθ̃, θ̇_r = θ̇_d − Λθ̃, θ̈_r = θ̈_d − Λθ̃̇,
 *                              F = Y(q, θ, θ̇, θ̇_r, θ̈_r)â + τ₀ − K_d s,
 *                              gradient: â̇ = −Γ Yᵀ s_Δ (s_Δ: components |s_i| < deadzone_i zeroed);
 *                              composite-cg: â̇ = −Γ(Yᵀs_Δ + Wᵀe), e = Wâ − y, W = λ_f(Y_p − F_f[Y_p])
 *                              + F_f[Y_b], y = F_f[F] − (λ_f(p0 − F_f[p0]) + F_f[b0]), F_f = λ_f/(p + λ_f),
 *                              from F = d/dt(Mθ̇) − C_θᵀθ̇ + g_θ + F_θ (Ṁ = C_θ + C_θᵀ).
 *   5. τ = Q⁻¹Z[ZᵀQ⁻¹Z]⁻¹F, Q = diag(1/c_i²) (eq. 8-12): the τ of least Σ(τ_i/c_i)² with Zᵀτ = F.
 *   Discretization: τ of sample k uses â_k; â_{k+1} = â_k + dt·â̇_k (forward Euler); with
 *   use_bounds, a component on a bound whose rate points outward is frozen, then â is clipped.
 *   composite-cg: the stiff −ΓWᵀWã term implicitly, Δâ = −dt(Γ⁻¹ + dt WᵀW)⁻¹(Yᵀs_Δ + Wᵀe);
 *   F_f[F] of the held F exact for the hold (x ← αx + (1−α)F, α = e^{−λ_f dt}); F_f[Y_p],
 *   F_f[Y_b], F_f[p0], F_f[b0] exact for a first-order hold; F_f[Y_p], F_f[p0] start at their
 *   first samples, F_f[Y_b], F_f[b0], F_f[F] at zero (W(0) = 0, y(0) = 0).
 *   Compile without -ffast-math (the checks use isfinite()).
 */
#ifndef @PU@_H
#define @PU@_H

#ifdef __cplusplus
extern "C" {
#endif

#define @PU@_N @N@
#define @PU@_N1 @N1@
#define @PU@_M @MM@
#define @PU@_NP @NP@

@ENUMS@

typedef struct {
@CONFIG@
} @P@_config;

typedef struct {
  @P@_config cfg;
  double a[@MM@];
  double tau[@N@];
  double q[@N@];
  double theta[@N1@];
  double thd[@N1@];
  double F[@N1@];
  double Z[@NZ@];
  double s[@N1@];
  double theta_prev[@N1@];
  double q_prev[@N@];
  double Ginv[@MM2@];        /* Γ⁻¹ (composite-cg) */
  double fYp[@NY@], fYb[@NY@], pYp[@NY@], pYb[@NY@];
  double fp0[@N1@], fb0[@N1@], pp0[@N1@], pb0[@N1@], fF[@N1@], e[@N1@];
  int have_prev;
  int newton_iters;
  int steps;           /* 0 before the first accepted sample, then 1 (saturating: no overflow) */
  const double *arg[@SZA@];
  double *res[@SZR@];
  long iw[@SZIW@];
  double w[@SZW@];
} @P@_state;

int @P@_init(@P@_state *st, const @P@_config *cfg, const double *a0);
int @P@_reset(@P@_state *st, const double *a0);
int @P@_step(@P@_state *st, const double *q, const double *qd, const double *th_d,
             const double *thd_d, const double *thdd_d, double *tau);
const double *@P@_estimates(const @P@_state *st);
const double *@P@_theta(const @P@_state *st);
const double *@P@_theta_dot(const @P@_state *st);
const double *@P@_motion_input(const @P@_state *st);
const double *@P@_Z(const @P@_state *st);
const double *@P@_s(const @P@_state *st);
const double *@P@_q_model(const @P@_state *st);
const double *@P@_prediction_error(const @P@_state *st);
int @P@_newton_iterations(const @P@_state *st);
int @P@_n(void);
int @P@_n1(void);
int @P@_m(void);
int @P@_np(void);
unsigned long @P@_config_size(void);
unsigned long @P@_state_size(void);

#ifdef __cplusplus
}
#endif
#endif
"""

_SOURCE = r"""/* @P@.c — θ-space controller of @MECH@ (see @P@.h).  Generated by roboadapt; do not edit. */
#include <math.h>
#include <string.h>
#include "@P@.h"
#include "@MECH@_kernels.h"

#define N @N@
#define N1 @N1@
#define MM @MM@
#define NP @NP@
#define SZA @SZA@
#define SZR @SZR@

typedef int (*kernel_fn)(const double **arg, double **res, long *iw, double *w, int mem);

static const double A_NOMINAL[MM] = {@ANOM@};
static const double PIVOT_X[N1] = {@PX@};
static const double PIVOT_Y[N1] = {@PY@};
static const double THETA_MID[N1] = {@MID@};
static const double TWO_PI = 6.283185307179586;

/* call a CasADi kernel with up to 5 inputs and 2 outputs; 0 on success */
static int kcall(@P@_state *st, kernel_fn f, const double *a0, const double *a1, const double *a2,
                 const double *a3, const double *a4, double *r0, double *r1)
{
  int i;
  for (i = 0; i < SZA; ++i) st->arg[i] = 0;
  for (i = 0; i < SZR; ++i) st->res[i] = 0;
  st->arg[0] = a0;
  st->arg[1] = a1;
  st->arg[2] = a2;
  st->arg[3] = a3;
  st->arg[4] = a4;
  st->res[0] = r0;
  st->res[1] = r1;
  return f(st->arg, st->res, st->iw, st->w, 0);
}

static int all_finite(const double *x, int k)
{
  int i;
  for (i = 0; i < k; ++i) if (!isfinite(x[i])) return 0;
  return 1;
}

/* Cholesky (lower, in place) of an n×n row-major SPD matrix; 0 or -1 */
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

/* x = A⁻¹b for SPD A (overwritten by its factor); 0 or -1 */
static int spd_solve(int n, double *A, const double *b, double *x)
{
  if (cholesky(n, A) != 0) return -1;
  chol_solve(n, A, b, x);
  return 0;
}

/* a gain is symmetric (|A_ij − A_ji| <= @SYM@·max|A|) and positive definite (Cholesky) */
static int spd_gain(int n, const double *A)
{
  double L[@GMAX@], amax = 0.0;
  int i, j;
  for (i = 0; i < n * n; ++i) if (fabs(A[i]) > amax) amax = fabs(A[i]);
  for (i = 0; i < n; ++i)
    for (j = 0; j < n; ++j) {
      if (fabs(A[i * n + j] - A[j * n + i]) > @SYM@ * amax) return 0;
      L[i * n + j] = 0.5 * (A[i * n + j] + A[j * n + i]);
    }
  return cholesky(n, L) == 0;
}

/* LU with partial pivoting of the N×N row-major A in place (PA = LU); -1 when a pivot
   |u_kk| < tol·max|A| (or A is zero / non-finite) */
static int lu_factor(double *A, int *perm, double tol)
{
  double amax = 0.0;
  int i, j, k;
  for (i = 0; i < N * N; ++i) {
    if (!isfinite(A[i])) return -1;
    if (fabs(A[i]) > amax) amax = fabs(A[i]);
  }
  if (!(amax > 0.0)) return -1;
  for (i = 0; i < N; ++i) perm[i] = i;
  for (k = 0; k < N; ++k) {
    int p = k;
    for (i = k + 1; i < N; ++i) if (fabs(A[i * N + k]) > fabs(A[p * N + k])) p = i;
    if (fabs(A[p * N + k]) < tol * amax) return -1;
    if (p != k) {
      int t = perm[k];
      perm[k] = perm[p];
      perm[p] = t;
      for (j = 0; j < N; ++j) {
        double v = A[k * N + j];
        A[k * N + j] = A[p * N + j];
        A[p * N + j] = v;
      }
    }
    for (i = k + 1; i < N; ++i) {
      double l = A[i * N + k] / A[k * N + k];
      A[i * N + k] = l;
      for (j = k + 1; j < N; ++j) A[i * N + j] -= l * A[k * N + j];
    }
  }
  return 0;
}

/* x = A⁻¹b with the factors of lu_factor */
static void lu_solve(const double *LU, const int *perm, const double *b, double *x)
{
  int i, k;
  for (i = 0; i < N; ++i) {
    double v = b[perm[i]];
    for (k = 0; k < i; ++k) v -= LU[i * N + k] * x[k];
    x[i] = v;
  }
  for (i = N - 1; i >= 0; --i) {
    double v = x[i];
    for (k = i + 1; k < N; ++k) v -= LU[i * N + k] * x[k];
    x[i] = v / LU[i * N + i];
  }
}

/* the kernels' Φ_q (column-major) as a row-major N×N matrix */
static void phi_q_rowmajor(const double *cm, double *rm)
{
  int i, j;
  for (i = 0; i < N; ++i)
    for (j = 0; j < N; ++j) rm[i * N + j] = cm[i + N * j];
}

static double max_abs(const double *x, int k)
{
  double m = 0.0;
  int i;
  for (i = 0; i < k; ++i) {
    if (!isfinite(x[i])) return HUGE_VAL;
    if (fabs(x[i]) > m) m = fabs(x[i]);
  }
  return m;
}

@GRIPFN@
/* step 1: θ from the grip points (unwrapped towards `guess`) */
static int measure_theta(@P@_state *st, const double *q, const double *guess, double *th)
{
  double p[2];
  int j;
  for (j = 0; j < N1; ++j) {
    double a;
    if (grip(st, j, q, p) != 0) return -1;
    a = atan2(p[1] - PIVOT_Y[j], p[0] - PIVOT_X[j]);
    th[j] = a + TWO_PI * floor((guess[j] - a) / TWO_PI + 0.5);
  }
  return all_finite(th, N1) ? 0 : -1;
}

/* step 2: Newton on Φ(q, θ) = 0 in q (θ fixed), from q (in/out) */
static int project(@P@_state *st, const double *th, double *q, int *iters)
{
  double phi[N], Pq[N * N], Pt[N * N1], A[N * N], dq[N];
  int perm[N], k, i;
  for (k = 0; k < st->cfg.newton_max_iter; ++k) {
    if (kcall(st, @MECH@_closure, q, th, 0, 0, 0, phi, 0) != 0) return -1;
    if (!all_finite(phi, N)) return -1;
    if (max_abs(phi, N) <= st->cfg.newton_tol) {
      *iters = k;
      return 0;
    }
    if (kcall(st, @MECH@_closure_jac, q, th, 0, 0, 0, Pq, Pt) != 0) return -1;
    phi_q_rowmajor(Pq, A);
    if (lu_factor(A, perm, st->cfg.singular_tol) != 0) return -1;
    lu_solve(A, perm, phi, dq);
    for (i = 0; i < N; ++i) q[i] -= dq[i];
  }
  *iters = k;
  if (kcall(st, @MECH@_closure, q, th, 0, 0, 0, phi, 0) != 0) return -1;
  return (all_finite(phi, N) && max_abs(phi, N) <= st->cfg.newton_tol) ? 0 : -1;
}

static int reject(@P@_state *st, double *tau, int code)
{
  memcpy(tau, st->tau, sizeof st->tau);
  return code;
}

int @P@_init(@P@_state *st, const @P@_config *cfg, const double *a0)
{
  const @P@_config *c = cfg;
  int i, code = @PU@_INIT_OK;
  if (!st || !cfg) return @PU@_EINIT_NONFINITE;
  memset(st, 0, sizeof *st);
  if (!isfinite(c->dt) || !(c->dt > 0.0)) code = @PU@_EINIT_DT;
  else if (!all_finite(c->Lambda, N1 * N1) || !all_finite(c->Kd, N1 * N1) || !all_finite(c->Gamma, MM * MM) ||
           !all_finite(c->K1, N1 * N1) || !all_finite(c->K2, N1 * N1) || !all_finite(c->pi, NP) ||
           !all_finite(c->c, N) || !all_finite(c->deadzone, N1) || !isfinite(c->newton_tol) ||
           !isfinite(c->lambda_f) ||
           !isfinite(c->singular_tol) || (a0 && !all_finite(a0, MM)))
    code = @PU@_EINIT_NONFINITE;
  else {
    for (i = 0; i < MM; ++i) if (isnan(c->a_min[i]) || isnan(c->a_max[i])) code = @PU@_EINIT_NONFINITE;
  }
  if (code == @PU@_INIT_OK) {
@CHECKS@
    for (i = 0; i < N && code == @PU@_INIT_OK; ++i) if (!(c->c[i] > 0.0)) code = @PU@_EINIT_WEIGHTS;
    if (code == @PU@_INIT_OK && (c->project != 0 && c->project != 1)) code = @PU@_EINIT_FLAG;
    if (code == @PU@_INIT_OK && c->project == 1 && (c->newton_max_iter < 1 || c->newton_max_iter > 1000))
      code = @PU@_EINIT_NEWTON_ITER;
    if (code == @PU@_INIT_OK && c->project == 1 && !(c->newton_tol > 0.0)) code = @PU@_EINIT_NEWTON_TOL;
    if (code == @PU@_INIT_OK && !(c->singular_tol > 0.0 && c->singular_tol < 1.0)) code = @PU@_EINIT_SINGULAR_TOL;
  }
  if (code != @PU@_INIT_OK) {
    memset(st, 0, sizeof *st);
    return code;
  }
  st->cfg = *cfg;
@GINV@
  return @P@_reset(st, a0 ? a0 : A_NOMINAL);
}

int @P@_reset(@P@_state *st, const double *a0)
{
  if (!st) return @PU@_EINIT_NONFINITE;
  if (a0) {
    if (!all_finite(a0, MM)) return @PU@_EINIT_NONFINITE;
    memcpy(st->a, a0, sizeof st->a);
  }
  memset(st->tau, 0, sizeof st->tau);
  memset(st->theta_prev, 0, sizeof st->theta_prev);
  memset(st->q_prev, 0, sizeof st->q_prev);
  st->have_prev = 0;
  st->newton_iters = 0;
  memset(st->fF, 0, sizeof st->fF);
  memset(st->e, 0, sizeof st->e);
  st->steps = 0;
  return @PU@_INIT_OK;
}

int @P@_step(@P@_state *st, const double *q, const double *qd, const double *th_d,
             const double *thd_d, const double *thdd_d, double *tau)
{
  double qm[N], th[N1], Pq[N * N], Pt[N * N1], LU[N * N], Z[N * N1], G[N1 * N1], b[N1], thd[N1];
  double F[N1], s[N1], a_new[MM], t_new[N], col[N], x[N1], zc[N];
  int perm[N], i, j, k, iters = 0, status = @PU@_OK;
@DECL@
  if (!all_finite(q, N) || !all_finite(qd, N) || !all_finite(th_d, N1) || !all_finite(thd_d, N1) ||
      !all_finite(thdd_d, N1))
    return reject(st, tau, @PU@_ERR_INPUT);
  /* 1. θ */
  if (measure_theta(st, q, st->have_prev ? st->theta_prev : THETA_MID, th) != 0)
    return reject(st, tau, @PU@_ERR_OUTPUT);
  /* 2. projection onto the closure */
  memcpy(qm, st->cfg.project && st->have_prev ? st->q_prev : q, sizeof qm);
  if (st->cfg.project && project(st, th, qm, &iters) != 0) return reject(st, tau, @PU@_ERR_NEWTON);
  if (!st->cfg.project) memcpy(qm, q, sizeof qm);
  /* 3. Z by the implicit-function theorem */
  if (kcall(st, @MECH@_closure_jac, qm, th, 0, 0, 0, Pq, Pt) != 0) return reject(st, tau, @PU@_ERR_OUTPUT);
  phi_q_rowmajor(Pq, LU);
  if (lu_factor(LU, perm, st->cfg.singular_tol) != 0) return reject(st, tau, @PU@_ERR_SINGULAR);
  for (j = 0; j < N1; ++j) {
    for (i = 0; i < N; ++i) col[i] = -Pt[i + N * j];
    lu_solve(LU, perm, col, zc);
    for (i = 0; i < N; ++i) Z[i * N1 + j] = zc[i];
  }
  if (!all_finite(Z, N * N1)) return reject(st, tau, @PU@_ERR_OUTPUT);
  for (i = 0; i < N1; ++i) {
    double v = 0.0;
    for (k = 0; k < N; ++k) v += Z[k * N1 + i] * qd[k];
    b[i] = v;
    for (j = 0; j < N1; ++j) {
      double g = 0.0;
      for (k = 0; k < N; ++k) g += Z[k * N1 + i] * Z[k * N1 + j];
      G[i * N1 + j] = g;
    }
  }
  if (spd_solve(N1, G, b, thd) != 0) return reject(st, tau, @PU@_ERR_SINGULAR);
  /* 4. motion input */
  memcpy(a_new, st->a, sizeof a_new);
@LAW@
  /* 5. resolution τ = Q⁻¹Z[ZᵀQ⁻¹Z]⁻¹F */
  for (i = 0; i < N1; ++i)
    for (j = 0; j < N1; ++j) {
      double g = 0.0;
      for (k = 0; k < N; ++k) g += Z[k * N1 + i] * st->cfg.c[k] * st->cfg.c[k] * Z[k * N1 + j];
      G[i * N1 + j] = g;
    }
  if (!all_finite(F, N1)) return reject(st, tau, @PU@_ERR_OUTPUT);
  if (spd_solve(N1, G, F, x) != 0) return reject(st, tau, @PU@_ERR_SINGULAR);
  for (k = 0; k < N; ++k) {
    double v = 0.0;
    for (j = 0; j < N1; ++j) v += Z[k * N1 + j] * x[j];
    t_new[k] = st->cfg.c[k] * st->cfg.c[k] * v;
  }
  if (!all_finite(t_new, N) || !all_finite(a_new, MM)) return reject(st, tau, @PU@_ERR_OUTPUT);
  /* commit */
  memcpy(st->tau, t_new, sizeof st->tau);
  memcpy(st->a, a_new, sizeof st->a);
  memcpy(st->q, qm, sizeof st->q);
  memcpy(st->q_prev, qm, sizeof st->q_prev);
  memcpy(st->theta, th, sizeof st->theta);
  memcpy(st->theta_prev, th, sizeof st->theta_prev);
  memcpy(st->thd, thd, sizeof st->thd);
  memcpy(st->F, F, sizeof st->F);
  memcpy(st->Z, Z, sizeof st->Z);
  memcpy(st->s, s, sizeof st->s);
@COMMIT@
  st->newton_iters = iters;
  st->have_prev = 1;
  st->steps = 1;
  memcpy(tau, t_new, sizeof t_new);
  return status;
}

const double *@P@_estimates(const @P@_state *st) { return st->a; }
const double *@P@_theta(const @P@_state *st) { return st->theta; }
const double *@P@_theta_dot(const @P@_state *st) { return st->thd; }
const double *@P@_motion_input(const @P@_state *st) { return st->F; }
const double *@P@_Z(const @P@_state *st) { return st->Z; }
const double *@P@_s(const @P@_state *st) { return st->s; }
const double *@P@_q_model(const @P@_state *st) { return st->q; }
const double *@P@_prediction_error(const @P@_state *st) { return st->e; }
int @P@_newton_iterations(const @P@_state *st) { return st->newton_iters; }
int @P@_n(void) { return N; }
int @P@_n1(void) { return N1; }
int @P@_m(void) { return @M@; }
int @P@_np(void) { return NP; }
unsigned long @P@_config_size(void) { return (unsigned long)sizeof(@P@_config); }
unsigned long @P@_state_size(void) { return (unsigned long)sizeof(@P@_state); }
"""

_LAW_CT = r"""  {
    /* computed torque in θ (eq. 8-7; eq. 8-17 for one coordinate): F = M u + C_θθ̇ + g_θ + F_θ */
    double Mm[N1 * N1], Cm[N1 * N1], g[N1], Ff[N1], u[N1];
    for (i = 0; i < N1; ++i) {
      double v = thdd_d[i];
      for (j = 0; j < N1; ++j)
        v -= st->cfg.K1[i * N1 + j] * (thd[j] - thd_d[j]) + st->cfg.K2[i * N1 + j] * (th[j] - th_d[j]);
      u[i] = v;
      s[i] = 0.0;
    }
    if (kcall(st, @MECH@_M, qm, th, st->cfg.pi, 0, 0, Mm, 0) != 0 ||
        kcall(st, @MECH@_C, qm, th, thd, st->cfg.pi, 0, Cm, 0) != 0 ||
        kcall(st, @MECH@_g, qm, th, st->cfg.pi, 0, 0, g, 0) != 0 ||
        kcall(st, @MECH@_Ffr, qm, th, thd, st->cfg.pi, 0, Ff, 0) != 0)
      return reject(st, tau, @PU@_ERR_OUTPUT);
    for (i = 0; i < N1; ++i) {
      double v = g[i] + Ff[i];
      for (j = 0; j < N1; ++j) v += Mm[i + N1 * j] * u[j] + Cm[i + N1 * j] * thd[j];
      F[i] = v;
    }
  }
"""

_LAW_AD = r"""  {
    /* adaptive control in θ (eq. 8-8–8-10): F = Y â + τ₀ − K_d s */
    double thdr[N1], thddr[N1], Y[N1 * MM], t0[N1];
    for (i = 0; i < N1; ++i) {
      double v = 0.0, w = 0.0;
      for (j = 0; j < N1; ++j) {
        v += st->cfg.Lambda[i * N1 + j] * (th[j] - th_d[j]);
        w += st->cfg.Lambda[i * N1 + j] * (thd[j] - thd_d[j]);
      }
      thdr[i] = thd_d[i] - v;
      thddr[i] = thdd_d[i] - w;
      s[i] = (thd[i] - thd_d[i]) + v;
    }
    if (kcall(st, @MECH@_Y, qm, th, thd, thdr, thddr, Y, t0) != 0) return reject(st, tau, @PU@_ERR_OUTPUT);
    for (i = 0; i < N1; ++i) {
      double v = t0[i];
      for (j = 0; j < @M@; ++j) v += Y[i + N1 * j] * st->a[j];
      for (j = 0; j < N1; ++j) v -= st->cfg.Kd[i * N1 + j] * s[j];
      F[i] = v;
    }
@ADAPT@
  }
"""

_RATE_GRADIENT = r"""      /* gradient: â̇ = −Γ Yᵀ s_Δ (eq. 8-10) */
      for (j = 0; j < MM; ++j) {
        double v = 0.0;
        for (k = 0; k < MM; ++k) v -= st->cfg.Gamma[j * MM + k] * ys[k];
        ad[j] = v;
      }
"""

_RATE_COMPOSITE = r"""      /* composite-cg: â̇ = −Γ(Yᵀs_Δ + Wᵀe), the WᵀW term implicit (backward Euler) */
      {
        double Yp[N1 * MM], Yb[N1 * MM], p0[N1], b0[N1], W[N1 * MM], yv[N1], A[MM * MM], drive[MM], x[MM];
        const double lf = st->cfg.lambda_f, dt = st->cfg.dt;
        const double al = exp(-lf * dt), bn = 1.0 - (1.0 - al) / (lf * dt), bp = (1.0 - al) / (lf * dt) - al;
        if (kcall(st, @MECH@_Yp, qm, th, thd, 0, 0, Yp, p0) != 0 ||
            kcall(st, @MECH@_Yb, qm, th, thd, 0, 0, Yb, b0) != 0)
          return reject(st, tau, @PU@_ERR_OUTPUT);
        for (i = 0; i < N1 * MM; ++i) {
          n_fYp[i] = st->steps == 0 ? Yp[i] : al * st->fYp[i] + bn * Yp[i] + bp * st->pYp[i];
          n_fYb[i] = st->steps == 0 ? 0.0 : al * st->fYb[i] + bn * Yb[i] + bp * st->pYb[i];
          W[i] = lf * (Yp[i] - n_fYp[i]) + n_fYb[i];
          n_pYp[i] = Yp[i];
          n_pYb[i] = Yb[i];
        }
        for (i = 0; i < N1; ++i) {
          double v = 0.0;
          n_fp0[i] = st->steps == 0 ? p0[i] : al * st->fp0[i] + bn * p0[i] + bp * st->pp0[i];
          n_fb0[i] = st->steps == 0 ? 0.0 : al * st->fb0[i] + bn * b0[i] + bp * st->pb0[i];
          n_pp0[i] = p0[i];
          n_pb0[i] = b0[i];
          yv[i] = st->fF[i] - (lf * (p0[i] - n_fp0[i]) + n_fb0[i]);
          for (j = 0; j < @M@; ++j) v += W[i + N1 * j] * st->a[j];
          n_e[i] = v - yv[i];
          n_fF[i] = al * st->fF[i] + (1.0 - al) * F[i];
        }
        for (j = 0; j < MM; ++j) {
          double v = ys[j];
          for (i = 0; i < N1; ++i) v += W[i + N1 * j] * n_e[i];
          drive[j] = v;
          for (k = 0; k < MM; ++k) {
            double w = 0.0;
            for (i = 0; i < N1; ++i) w += W[i + N1 * j] * W[i + N1 * k];
            A[j * MM + k] = st->Ginv[j * MM + k] + dt * w;
          }
        }
        if (spd_solve(MM, A, drive, x) != 0) return reject(st, tau, @PU@_ERR_OUTPUT);
        for (j = 0; j < MM; ++j) ad[j] = -x[j];
      }
"""

_DECL_COMPOSITE = """  double n_fYp[N1 * MM], n_fYb[N1 * MM], n_pYp[N1 * MM], n_pYb[N1 * MM];
  double n_fp0[N1], n_fb0[N1], n_pp0[N1], n_pb0[N1], n_fF[N1], n_e[N1];"""

_COMMIT_COMPOSITE = """  memcpy(st->fYp, n_fYp, sizeof n_fYp);
  memcpy(st->fYb, n_fYb, sizeof n_fYb);
  memcpy(st->pYp, n_pYp, sizeof n_pYp);
  memcpy(st->pYb, n_pYb, sizeof n_pYb);
  memcpy(st->fp0, n_fp0, sizeof n_fp0);
  memcpy(st->fb0, n_fb0, sizeof n_fb0);
  memcpy(st->pp0, n_pp0, sizeof n_pp0);
  memcpy(st->pb0, n_pb0, sizeof n_pb0);
  memcpy(st->fF, n_fF, sizeof n_fF);
  memcpy(st->e, n_e, sizeof n_e);"""

_GINV = """  {
    /* Γ⁻¹ by Cholesky (Γ was checked SPD above) */
    double L[MM * MM], col[MM], x[MM];
    int i, j;
    for (i = 0; i < MM * MM; ++i) L[i] = 0.5 * (cfg->Gamma[i] + cfg->Gamma[(i % MM) * MM + i / MM]);
    if (cholesky(MM, L) != 0) {
      memset(st, 0, sizeof *st);
      return @PU@_EINIT_GAMMA;
    }
    for (j = 0; j < MM; ++j) {
      for (i = 0; i < MM; ++i) col[i] = (i == j) ? 1.0 : 0.0;
      chol_solve(MM, L, col, x);
      for (i = 0; i < MM; ++i) st->Ginv[i * MM + j] = x[i];
    }
  }"""

_ADAPT = r"""    {
      /* adaptation with the dead zone and the bounds; forward Euler */
      double sd[N1], ys[MM], ad[MM];
      for (i = 0; i < N1; ++i) sd[i] = fabs(s[i]) < st->cfg.deadzone[i] ? 0.0 : s[i];
      for (j = 0; j < MM; ++j) {
        double v = 0.0;
        for (i = 0; i < N1; ++i) v += Y[i + N1 * j] * sd[i];
        ys[j] = v;
      }
@RATE@
      for (j = 0; j < MM; ++j) {
        if (st->cfg.use_bounds) {
          double lo = st->cfg.a_min[j], hi = st->cfg.a_max[j];
          if ((st->a[j] >= hi && ad[j] > 0.0) || (st->a[j] <= lo && ad[j] < 0.0)) ad[j] = 0.0;
          a_new[j] = st->a[j] + st->cfg.dt * ad[j];
          if (a_new[j] < lo) a_new[j] = lo;
          if (a_new[j] > hi) a_new[j] = hi;
          if (a_new[j] <= lo || a_new[j] >= hi) status = @PU@_AT_BOUND;
        } else {
          a_new[j] = st->a[j] + st->cfg.dt * ad[j];
        }
      }
    }
"""


def _init_checks(law: str, adaptation: str) -> str:
    out = []

    def gain(field, n, code):
        out.append(f"    if (code == @PU@_INIT_OK && !spd_gain({n}, c->{field})) code = @PU@_{code};")
    if law == "theta-adaptive":
        gain("Lambda", "N1", "EINIT_LAMBDA")
        gain("Kd", "N1", "EINIT_KD")
        if adaptation != "none":
            gain("Gamma", "MM", "EINIT_GAMMA")
            if adaptation == "composite-cg":
                out.append("    if (code == @PU@_INIT_OK && !(c->lambda_f > 0.0)) code = @PU@_EINIT_LAMBDA_F;")
            out.append("    for (i = 0; i < N1 && code == @PU@_INIT_OK; ++i) "
                       "if (c->deadzone[i] < 0.0) code = @PU@_EINIT_DEADZONE;")
            out.append("    if (code == @PU@_INIT_OK && c->use_bounds != 0 && c->use_bounds != 1) code = @PU@_EINIT_FLAG;")
            out.append("    for (i = 0; i < MM && code == @PU@_INIT_OK; ++i) "
                       "if (c->use_bounds && c->a_min[i] > c->a_max[i]) code = @PU@_EINIT_BOUNDS;")
    else:
        gain("K1", "N1", "EINIT_K1")
        gain("K2", "N1", "EINIT_K2")
    return "\n".join(out)


def fields_read(law: str, adaptation: str) -> list[str]:
    used = {"dt", "c", "project", "newton_max_iter", "newton_tol", "singular_tol"}
    if law == "theta-adaptive":
        used |= {"Lambda", "Kd"}
        if adaptation != "none":
            used |= {"Gamma", "deadzone", "use_bounds", "a_min", "a_max"}
        if adaptation == "composite-cg":
            used |= {"lambda_f"}
    else:
        used |= {"K1", "K2", "pi"}
    return [f[1] for f in CONFIG_FIELDS if f[1] in used]


def controller_sources(im, law: str, adaptation: str, work: dict) -> dict[str, str]:
    """``<P>.c`` and ``<P>.h`` of one θ-space law."""
    check_law(im, law, adaptation)
    mech = im.mech
    sz = sizes(im)
    P = c_prefix(mech.name, law, adaptation)
    PU = P.upper()
    px, py, mid = [], [], []
    from roboadapt.symbolic.description import float_value
    for co in mech.coordinates:
        k = mech.constraints[co.constraint]
        px.append(float_value(k.pivot[0], mech.constant_values))
        py.append(float_value(k.pivot[1], mech.constant_values))
        mid.append(0.5 * (co.range[0] + co.range[1]))
    anom = list(np.asarray(im.base["nominal"], float)) if sz["m"] else [0.0]
    composite = adaptation == "composite-cg"
    if law == "theta-adaptive":
        rate = _RATE_COMPOSITE if composite else _RATE_GRADIENT
        body = _LAW_AD.replace("@ADAPT@", "" if adaptation == "none" else _ADAPT.replace("@RATE@", rate))
    else:
        body = _LAW_CT
    grip_fn = ("/* world position of coordinate j's first grip point */\n"
               f"static int grip({P}_state *st, int j, const double *q, double *p)\n{{\n  switch (j) {{\n"
               + "".join(f"  case {j}: return kcall(st, {mech.name}_grip{j}, q, 0, 0, 0, 0, p, 0);\n"
                         for j in range(sz["N1"]))
               + "  default: return -1;\n  }\n}\n")
    reps = {
        "@LAW@": body, "@CHECKS@": _init_checks(law, adaptation),
        "@ANOM@": ", ".join(_f(v) for v in anom), "@PX@": ", ".join(map(_f, px)), "@PY@": ", ".join(map(_f, py)),
        "@MID@": ", ".join(map(_f, mid)), "@SYM@": "1e-10", "@GMAX@": str(max(sz["N1"], sz["M"]) ** 2),
        "@P@": P, "@PU@": PU, "@MECH@": mech.name, "@N@": str(sz["N"]), "@N1@": str(sz["N1"]),
        "@MM@": str(sz["M"]), "@M@": str(sz["m"]), "@MM2@": str(sz["M"] ** 2), "@NY@": str(sz["N1"] * sz["M"]), "@NP@": str(sz["NP"]), "@NZ@": str(sz["N"] * sz["N1"]),
        "@SZA@": str(max(work["arg"], 5)), "@SZR@": str(max(work["res"], 2)), "@SZIW@": str(work["iw"]),
        "@SZW@": str(work["w"]), "@LAWNAME@": law, "@ADAPT@": adaptation,
        "@AEXPR@": ", ".join(im.base["expressions"]) or "none",
        "@ENUMS@": _enums(PU), "@CONFIG@": _config_c(sz), "@FIELDS@": ", ".join(fields_read(law, adaptation)),
    }
    src = _SOURCE.replace("@GRIPFN@", grip_fn)
    src = src.replace("@LAW@", reps.pop("@LAW@")).replace("@CHECKS@", reps.pop("@CHECKS@"))
    src = (src.replace("@DECL@", _DECL_COMPOSITE if composite else "")
              .replace("@COMMIT@", _COMMIT_COMPOSITE if composite else "")
              .replace("@GINV@", _GINV if composite else ""))
    hdr = _HEADER.replace("@LAW@", law)
    for k in sorted(reps, key=len, reverse=True):
        src = src.replace(k, reps[k])
        hdr = hdr.replace(k, reps[k])
    import re
    left = re.findall(r"@[A-Z0-9]+@", src + hdr)
    if left:
        raise RuntimeError(f"unreplaced template fields {sorted(set(left))}")
    return {f"{P}.c": src, f"{P}.h": hdr}


_MAKEFILE = """# Builds lib@R@.a and lib@R@.so from every C source of this folder: a C99 compiler and libm only.
# Generated by roboadapt (θ-space controllers of the mechanism @R@; see docs/mechanism-c.md).
CC ?= cc
CFLAGS ?= @CFLAGS@
SRCS := $(sort $(wildcard *.c))
OBJS := $(SRCS:.c=.o)
HDRS := $(sort $(wildcard *.h))

all: lib@R@.a lib@R@.so

lib@R@.a: $(OBJS)
\t$(AR) rcs $@ $^

lib@R@.so: $(OBJS)
\t$(CC) -shared -o $@ $^ -lm

%.o: %.c $(HDRS)
\t$(CC) $(CFLAGS) -c $< -o $@

clean:
\trm -f $(OBJS) lib@R@.a lib@R@.so

.PHONY: all clean
"""


def work_sizes(functions) -> dict:
    return {"arg": max(f.sz_arg() for f in functions.values()), "res": max(f.sz_res() for f in functions.values()),
            "iw": max(max(f.sz_iw() for f in functions.values()), 1),
            "w": max(max(f.sz_w() for f in functions.values()), 1)}


def mechanism_sources(im, laws, cflags: str) -> dict[str, str]:
    """Every file (name -> text) of a mechanism's generated folder but the manifest."""
    laws = list(laws)
    for law, adaptation in laws:
        check_law(im, law, adaptation)
    functions = kernel_functions(im)
    files = kernel_sources(im, functions)
    work = work_sizes(functions)
    for law, adaptation in laws:
        files.update(controller_sources(im, law, adaptation, work))
    files["Makefile"] = _MAKEFILE.replace("@R@", im.mech.name).replace("@CFLAGS@", cflags)
    return files


def default_laws(im) -> list[tuple[str, str]]:
    """What ``generate --bundled`` writes for a mechanism: computed torque, and adaptive
    (gradient and composite-cg) when the mechanism has unknown parameters."""
    out = [("theta-computed-torque", "none")]
    if im.base["rank"]:
        out += [("theta-adaptive", "gradient"), ("theta-adaptive", "composite-cg")]
    return out


def write_mechanism(mech_path, laws, out_dir, progress=None, mech=None) -> list[Path]:
    """Generate a mechanism's controllers into ``out_dir`` (atomic replacement and manifest as
    :func:`roboadapt.codegen.generate.write_sources`); ``laws`` None: :func:`default_laws`;
    ``mech``: the already loaded mechanism of ``mech_path``."""
    from roboadapt.symbolic.integrated import build_integrated
    from roboadapt.symbolic.mechanism import load

    from .generate import CFLAGS, check_out_dir, replace_folder

    say = progress or (lambda stage: None)
    out_dir = check_out_dir(Path(out_dir))
    say("integrated model")
    mech = load(mech_path) if mech is None else mech
    for i, k in enumerate(mech.constraints):      # before the (long) derivation
        if k.kind != "crank":
            raise MechanismCodegenError(f"constraints[{i}] ({k.name}): a {k.kind}; the generated θ-space C "
                                        "supports cranks only (contour force specification is not generated)")
    im = build_integrated(mech)
    laws = list(laws) if laws else default_laws(im)
    for law, adaptation in laws:
        check_law(im, law, adaptation)
    say("kernels and controllers")
    files = mechanism_sources(im, laws, CFLAGS)
    return replace_folder(out_dir, files, lambda folder: _manifest(im, laws, folder, mech_path))


def _manifest(im, laws, folder: Path, source) -> str:
    from .generate import MANIFEST_MARKER, _written_files, generator_hash, sha256_file

    name = im.mech.name
    files = _written_files(folder)
    products = sorted({f"{Path(f).stem}.o" for f in files if f.endswith(".c")} | {f"lib{name}.a", f"lib{name}.so"})
    src = Path(source)
    lines = [MANIFEST_MARKER, f"robot {name}", f"casadi {ca.__version__}",
             f"generator {generator_hash()} (roboadapt symbolic/ and codegen/ sources, casadi {ca.__version__})",
             f"description {sha256_file(src)} {src.name}",
             *(f"robot-description {sha256_file(Path(pr.path))} {Path(pr.path).name}" for pr in im.mech.robots
               if Path(pr.path).is_file()),
             *(f"controller {c_prefix(name, l, a)}: law {l}, adaptation {a}" for l, a in laws),
             *(f"file {sha256_file(folder / f)} {f}" for f in files),
             *(f"build-product {f}" for f in products)]
    return "\n".join(lines) + "\n"
