"""Generated C for the force-specification laws on a plane in space (thesis §8.4.3 with x ∈ R²).

``plane_sources(cm, laws)`` returns the C files of a plane contact's controllers (one spatial robot
with as many joints as the contact has coordinates, n = 3: σ₁, σ₂, y; its grip point on a rigid
unilateral plane).  :mod:`roboadapt.runtime.contour_plane` is the Python truth model and documents
every formula; the planar generator :mod:`roboadapt.codegen.contour_c` dispatches here.

* ``<mech>_contour_kernels.c/.h`` — CasADi code built from the very expressions of
  :class:`~roboadapt.runtime.contour_plane.PlaneContourModel` (its functions called on symbols):
  ``law_ct`` / ``law_ad``: one sample of the law (ξ = Aᵀ(p − p₀), ξ̇ = J q̇, M, b, C₁₁ of eq. 8-19,
  F_x (2) of eq. 8-22 or of the adaptive rows, F_y of eq. 8-25 with the Schur complement m_y,
  ε = m_y ε₀, k₃ = m_y k₀, friction along the velocity direction, τ = Jᵀ(F_x, F_y)); the adaptive
  kernel also returns the regressor Yᵀ (n_π × 2).
* ``<P>.c/.h`` per law, ``P`` = ``<mech>_contour_computed_torque`` or ``<mech>_contour_adaptive``:
  caller-owned state, ``_init`` validating the configuration, ``_step`` with status codes, ``_sense``
  (the §8.3.2 force-sensor option), no allocation, no I/O, no globals.

One sample of ``_step``:

1. The law kernel (no Newton: the plane is flat, σ is a projection); ``ERR_SINGULAR`` when
   |det J| < ``singular_tol``·max|J_ij|³ (J = AᵀJ_p, A orthogonal: the arm's Jacobian degenerate),
   ``ERR_OUTPUT`` on any non-finite result.
2. Adaptive law: π̂_U ← π̂_U − dt Γ Y_Uᵀ s (forward Euler), after τ is formed (as the Python reference).
3. **Contact guarantee per sample** (``check_guarantee`` = 1 with the stated bounds D_x, D_y): the
   margin ε − (D_y + ‖M₁₁⁻¹M₁₂‖₂D_x) of §8.4.3C at this sample's state (``outputs``' ``margin``); when
   it is negative the step still returns τ and advances the state (the force specification is what
   it is; stopping would be worse) but returns ``WARN_GUARANTEE`` (1) so the caller knows contact may
   be lost under the stated disturbance bounds.  The Python loaders check the same inequality over
   the whole declared σ box at configuration time; the C check covers states outside the box and
   parameters adapted away from the nominal ones.
"""
from __future__ import annotations

import casadi as ca

from .contour_c import CONFIG_FIELDS as PLANAR_CONFIG
from .contour_c import INIT_CODES as PLANAR_INIT
from .contour_c import NPAR, STEP_CODES as PLANAR_STEP
from .contour_c import (_HEADER_STATE_TAIL, _SOURCE_OPEN, DEFAULTS, _enums, c_prefix,
                        common_substitutions, folder_sources, header_close_c, header_open_c, init_reset_c, kcall_c,
                        sense_and_accessors_c, substitute)
from .mechanism_c import MechanismCodegenError

_PLANAR_STEP = {code[0]: code for code in PLANAR_STEP}

#: status codes of ``_step`` (the planar contour's values; no foot-point Newton on a plane)
STEP_CODES = [
    _PLANAR_STEP["OK"],
    ("WARN_GUARANTEE", 1, "τ computed, state advanced; check_guarantee = 1 and ε < D_y + ‖M₁₁⁻¹M₁₂‖D_x at this "
                          "sample (§8.4.3C: contact may be lost under the stated bounds)"),
    _PLANAR_STEP["ERR_INPUT"],
    _PLANAR_STEP["ERR_OUTPUT"],
    ("ERR_SINGULAR", -4, "|det J| < singular_tol·max|J_ij|³ (J = AᵀJ_p): tau = the last good torque, "
                         "state untouched"),
]

#: the planar contour's codes, and one for the guarantee bounds
INIT_CODES = PLANAR_INIT + [
    ("EINIT_BOUNDS", -12, "D_x/D_y/check_guarantee", "a negative bound, or check_guarantee not 0 or 1"),
]

CONFIG_FIELDS = PLANAR_CONFIG + [
    ("int", "check_guarantee", "1: check ε ≥ D_y + ‖M₁₁⁻¹M₁₂‖D_x every sample (status WARN_GUARANTEE)"),
    ("double", "D_x", "bound of ‖d_x‖₂, the unmodelled in-plane generalized force (N, >= 0)"),
    ("double", "D_y", "bound of |d_y|, the unmodelled normal force (N, >= 0)"),
]

#: layout of the law kernels' output vector after τ (3 values)
OUT = ["Fx1", "Fx2", "Fy", "eps", "eps_cmd", "k3", "m_y", "w1", "w2", "wnorm", "rf1", "rf2", "sig1", "sig2", "y",
       "sigd1", "sigd2", "yd", "e1", "e2", "s1", "s2", "detJ", "J00", "J01", "J02", "J10", "J11", "J12", "J20", "J21",
       "J22"]


def check_plane(cm) -> None:
    """The contact's coordinate count (σ₁, σ₂, y) must equal the robot's joint count (J square)."""
    if cm.n != 3:
        raise MechanismCodegenError(f"robots[{cm.k.grip.robot}]: a plane contact has 3 coordinates (σ1, σ2, y) "
                                    f"and the controller needs as many joints (J is 3 × 3), this robot has {cm.n}")


def kernel_functions(cm) -> dict[str, ca.Function]:
    """Name -> CasADi Function of the plane kernels (module docstring), built from ``cm``'s functions."""
    name = cm.im.mech.name
    n, npi = cm.n, cm.model.pi.numel()
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    xr = ca.SX.sym("xref", 6)                 # σ_d (2), σ̇_d (2), σ̈_d (2)
    pi = ca.SX.sym("pi", npi)
    par = ca.SX.sym("par", NPAR)
    M, b, J, Cx, xi, xid = cm.f_quant(q, qd, pi)
    g1, g2, ev, is0, k0, veps, mu, dh = (par[i] for i in range(NPAR))
    M11 = M[0:2, 0:2]
    det11 = M11[0, 0] * M11[1, 1] - M11[0, 1] * M11[1, 0]
    inv11 = ca.vertcat(ca.horzcat(M11[1, 1], -M11[0, 1]), ca.horzcat(-M11[1, 0], M11[0, 0])) / det11
    w = ca.mtimes(inv11, M[0:2, 2])
    my = M[2, 2] - ca.dot(M[2, 0:2].T, w)
    k3 = my * k0
    eps = ca.if_else(is0 > 0.5, my * ev, ev)
    sig, y, sigd, yd = xi[0:2], xi[2], xid[0:2], xid[2]
    rf = mu * eps * sigd / ca.fmax(ca.norm_2(sigd), veps)
    e, ed = sig - xr[0:2], sigd - xr[2:4]
    detJ = ca.det(J)

    def tail(Fx, s):
        eps_cmd = eps - dh
        Fy = eps_cmd - k3 * yd + b[2] + ca.dot(w, Fx - b[0:2] - rf)
        tau = ca.mtimes(J.T, ca.vertcat(Fx, Fy))
        vals = dict(Fx1=Fx[0], Fx2=Fx[1], Fy=Fy, eps=eps, eps_cmd=eps_cmd, k3=k3, m_y=my, w1=w[0], w2=w[1],
                    wnorm=ca.norm_2(w), rf1=rf[0], rf2=rf[1], sig1=sig[0], sig2=sig[1], y=y, sigd1=sigd[0],
                    sigd2=sigd[1], yd=yd, e1=e[0], e2=e[1], s1=s[0], s2=s[1], detJ=detJ,
                    **{f"J{i}{j}": J[i, j] for i in range(3) for j in range(3)})
        return ca.vertcat(tau, *[vals[k] for k in OUT])

    u = xr[4:6] - g1 * ed - g2 * e
    o_ct = tail(ca.mtimes(M11, u) + b[0:2] + rf, ed)
    s = ed + g1 * e
    Y = cm.f_Y(q, qd, xr[2:4] - g1 * e, xr[4:6] - g1 * ed)
    o_ad = tail(ca.mtimes(Y, pi) - g2 * s + rf, s)
    ins, names = [q, qd, xr, pi, par], ["q", "qd", "xref", "pi", "par"]
    return {"law_ct": ca.Function(f"{name}_contour_law_ct", ins, [ca.densify(o_ct)], names, ["o"]),
            "law_ad": ca.Function(f"{name}_contour_law_ad", ins, [ca.densify(o_ad), ca.densify(Y.T)], names,
                                  ["o", "Y"])}


_HEADER = r"""/* @P@.h — §8.4.3 force specification on a plane (@LAW@) of @MECH@, generated by roboadapt; do not edit.
 * Motion in the plane (@EQ@, x = (σ1, σ2)), normal force ε = m_y ε₀ with bounce damping k₃ = m_y k₀
 * (m_y = M22 − M21 M11⁻¹ M12, eq. 8-25–8-28), friction along the sliding direction, τ = Jᵀ(F_x, F_y),
 * optional per-sample contact guarantee (§8.4.3C).  See docs/contour-control.md.  Caller-owned state,
 * no allocation, no I/O. */
""" + header_open_c(3) + r"""  double margin;           /* the last sample's guarantee margin ε − (D_y + |M11⁻¹M12| D_x) (check_guarantee) */
  double Y[@NY@];          /* adaptive: the last regressor Yᵀ (column-major n_π × 2) */
""" + _HEADER_STATE_TAIL + r"""/* x_d, xd_d, xdd_d: σ_d, σ̇_d, σ̈_d (2 each); tau: 3 joint torques */
int @P@_step(@P@_state *st, const double *q, const double *qd, const double *x_d, const double *xd_d,
             const double *xdd_d, double *tau);
""" + header_close_c("double @P@_margin(const @P@_state *st);")

_SOURCE = r"""/* @P@.c — §8.4.3 force specification on a plane of @MECH@ (see @P@.h).  Generated by roboadapt; do not edit. */
""" + _SOURCE_OPEN + r"""
static const double PI_NOMINAL[NP] = {@PINOM@};
static const int UNKNOWN[NP] = {@UNK@};

""" + kcall_c(5) + r"""
static void hold(const @P@_state *st, double *tau)
{
  tau[0] = st->tau[0]; tau[1] = st->tau[1]; tau[2] = st->tau[2];
}

""" + init_reset_c(3, ("D_x", "D_y"), r"""  if (cfg->D_x < 0 || cfg->D_y < 0 || (cfg->check_guarantee != 0 && cfg->check_guarantee != 1))
    return @PU@_EINIT_BOUNDS;
""") + r"""
int @P@_step(@P@_state *st, const double *q, const double *qd, const double *x_d, const double *xd_d,
             const double *xdd_d, double *tau)
{
  double xr[6], par[8], o[NOUT], Y[@NY@], jmax = 0, newpi[NP], margin = 0, s1, s2;
  int i, adaptive = @ADAPTIVE@;
  if (!st || !q || !qd || !x_d || !xd_d || !xdd_d || !tau) return @PU@_ERR_INPUT;
  xr[0] = x_d[0]; xr[1] = x_d[1]; xr[2] = xd_d[0]; xr[3] = xd_d[1]; xr[4] = xdd_d[0]; xr[5] = xdd_d[1];
  if (!all_finite(q, 3) || !all_finite(qd, 3) || !all_finite(xr, 6)) { hold(st, tau); return @PU@_ERR_INPUT; }
  par[0] = st->cfg.g1; par[1] = st->cfg.g2; par[2] = st->cfg.eps_value; par[3] = (double)st->cfg.eps_is_eps0;
  par[4] = st->cfg.k0; par[5] = st->cfg.v_eps; par[6] = st->cfg.mu; par[7] = st->delta_hat;
  if (kcall(st, @KERNEL@, q, qd, xr, st->pi, par, o, adaptive ? Y : 0)) { hold(st, tau); return @PU@_ERR_OUTPUT; }
  for (i = 0; i < 9; ++i) if (fabs(o[3 + @IJ00@ + i]) > jmax) jmax = fabs(o[3 + @IJ00@ + i]);
  if (!isfinite(o[3 + @IDET@]) || !(jmax > 0) || !(fabs(o[3 + @IDET@]) >= st->cfg.singular_tol * jmax * jmax * jmax)) {
    hold(st, tau);
    return @PU@_ERR_SINGULAR;
  }
  s1 = o[3 + @IS1@]; s2 = o[3 + @IS1@ + 1];
  for (i = 0; i < NP; ++i) newpi[i] = st->pi[i];
  if (adaptive && st->cfg.Gamma > 0)
    for (i = 0; i < NP; ++i)
      if (UNKNOWN[i]) newpi[i] = st->pi[i] - st->cfg.dt * st->cfg.Gamma * (Y[i] * s1 + Y[NP + i] * s2);
  if (!all_finite(o, NOUT) || !all_finite(newpi, NP) || (adaptive && !all_finite(Y, 2 * NP))) {
    hold(st, tau);
    return @PU@_ERR_OUTPUT;
  }
  if (st->cfg.check_guarantee) margin = o[3 + @IEPS@] - (st->cfg.D_y + o[3 + @IWN@] * st->cfg.D_x);
  for (i = 0; i < NP; ++i) st->pi[i] = newpi[i];
  for (i = 0; i < NOUT; ++i) st->o[i] = o[i];
  if (adaptive) for (i = 0; i < 2 * NP; ++i) st->Y[i] = Y[i];
  st->margin = margin;
  st->have_prev = 1;
  st->steps += 1;
  for (i = 0; i < 3; ++i) st->tau[i] = tau[i] = o[i];
  return (st->cfg.check_guarantee && margin < 0) ? @PU@_WARN_GUARANTEE : @PU@_OK;
}

""" + sense_and_accessors_c(3, "double @P@_margin(const @P@_state *st) { return st->margin; }")


def controller_sources(cm, law: str, functions) -> dict[str, str]:
    npi = cm.model.pi.numel()
    sub = common_substitutions(cm, law, functions, 5, CONFIG_FIELDS)
    sub.update({"@NY@": str(2 * npi), "@NOUT@": str(3 + len(OUT)), "@OUTS@": ", ".join(OUT),
                "@ENUMS@": _enums(sub["@PU@"], STEP_CODES, INIT_CODES),
                "@IJ00@": str(OUT.index("J00")), "@IDET@": str(OUT.index("detJ")), "@IS1@": str(OUT.index("s1")),
                "@IEPSCMD@": str(OUT.index("eps_cmd")), "@IEPS@": str(OUT.index("eps")),
                "@IWN@": str(OUT.index("wnorm"))})
    return substitute(sub, _HEADER, _SOURCE)


def plane_sources(cm, laws, cflags: str) -> dict[str, str]:
    """Every file (name -> text) of a plane contact's generated folder but the manifest."""
    check_plane(cm)
    return folder_sources(cm, laws, cflags, kernel_functions, controller_sources, "plane contact controllers")


__all__ = ["CONFIG_FIELDS", "DEFAULTS", "INIT_CODES", "OUT", "STEP_CODES", "c_prefix", "check_plane",
           "kernel_functions", "plane_sources"]
