"""The deployment kit of a generated folder: parameters header, Makefile, pkg-config, CMake
package, the example, and a C++ translation unit linking the headers.

Truth: the model itself (base-parameter names, nominal values, π) read back through a C
program compiled against the header; the controller run through the Python ctypes binding of
the same sources for the C++ program; units worked out by hand for a revolute–prismatic arm.
"""
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from roboadapt.codegen.controller_c import CONFIG_FIELDS, fields_read
from roboadapt.codegen.deploy import base_units
from roboadapt.codegen.generate import BUNDLED_LAWS, write_sources
from roboadapt.codegen.laws import c_name
from roboadapt.runtime.binding import Controller, Plant
from roboadapt.runtime.build import build_shared, load as load_lib
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
ROBOT = "fourbar_arm"
STRICT = ["-Wall", "-Wextra", "-Werror", "-pedantic"]


@pytest.fixture(scope="module")
def gen(tmp_path_factory):
    model = build_model(load(ROOT / "robots" / f"{ROBOT}.yaml"))
    out = tmp_path_factory.mktemp("kit") / ROBOT
    write_sources(model, BUNDLED_LAWS, out)
    return model, out


def _run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)
    assert p.returncode == 0, (cmd, p.stdout[-2000:], p.stderr[-4000:])
    return p


def _check_example_output(text, n):
    rows = [ln.split() for ln in text.splitlines() if ln and not ln.startswith("#")]
    assert len(rows) == 21                             # t = 0, 0.1, …, 2.0 s
    assert [float(r[0]) for r in rows] == pytest.approx(np.arange(21) * 0.1)
    tau = np.array([[float(x) for x in r[1:]] for r in rows])
    assert tau.shape == (21, n) and np.all(np.isfinite(tau)) and np.abs(tau[1:]).max() > 0
    err = [float(x) for x in text.split("# final |q - q_d|:")[1].split("\n")[0].split()]
    assert max(err) < 1e-2                             # it tracks


def test_makefile_library_excludes_the_example_and_the_example_runs(gen, tmp_path):
    model, src = gen
    work = tmp_path / ROBOT
    shutil.copytree(src, work)
    _run(["make", "-j2"], cwd=work)
    syms = _run(["nm", "--defined-only", str(work / f"lib{ROBOT}.a")]).stdout
    assert " T main" not in syms
    _run(["make", "example"], cwd=work)
    out = _run([str(work / "example" / "example_main")]).stdout
    _check_example_output(out, model.n)
    # pkg-config of the folder itself
    env = {**os.environ, "PKG_CONFIG_PATH": str(work)}
    flags = _run(["pkg-config", "--cflags", "--libs", f"{ROBOT}_controller"], env=env).stdout.split()
    assert f"-I{work}" in flags and f"-l{ROBOT}" in flags
    exe = tmp_path / "via_pc"
    _run(["cc", "-std=c99", *STRICT, str(work / "example" / "example_main.c"), *flags, "-lm", "-o", str(exe)])
    assert _run([str(exe)], env={**os.environ, "LD_LIBRARY_PATH": str(work)}).stdout == out


_CPP = r"""
// A C++ translation unit that includes every generated header and runs one controller.
#include <cstdio>
#include <cstring>
@INCLUDES@
int main() {
  static @P@_config cfg;
  static @P@_state st;
  static @R@_plant_config pc;
  static @R@_plant_state ps;
  const double a0[] = @RU@_A_NOMINAL;
  const double pi[] = @RU@_PI_NOMINAL;
  double q0[@N@] = {0}, qd0[@N@] = {0}, qdes[@N@], qd[@N@], qdd[@N@], tau[@N@];
  cfg.dt = 0.001;
  for (int i = 0; i < @N@; ++i) { cfg.Kd[i * @N@ + i] = 5.0; cfg.Lambda[i * @N@ + i] = 10.0; }
  for (int i = 0; i < @M@; ++i) cfg.Gamma[i * @M@ + i] = 0.01;
  if (@P@_init(&st, &cfg, a0) != @PU@_INIT_OK) return 1;
  std::memcpy(pc.pi, pi, sizeof pc.pi);
  @R@_plant_init(&ps, &pc, q0, qd0);
  for (int k = 0; k < 300; ++k) {
    double t = 0.001 * k;
    for (int i = 0; i < @N@; ++i) { qdes[i] = 0.1 * t * t; qd[i] = 0.2 * t; qdd[i] = 0.2; }
    if (@P@_step(&st, t, ps.q, ps.qd, qdes, qd, qdd, tau) < 0) return 2;
    if (@R@_plant_advance(&ps, tau, 0.001, 4) != 0) return 3;
  }
  for (int i = 0; i < @N@; ++i) std::printf("%.17g\n", tau[i]);
  for (int i = 0; i < @RU@_NA; ++i) std::printf("%.17g\n", @P@_estimates(&st)[i]);
  return 0;
}
"""


def _cpp_source(model, src):
    P = c_name(ROBOT, "slotine-li", "gradient")
    headers = sorted(p.name for p in src.glob("*.h"))
    assert f"{ROBOT}_parameters.h" in headers and f"{ROBOT}_kernels.h" in headers
    return (_CPP.replace("@INCLUDES@", "\n".join(f'#include "{h}"' for h in headers))
            .replace("@PU@", P.upper()).replace("@P@", P).replace("@RU@", ROBOT.upper()).replace("@R@", ROBOT)
            .replace("@N@", str(model.n)).replace("@M@", str(max(model.m, 1))))


def _python_truth(model, src):
    """The C++ program's loop through the ctypes binding of the same sources."""
    lib = load_lib(build_shared(src, ROBOT))
    n, m = model.n, model.m
    c = Controller(lib, c_name(ROBOT, "slotine-li", "gradient"),
                   {"dt": 0.001, "Kd": 5.0 * np.eye(n), "Lambda": 10.0 * np.eye(n), "Gamma": 0.01 * np.eye(m)},
                   model.base.nominal)
    plant = Plant(lib, ROBOT, n, model.pi_nominal)
    for k in range(300):
        t = 0.001 * k
        tau = c.step(t, plant.q, plant.qd, np.full(n, 0.1 * t * t), np.full(n, 0.2 * t), np.full(n, 0.2))
        plant.advance(tau, 0.001, 4)
    return np.concatenate([tau, c.estimates])


def test_cpp_translation_unit_links_and_agrees(gen, tmp_path):
    model, src = gen
    work = tmp_path / ROBOT
    shutil.copytree(src, work)
    _run(["make", "-j2"], cwd=work)
    (tmp_path / "user.cpp").write_text(_cpp_source(model, work))
    exe = tmp_path / "user"
    _run(["g++", "-std=c++11", *STRICT, f"-I{work}", str(tmp_path / "user.cpp"), str(work / f"lib{ROBOT}.a"),
          "-lm", "-o", str(exe)])
    got = np.array([float(x) for x in _run([str(exe)]).stdout.split()])
    want = _python_truth(model, work)
    assert got.shape == want.shape
    assert np.allclose(got, want, rtol=1e-9, atol=1e-12), (got, want)


_CONSUMER = """cmake_minimum_required(VERSION 3.13)
project(consumer C CXX)
find_package(@R@_controller REQUIRED)
add_executable(c_example example_main.c)
target_link_libraries(c_example PRIVATE @R@::controller)
add_executable(cpp_user user.cpp)
target_link_libraries(cpp_user PRIVATE @R@::controller)
"""


def test_cmake_builds_installs_and_find_package_works(gen, tmp_path):
    model, src = gen
    build, inst = tmp_path / "build", tmp_path / "inst"
    flags = " ".join(STRICT)
    _run(["cmake", "-S", str(src), "-B", str(build), f"-DCMAKE_C_FLAGS={flags}", "-DCMAKE_BUILD_TYPE=Release"])
    _run(["cmake", "--build", str(build), "-j2"])
    out = _run([str(build / f"{ROBOT}_example")]).stdout
    _check_example_output(out, model.n)
    _run(["cmake", "--install", str(build), "--prefix", str(inst)])
    libdirs = [d for d in inst.iterdir() if d.name.startswith("lib")]
    assert len(libdirs) == 1
    cfgdir = libdirs[0] / "cmake" / f"{ROBOT}_controller"
    assert (cfgdir / f"{ROBOT}_controllerConfig.cmake").exists()
    assert (inst / "include" / f"{ROBOT}_controller" / f"{ROBOT}_parameters.h").exists()
    # the installed pkg-config file points into the installed tree
    env = {**os.environ, "PKG_CONFIG_PATH": str(libdirs[0] / "pkgconfig")}
    cflags = _run(["pkg-config", "--cflags", f"{ROBOT}_controller"], env=env).stdout.split()
    assert [Path(f[2:]).resolve() for f in cflags] == [(inst / "include" / f"{ROBOT}_controller").resolve()]
    # a consumer project: find_package, the imported target, a C and a C++ executable
    cons = tmp_path / "consumer"
    cons.mkdir()
    shutil.copy(src / "example" / "example_main.c", cons)
    (cons / "user.cpp").write_text(_cpp_source(model, src))
    (cons / "CMakeLists.txt").write_text(_CONSUMER.replace("@R@", ROBOT))
    _run(["cmake", "-S", str(cons), "-B", str(cons / "b"), f"-DCMAKE_PREFIX_PATH={inst}",
          f"-DCMAKE_C_FLAGS={flags}", f"-DCMAKE_CXX_FLAGS={flags}"])
    _run(["cmake", "--build", str(cons / "b"), "-j2"])
    assert _run([str(cons / "b" / "c_example")]).stdout == out
    got = np.array([float(x) for x in _run([str(cons / "b" / "cpp_user")]).stdout.split()])
    assert np.all(np.isfinite(got)) and got.size == model.n + model.m


_PRINT = r"""
#include <stdio.h>
#include "@R@_parameters.h"
int main(void) {
  const char *an[] = @RU@_A_NAMES, *au[] = @RU@_A_UNITS, *pn[] = @RU@_PI_NAMES, *ju[] = @RU@_JOINT_EFFORT_UNITS;
  const double a[] = @RU@_A_NOMINAL, p[] = @RU@_PI_NOMINAL;
  int i;
  for (i = 0; i < @RU@_NA; ++i) printf("a %s %.17g %s\n", an[i], a[i], au[i]);
  for (i = 0; i < @RU@_NPI; ++i) printf("pi %s %.17g\n", pn[i], p[i]);
  for (i = 0; i < @RU@_NJ; ++i) printf("joint %s\n", ju[i]);
  printf("index %d %d\n", @RU@_A_a2, @RU@_PI_@LAST@);
  return 0;
}
"""


def _read_back(model, src, tmp_path):
    R = model.robot.name
    c = (_PRINT.replace("@RU@", R.upper()).replace("@R@", R).replace("@LAST@", model.params[-1].name))
    (tmp_path / "p.c").write_text(c)
    _run(["cc", "-std=c99", *STRICT, f"-I{src}", str(tmp_path / "p.c"), "-o", str(tmp_path / "p")])
    return [ln.split() for ln in _run([str(tmp_path / "p")]).stdout.splitlines()]


def test_parameters_header_reads_back_the_model(gen, tmp_path):
    model, src = gen
    rows = _read_back(model, src, tmp_path)
    a = [r for r in rows if r[0] == "a"]
    assert [r[1] for r in a] == list(model.base.names)
    assert np.array_equal([float(r[2]) for r in a], model.base.nominal)
    # units by hand: a1 = Izz + m·l² terms (kg·m²), a2 likewise, a3, a4 first moments (kg·m)
    assert [r[3] for r in a] == ["kg*m^2", "kg*m^2", "kg*m", "kg*m"]
    pis = [r for r in rows if r[0] == "pi"]
    assert [r[1] for r in pis] == [p.name for p in model.params]
    assert np.array_equal([float(r[2]) for r in pis], model.pi_nominal)
    assert [r[1] for r in rows if r[0] == "joint"] == ["N*m", "N*m"]
    assert rows[-1] == ["index", "1", str(len(model.params) - 1)]
    text = (src / f"{ROBOT}_parameters.h").read_text()
    for law, adaptation in BUNDLED_LAWS:
        P = c_name(ROBOT, law, adaptation)
        assert f'#define {P.upper()}_CONFIG_FIELDS "{" ".join(fields_read(law, adaptation))}"' in text
        h = (src / f"{P}.h").read_text()
        assert 'extern "C"' in h
        for f in fields_read(law, adaptation):
            assert f" *   {f} " in h.split("Config fields read by this law")[1].split("Definitions")[0], (P, f)
    assert 'extern "C"' in (src / f"{ROBOT}_plant.h").read_text()


_RP = """
name: rp_arm
title: revolute-prismatic test arm
planar: true
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi]}
  - {name: d2, type: prismatic, limits: [0.1, 0.5]}
bodies:
  - name: link1
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q1}
    mass: 1.0
    com: [0.2, 0]
    inertia: 0.01
    unknown: true
  - name: slider
    parent: link1
    joint: {type: prismatic, axis: [1, 0, 0], position: d2}
    mass: 0.5
    com: [0.05, 0]
    inertia: 0.002
    unknown: true
"""


def test_units_of_a_prismatic_joint(tmp_path):
    """A revolute–prismatic arm: the prismatic joint's effort is in N, its position in m, its
    friction in N·s/m and N; the slider's mass alone is a base parameter (it is what a force
    along d2 accelerates), in kg."""
    (tmp_path / "rp_arm.yaml").write_text(_RP)
    model = build_model(load(tmp_path / "rp_arm.yaml"))
    out = tmp_path / "rp_arm"
    write_sources(model, [("slotine-li", "gradient")], out)
    rows = _read_back(model, out, tmp_path)
    assert [r[1] for r in rows if r[0] == "joint"] == ["N*m", "N"]
    units = dict(zip(model.base.names, base_units(model)))
    for name, expr in zip(model.base.names, model.base.expressions):
        syms = {str(s) for s in expr.free_symbols}
        if syms == {"m_slider"}:
            assert units[name] == "kg"
        if any(s.startswith("Izz") for s in syms):
            assert units[name] == "kg*m^2"
    assert "kg" in units.values()
    text = (out / "rp_arm_parameters.h").read_text()
    assert '#define RP_ARM_JOINT_POSITION_UNITS {"rad", "m"}' in text
    for p in model.params:
        if p.owner == "d2" and p.kind == "fv":
            assert f"{p.name}" in text and "N*s/m" in text


@pytest.mark.parametrize("law,adaptation", BUNDLED_LAWS)
def test_fields_a_law_does_not_list_are_ignored(gen, law, adaptation):
    """The per-law field list is complete: every field not listed can hold any finite value
    without changing a single bit of the torques, estimates and gain."""
    model, src = gen
    lib = load_lib(build_shared(src, ROBOT))
    n, m = model.n, model.m
    rng = np.random.default_rng(3)
    I_n, I_m = np.eye(n), np.eye(m)
    base = dict(dt=0.005, Kp=30 * I_n, Kd=3 * I_n, Lambda=10 * I_n, Lambda2=2 * I_n, lambda_h=5.0,
                Gamma=0.03 * I_m, Gamma1=0.01 * I_m, lambda_f=30., lambda0=4., k0=0.5, K0=0.4 * I_m,
                k_end=0.5, k_tau=1.0, deadzone=np.full(n, 1e-3), stiction=np.full(n, 0.05), use_bounds=1,
                a_min=np.full(m, -1.), a_max=np.full(m, 1.))
    listed = set(fields_read(law, adaptation))
    other = dict(base)
    for _, name, length, _ in CONFIG_FIELDS:
        if name in listed:
            continue
        if name == "use_bounds":
            other[name] = 0
        elif length is None:
            other[name] = float(rng.uniform(0.5, 2.0))
        elif length in ("N*N", "M*M"):
            k = n if length == "N*N" else m
            A = rng.normal(size=(k, k))
            other[name] = A @ A.T + k * np.eye(k)
        else:
            other[name] = rng.uniform(0.1, 1.0, n if length == "N" else m) * (1 if name != "a_min" else -1)
    P = c_name(ROBOT, law, adaptation)
    c1, c2 = Controller(lib, P, base, None), Controller(lib, P, other, None)
    for k in range(30):
        x = [rng.normal(size=n) for _ in range(5)]
        assert np.array_equal(c1.step(k * 0.005, *x), c2.step(k * 0.005, *x)), (P, k)
        assert np.array_equal(c1.estimates, c2.estimates)
        if "Gamma" in listed:      # (with no adaptation, _gain() just reports the unused Γ)
            assert np.array_equal(c1.gain, c2.gain)
