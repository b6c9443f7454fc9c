"""CasADi-generated C kernels of a robot model: ``<robot>_kernels.c`` and ``.h``.

The kernels are the numeric model functions of :class:`roboadapt.symbolic.model.Model`,
with dense outputs stored column-major (CasADi's layout).  The control laws never
form the dense regressor: they evaluate the torque at the estimates and Yᵀs by one
recursive Newton–Euler pass each (:mod:`roboadapt.symbolic.newton_euler`):

=====================  ===================================  ===========================================
kernel                 inputs                               outputs
=====================  ===================================  ===========================================
``<r>_tau_hat``        q, qd, qdr, qddr, a                  τ = H q̈_r + C q̇_r + g + F at â (= Y â + tau0)
``<r>_Yts``            q, qd, qdr, qddr, s                  Yᵀs (m), by reverse-mode differentiation
``<r>_tau_hat_m``      q, qd, qdr, qddr, lam, a             the same with q̈_r − λs (Y_m â, §3.6A)
``<r>_Ymts``           q, qd, qdr, qddr, lam, s             Y_mᵀs
``<r>_Yp``             q, qd                                Y_p (n×m), p0 (n): H q̇ = Y_p a + p0
``<r>_Yb``             q, qd                                Y_b, b0: −Cᵀq̇ + g + F = Y_b a + b0
``<r>_plant_H``        q, pi                                H (n×n)            (plant side)
``<r>_plant_bias``     q, qd, pi                            C q̇ + g + F (n)    (plant side)
``<r>_plant_fd``       q, qd, tau, pi, fv, fc               q̈ (n), pivots (n) (plant side, by the
                                                            articulated-body algorithm or H's
                                                            Cholesky factorization:
                                                            :func:`plant_algorithm`)
=====================  ===================================  ===========================================

(computed torque calls ``tau_hat`` with q̇_r = q̇ and q̈_r = its commanded acceleration.)

CasADi 3.8.2 (pinned) writes every kernel with the generic signature
``int f(const double** arg, double** res, long* iw, double* w, int mem)``;
some kernels do not use all of those parameters, which ``-Wextra -Werror``
rejects, so :func:`_silence_unused` adds ``(void)`` casts at the top of each
function body; it also makes CasADi's scalar helpers (``casadi_sign``, ``casadi_sq``)
``static`` so that they inline.  Nothing else in CasADi's output is changed.  The generated
code has no global mutable state and allocates nothing; the caller passes
the work arrays (sizes in :func:`work_sizes`).
"""
from __future__ import annotations

import re
from pathlib import Path
import tempfile

import casadi as ca

from roboadapt.symbolic import articulated_body
from roboadapt.symbolic.friction import friction_torque
from roboadapt.symbolic.kinematics import ConstantTable
from roboadapt.symbolic.model import Model, _pi_by_body

CONTROLLER_KERNELS = ("tau_hat", "Yts", "tau_hat_m", "Ymts", "Yp", "Yb")
PLANT_KERNELS = ("plant_H", "plant_bias")


def _shared_trig(inputs: list[ca.SX], outputs: list[ca.SX]) -> list[ca.SX]:
    """The expressions ``outputs`` of ``inputs`` rebuilt operation by operation, with
    sin(b − a) taken as −sin(a − b) and cos(b − a) as cos(a − b) when sin or cos of a − b is
    already in the graph (``casadi.cse`` cannot see that the two arguments are opposite).

    Exact in IEEE arithmetic: b − a is −(a − b) to the bit, the C library's sin is odd and its
    cos even to the bit (they reduce |x| and apply the sign), and a negation is exact, so
    every value of the rebuilt graph is the value of the original — with one exception: when
    a = b, −sin(a − b) is −0.0 where sin(b − a) is +0.0, which only a division by that sine
    (or copysign) could tell apart; the plants' graphs multiply by these sines and never
    divide by them — and only sin/cos calls go (the
    four-bar's kinematics uses both q₁ − q₂ and q₂ − q₁: four calls per derivative become two).
    Every other operation is re-applied as it is (``SX.unary``/``SX.binary``)."""
    f = ca.Function("shared_trig", inputs, outputs)
    work: dict[int, ca.SX] = {}
    outs = [[ca.SX(0)] * f.nnz_out(i) for i in range(f.n_out())]
    subs: dict[int, tuple[int, int]] = {}      # element hash of a − b -> (hash a, hash b)
    trig: dict[tuple[int, int, int], ca.SX] = {}
    h = lambda e: e.element_hash()              # noqa: E731
    for k in range(f.n_instructions()):
        op, i, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[o[0]] = inputs[i[0]].nz[i[1]]
        elif op == ca.OP_OUTPUT:
            outs[o[0]][o[1]] = work[i[0]]
        elif op == ca.OP_CONST:
            work[o[0]] = ca.SX(f.instruction_constant(k))
        elif op in (ca.OP_SIN, ca.OP_COS) and h(work[i[0]]) in subs:
            a, b = subs[h(work[i[0]])]
            if (op, b, a) in trig:
                v = trig[(op, b, a)]
                work[o[0]] = -v if op == ca.OP_SIN else v
            else:
                v = ca.SX.unary(op, work[i[0]])
                trig[(op, a, b)] = v
                work[o[0]] = v
        elif len(i) == 1:
            work[o[0]] = ca.SX.unary(op, work[i[0]])
        elif len(i) == 2:
            x, y = work[i[0]], work[i[1]]
            v = ca.SX.binary(op, x, y)
            if op == ca.OP_SUB and v.is_op(ca.OP_SUB):
                subs[h(v)] = (h(x), h(y))
            work[o[0]] = v
        else:
            raise NotImplementedError(f"CasADi operation {op} with {len(i)} operands")
    return [ca.vertcat(*o) if o else ca.SX(0, 1) for o in outs]


def plant_forward_dynamics(model: Model) -> ca.Function:
    """The plant's forward dynamics in one kernel: q̈ = H(q, π)⁻¹ (τ − (C q̇ + g + F)(q, q̇, π)
    − f_v∘q̇ − f_c∘sgn q̇), H = L Lᵀ by Cholesky, then the two triangular solves.

    The operations are those of the C plant before this kernel existed (the same Cholesky on
    the lower triangle of H, the same summation orders), written as one CasADi expression so
    that the kinematics H and the bias share are computed once (``casadi.cse``), and the
    plant makes one call per derivative instead of two plus the solve.  The second output
    holds the pivots d_j (H_jj − Σ L_jk², before the square root): H is positive definite
    iff every one is > 0, which the plant checks."""
    n, npi = model.n, len(model.params)
    fH, fb = model.function("plant_H"), model.function("plant_bias")
    q, qd, tau = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("tau", n)
    pi, fv, fc = ca.SX.sym("pi", npi), ca.SX.sym("fv", n), ca.SX.sym("fc", n)
    H = ca.densify(fH(q, pi))
    bias = ca.densify(fb(q, qd, pi))
    b = [tau[i] - bias[i] - fv[i] * qd[i] - fc[i] * ca.sign(qd[i]) for i in range(n)]
    L = [[None] * n for _ in range(n)]
    piv = []
    for j in range(n):
        d = H[j, j]
        for k in range(j):
            d = d - L[j][k] * L[j][k]
        piv.append(d)
        d = ca.sqrt(d)
        L[j][j] = d
        for i in range(j + 1, n):
            v = H[i, j]
            for k in range(j):
                v = v - L[i][k] * L[j][k]
            L[i][j] = v / d
    y = [None] * n
    for i in range(n):
        v = b[i]
        for k in range(i):
            v = v - L[i][k] * y[k]
        y[i] = v / L[i][i]
    x = [None] * n
    for i in range(n - 1, -1, -1):
        v = y[i]
        for k in range(i + 1, n):
            v = v - L[k][i] * x[k]
        x[i] = v / L[i][i]
    out = ca.cse(_shared_trig([q, qd, tau, pi, fv, fc], [ca.vertcat(*x, *piv)])[0])
    return ca.Function(f"{model.robot.name}_plant_fd", [q, qd, tau, pi, fv, fc], [out[:n], out[n:]],
                       ["q", "qd", "tau", "pi", "fv", "fc"], ["qdd", "pivots"])


def plant_forward_dynamics_aba(model: Model) -> ca.Function:
    """The plant's forward dynamics by the articulated-body algorithm (Featherstone 2008,
    Table 7.1; :func:`roboadapt.symbolic.articulated_body.forward_dynamics`), O(n), with the
    signature and outputs of :func:`plant_forward_dynamics`: q̈ = H⁻¹(τ − F(q̇, π) − f_v∘q̇ −
    f_c∘sgn q̇ − C q̇ − g) and, as pivots, the articulated inertias D_i (H positive definite iff
    all > 0).  Built from the description's kinematic steps and the standard parameters π, the
    constants substituted by their values; equal to the Cholesky kernel to rounding."""
    robot, n, npi = model.robot, model.n, len(model.params)
    table = ConstantTable()
    q, qd, tau = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("tau", n)
    pi, fv, fc = ca.SX.sym("pi", npi), ca.SX.sym("fv", n), ca.SX.sym("fc", n)
    by_body, fv_pi, fc_pi = _pi_by_body(robot, model.params, pi)
    F = friction_torque(qd, fv_pi, fc_pi)
    tau_eff = ca.vertcat(*[tau[i] - F[i] - fv[i] * qd[i] - fc[i] * ca.sign(qd[i]) for i in range(n)])
    qdd, piv = articulated_body.forward_dynamics(robot, by_body, q, qd, tau_eff, table)
    out = ca.vertcat(qdd, piv)
    if table.vector.numel():
        out = ca.substitute(out, table.vector, ca.DM(table.values))
    out = ca.cse(_shared_trig([q, qd, tau, pi, fv, fc], [out])[0])
    return ca.Function(f"{robot.name}_plant_fd", [q, qd, tau, pi, fv, fc], [out[:n], out[n:]],
                       ["q", "qd", "tau", "pi", "fv", "fc"], ["qdd", "pivots"])


def plant_algorithm(model: Model) -> str:
    """Which forward dynamics ``<robot>_plant_fd`` is: ``"articulated-body"``
    (:func:`plant_forward_dynamics_aba`) whenever the algorithm applies to the robot (every
    joint driven by one coordinate with unit coefficient, θ = q_j + θ₀), else ``"cholesky"``
    (:func:`plant_forward_dynamics`; the four-bar's absolute angles, θ₂ = q₂ − q₁, are such a
    robot).  Decided by measurement (``bench/bench_plant_kernels.py``, bench/README.md): per
    derivative, on the same random states, the articulated-body kernel took 0.75× the Cholesky
    kernel's time on the Panda, 0.88× on the UR5, 0.81× on the spatial elbow, 0.94× on the planar
    three-link, 0.89× on the two-link arm and 0.91× on one link: faster on every bundled robot it
    applies to, so no size threshold."""
    return "articulated-body" if articulated_body.applicable(model.robot) else "cholesky"


def kernel_functions(model: Model) -> dict[str, ca.Function]:
    """Name -> dense numeric CasADi Function, named ``<robot>_<kernel>``."""
    r = model.robot.name
    out = {}
    for k in CONTROLLER_KERNELS + PLANT_KERNELS:
        f = model.function(k)
        outs = [ca.densify(o) for o in f.call(f.sx_in())]
        out[k] = ca.Function(f"{r}_{k}", f.sx_in(), outs, f.name_in(), f.name_out())
    out["plant_fd"] = (plant_forward_dynamics_aba(model) if plant_algorithm(model) == "articulated-body"
                       else plant_forward_dynamics(model))
    return out


def work_sizes(functions: dict[str, ca.Function]) -> dict[str, int]:
    """Largest arg/res/iw/w sizes over the kernels (for caller-owned work arrays)."""
    return {
        "arg": max(f.sz_arg() for f in functions.values()),
        "res": max(f.sz_res() for f in functions.values()),
        "iw": max(max(f.sz_iw() for f in functions.values()), 1),
        "w": max(max(f.sz_w() for f in functions.values()), 1),
    }


_FUNC_DEF = re.compile(
    r"^((?:CASADI_SYMBOL_EXPORT )?(?:static )?int \w+\(const casadi_real\*\* arg, casadi_real\*\* res, "
    r"casadi_int\* iw, casadi_real\* w, int mem\)\s*\{)$", re.M)
_RELEASE_DEF = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{)$", re.M)


_HELPER_DEF = re.compile(r"^(casadi_real casadi_\w+\(casadi_real x\) \{)", re.M)


def _silence_unused(code: str) -> str:
    """The (void) casts of the module docstring, and CasADi's scalar helpers (``casadi_sign``,
    ``casadi_sq``, ...) made ``static``: CasADi writes them as global functions, which in a
    shared library (-fPIC) are called through the PLT and never inlined; static, the compiler
    inlines them (the four-bar's derivative 40 → 35 ns).  Their names are prefixed and in no
    header, so nothing else can call them."""
    code = _FUNC_DEF.sub(r"\1\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;", code)
    code = _HELPER_DEF.sub(r"static \1", code)
    return _RELEASE_DEF.sub(r"\1\n  (void)mem;", code)


def generate_kernels(model: Model, out_dir: Path) -> dict[str, ca.Function]:
    """Write ``<robot>_kernels.c/.h`` into out_dir; return the kernel Functions."""
    functions = kernel_functions(model)
    name = f"{model.robot.name}_kernels"
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True, "casadi_real": "double",
                                            "casadi_int": "long", "prefix": f"{name}_",
                                            "verbose": False})
        for f in functions.values():
            cg.add(f)
        cg.generate(tmp + "/")
        c_code = Path(tmp, f"{name}.c").read_text()
        h_code = Path(tmp, f"{name}.h").read_text()
    (out_dir / f"{name}.c").write_text(_silence_unused(c_code))
    (out_dir / f"{name}.h").write_text(h_code)
    return functions
