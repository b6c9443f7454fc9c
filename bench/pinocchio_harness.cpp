// pinocchio_harness.cpp -- timing and verification harness of bench/bench_pinocchio.py.
//
// One source, compiled as four translation units (-DHARNESS_PART=1..4, in parallel; the
// Pinocchio headers take about two minutes of CPU to instantiate the algorithms), with
// g++ -std=c++17 -O2 -DNDEBUG and no -march (the compiler's generic target).  The objects
// are cached between runs.  They are linked, per robot variant, with a small C adapter
// (the ra_* functions below) that bench_pinocchio.py writes from its RA_ADAPTER template and
// compiles, together with the sources roboadapt generated, with roboadapt's own CFLAGS.
// Every implementation is called the same way: a tight loop over the same pre-generated
// input samples, in a function of another translation unit, timed per pass over the whole
// buffer with clock_gettime(CLOCK_MONOTONIC).
//
//   part 1  main, the specification file, the model (pinocchio::urdf::buildModel, then
//           pinocchio::buildReducedModel with the locked joints at their values), the timing
//   part 2  rnea(q, q̇, q̈) and the Slotine–Li law as rnea(q, q̇, q̈_r) − C(q, q̇) s
//   part 3  the Slotine–Li law as crba + computeCoriolisMatrix + computeGeneralizedGravity
//   part 4  computeJointTorqueRegressor(q, q̇, q̈_r)·π (NOT the Slotine–Li law: q̇_r = q̇)
//
// The timed algorithms (parts 2-4) are instantiated from the headers in these translation
// units, so they are compiled with the flags above, like roboadapt's C.  Part 1 only builds the
// model and may use the wheel's precompiled instantiations (bench_pinocchio.py compiles it with
// -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION; with --pinocchio-build library, parts 2-4 too).
//
//   pinocchio_harness SPEC verify   prints, per sample, the torque of every implementation
//                                   and the estimates after one adaptive step (%.17g)
//   pinocchio_harness SPEC time     prints, per round and implementation, the median over
//                                   the passes of that round (ns per call)
//
// SPEC is a text file written by bench_pinocchio.py, one key per line:
//   urdf PATH                       (the rest of the line)
//   lock JOINT VALUE                (any number of lines; buildReducedModel locks them)
//   payload FRAME m cx cy cz ixx iyy izz ixy ixz iyz x y z roll pitch yaw
//                                   a rigid load (mass, centre of mass and inertia about it in
//                                   its frame, which is at (x y z, rpy) in FRAME), added to the
//                                   inertia of the joint that carries FRAME
//   names N NAME...                 expected joint (coordinate) order, checked
//   inputs PATH K                   K samples of (q, qd, q_d, qd_d, qdd_d), 5N doubles each
//   dt V | gamma V | kd N*N values | lambda N*N values (row-major) | a0 M values
//   coulomb N values                Coulomb friction; the viscous one is model.damping
//   rounds R | min_passes P | min_ms T
#ifndef HARNESS_PART
#error "compile with -DHARNESS_PART=1, 2, 3 or 4"
#endif

#if HARNESS_PART == 1
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/math.hpp>
#else
#include <pinocchio/multibody.hpp>
#endif
#if HARNESS_PART == 2
#include <pinocchio/algorithm/rnea.hpp>
#elif HARNESS_PART == 3
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#elif HARNESS_PART == 4
#include <pinocchio/algorithm/regressor.hpp>
#endif

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

// ----------------------------------------------------------------------------- shared part

extern "C" {
// the roboadapt side, a C adapter around the generated controllers.  Implementations
// 0 .. ra_count()-1 with names ra_name(i): 0 = <robot>_slotine_li_step (the control law,
// adaptation none), 1 = <robot>_slotine_li_gradient_step (law + update); the others are parts
// of them timed alone (kernels), whose outputs are not torques.
int ra_count(void);
const char *ra_name(int which);
int ra_n(void);
int ra_m(void);
int ra_setup(double dt, const double *Kd, const double *Lambda, double gamma, const double *a0);
void ra_reset(int which);
void ra_pass(int which, const double *in, long K, double *tau_out);
const double *ra_estimates(int which);
}

namespace harness {

typedef Eigen::Map<const Eigen::VectorXd> CMap;

struct Spec {
  std::string urdf;
  std::vector<std::pair<std::string, double> > locks;
  struct Payload {
    std::string frame;
    double v[16];
  };
  std::vector<Payload> payloads;
  std::vector<std::string> names;
  std::string inputs;
  long K = 0;
  double dt = 0.005, gamma = 0.0;
  std::vector<double> kd, lambda, a0, coulomb;
  int rounds = 5, min_passes = 3;
  double min_ms = 20.0;
};

// The Pinocchio implementations: one object holding the model, its data and every buffer, so
// that nothing is allocated inside the timed loops.  Each pass_* runs K consecutive samples of
// the input buffer (5n doubles each) and writes K torques (n doubles each).
struct Pin {
  pinocchio::Model model;
  pinocchio::Data data;
  long n = 0;
  Eigen::MatrixXd Kd, Lambda;
  Eigen::VectorXd fv, fc, pi;  // viscous (model.damping) and Coulomb friction, dynamic parameters
  Eigen::VectorXd qt, qtd, qdr, qddr, s, tau;

  explicit Pin(const Spec &spec);  // part 1

  // q̃, q̃̇, q̇_r = q̇_d − Λq̃, q̈_r = q̈_d − Λq̃̇, s = q̇ − q̇_r (as the generated controller)
  void reference(const double *x) {
    const CMap q(x, n), qd(x + n, n), q_d(x + 2 * n, n), qd_d(x + 3 * n, n), qdd_d(x + 4 * n, n);
    qt = q - q_d;
    qtd = qd - qd_d;
    qdr = qd_d;
    qdr.noalias() -= Lambda * qt;
    qddr = qdd_d;
    qddr.noalias() -= Lambda * qtd;
    s = qd - qdr;
  }

  // τ −= K_d s;  τ += f_v q̇ + f_c sgn(q̇)  (roboadapt's friction model, symbolic/friction.py)
  void damping_and_friction(const double *qd) {
    tau.noalias() -= Kd * s;
    for (long i = 0; i < n; ++i)
      tau[i] += fv[i] * qd[i] + fc[i] * static_cast<double>((qd[i] > 0.0) - (qd[i] < 0.0));
  }

  void pass_rnea(const double *in, long K, double *out);       // part 2
  void pass_sl_rnea(const double *in, long K, double *out);    // part 2
  void pass_sl_crba(const double *in, long K, double *out);    // part 3
  void pass_regressor(const double *in, long K, double *out);  // part 4
};

}  // namespace harness

// ----------------------------------------------------------------------------- part 2
#if HARNESS_PART == 2
namespace harness {

// rnea(q, q̇, q̈_d): Pinocchio's inverse dynamics alone (no reference signals, no friction)
void Pin::pass_rnea(const double *in, long K, double *out) {
  for (long k = 0; k < K; ++k) {
    const double *x = in + 5 * n * k;
    pinocchio::rnea(model, data, CMap(x, n), CMap(x + n, n), CMap(x + 4 * n, n));
    std::memcpy(out + n * k, data.tau.data(), sizeof(double) * static_cast<size_t>(n));
  }
}

// the Slotine–Li law as rnea(q, q̇, q̈_r) − C(q, q̇) s − K_d s + friction  (C q̇_r = C q̇ − C s)
void Pin::pass_sl_rnea(const double *in, long K, double *out) {
  for (long k = 0; k < K; ++k) {
    const double *x = in + 5 * n * k;
    const CMap q(x, n), qd(x + n, n);
    reference(x);
    pinocchio::rnea(model, data, q, qd, qddr);
    pinocchio::computeCoriolisMatrix(model, data, q, qd);
    tau = data.tau;
    tau.noalias() -= data.C * s;
    damping_and_friction(x + n);
    std::memcpy(out + n * k, tau.data(), sizeof(double) * static_cast<size_t>(n));
  }
}

}  // namespace harness
#endif

// ----------------------------------------------------------------------------- part 3
#if HARNESS_PART == 3
namespace harness {

// the Slotine–Li law as H(q) q̈_r + C(q, q̇) q̇_r + g(q) − K_d s + friction, with H from crba
// (upper triangle, used through a selfadjoint view), C from computeCoriolisMatrix and g from
// computeGeneralizedGravity
void Pin::pass_sl_crba(const double *in, long K, double *out) {
  for (long k = 0; k < K; ++k) {
    const double *x = in + 5 * n * k;
    const CMap q(x, n), qd(x + n, n);
    reference(x);
    pinocchio::crba(model, data, q);
    pinocchio::computeCoriolisMatrix(model, data, q, qd);
    pinocchio::computeGeneralizedGravity(model, data, q);
    tau.noalias() = data.M.selfadjointView<Eigen::Upper>() * qddr;
    tau.noalias() += data.C * qdr;
    tau += data.g;
    damping_and_friction(x + n);
    std::memcpy(out + n * k, tau.data(), sizeof(double) * static_cast<size_t>(n));
  }
}

}  // namespace harness
#endif

// ----------------------------------------------------------------------------- part 4
#if HARNESS_PART == 4
namespace harness {

// computeJointTorqueRegressor(q, q̇, q̈_r)·π − K_d s + friction.  NOT the Slotine–Li law: the
// regressor is Y(q, q̇, q̈) of the inverse dynamics, i.e. it uses q̇_r = q̇.
void Pin::pass_regressor(const double *in, long K, double *out) {
  for (long k = 0; k < K; ++k) {
    const double *x = in + 5 * n * k;
    const CMap q(x, n), qd(x + n, n);
    reference(x);
    pinocchio::computeJointTorqueRegressor(model, data, q, qd, qddr);
    tau.noalias() = data.jointTorqueRegressor * pi;
    damping_and_friction(x + n);
    std::memcpy(out + n * k, tau.data(), sizeof(double) * static_cast<size_t>(n));
  }
}

}  // namespace harness
#endif

// ----------------------------------------------------------------------------- part 1
#if HARNESS_PART == 1
namespace harness {
namespace {

std::vector<double> read_values(std::istringstream &ls, long count, const std::string &key) {
  if (count < 0) throw std::runtime_error("spec: '" + key + "' before 'names'");
  std::vector<double> out(static_cast<size_t>(count));
  for (long i = 0; i < count; ++i)
    if (!(ls >> out[static_cast<size_t>(i)])) throw std::runtime_error("spec: short line '" + key + "'");
  return out;
}

Spec read_spec(const char *path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(std::string("cannot read ") + path);
  Spec s;
  std::string line;
  long n = -1;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "urdf") {
      std::string rest;
      std::getline(ls, rest);
      const size_t b = rest.find_first_not_of(' ');
      s.urdf = b == std::string::npos ? "" : rest.substr(b);
    } else if (key == "lock") {
      std::string j;
      double v;
      if (!(ls >> j >> v)) throw std::runtime_error("spec: bad 'lock' line");
      s.locks.emplace_back(j, v);
    } else if (key == "payload") {
      Spec::Payload p;
      ls >> p.frame;
      const std::vector<double> v = read_values(ls, 16, key);
      std::copy(v.begin(), v.end(), p.v);
      s.payloads.push_back(p);
    } else if (key == "names") {
      ls >> n;
      for (long i = 0; i < n; ++i) {
        std::string nm;
        ls >> nm;
        s.names.push_back(nm);
      }
    } else if (key == "inputs") {
      ls >> s.inputs >> s.K;
    } else if (key == "dt") {
      ls >> s.dt;
    } else if (key == "gamma") {
      ls >> s.gamma;
    } else if (key == "kd") {
      s.kd = read_values(ls, n * n, key);
    } else if (key == "lambda") {
      s.lambda = read_values(ls, n * n, key);
    } else if (key == "coulomb") {
      s.coulomb = read_values(ls, n, key);
    } else if (key == "a0") {
      long m = -1;
      ls >> m;
      s.a0 = read_values(ls, m, key);
    } else if (key == "rounds") {
      ls >> s.rounds;
    } else if (key == "min_passes") {
      ls >> s.min_passes;
    } else if (key == "min_ms") {
      ls >> s.min_ms;
    } else {
      throw std::runtime_error("spec: unknown key '" + key + "'");
    }
  }
  if (n < 1 || s.urdf.empty() || s.kd.empty() || s.lambda.empty() || s.coulomb.empty() || s.inputs.empty() ||
      s.K < 1)
    throw std::runtime_error("spec: incomplete");
  return s;
}

double now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
}

const char *const PIN_IMPL[] = {"pin_rnea", "pin_sl_crba", "pin_sl_rnea_cs", "pin_regressor"};
const int NPIN = 4;

int n_impl() { return ra_count() + NPIN; }

const char *impl_name(int impl) { return impl < ra_count() ? ra_name(impl) : PIN_IMPL[impl - ra_count()]; }

// verify prints the torques of these: the two controllers and every Pinocchio implementation
bool gives_torque(int impl) { return impl <= 1 || impl >= ra_count(); }

void run_pass(Pin &pin, int impl, const double *in, long K, double *out) {
  if (impl < ra_count()) {
    ra_pass(impl, in, K, out);
    return;
  }
  switch (impl - ra_count()) {
    case 0: pin.pass_rnea(in, K, out); break;
    case 1: pin.pass_sl_crba(in, K, out); break;
    case 2: pin.pass_sl_rnea(in, K, out); break;
    default: pin.pass_regressor(in, K, out); break;
  }
}

void reset(int impl) {
  if (impl < ra_count()) ra_reset(impl);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

}  // namespace

Pin::Pin(const Spec &spec) {
  pinocchio::Model full;
  pinocchio::urdf::buildModel(spec.urdf, full);
  std::vector<pinocchio::JointIndex> lock;
  Eigen::VectorXd q_ref = pinocchio::neutral(full);
  for (const auto &l : spec.locks) {
    if (!full.existJointName(l.first)) throw std::runtime_error("no joint " + l.first);
    const pinocchio::JointIndex j = full.getJointId(l.first);
    if (full.nqs[j] != 1) throw std::runtime_error("can only lock 1-dof joints: " + l.first);
    lock.push_back(j);
    q_ref[full.idx_qs[j]] = l.second;
  }
  if (lock.empty())
    model = full;
  else
    pinocchio::buildReducedModel(full, lock, q_ref, model);
  for (const auto &p : spec.payloads) {
    if (!model.existFrame(p.frame)) throw std::runtime_error("no frame " + p.frame);
    const pinocchio::Frame &fr = model.frames[model.getFrameId(p.frame)];
    Eigen::Matrix3d Ic;
    Ic << p.v[4], p.v[7], p.v[8], p.v[7], p.v[5], p.v[9], p.v[8], p.v[9], p.v[6];
    const pinocchio::Inertia I(p.v[0], Eigen::Vector3d(p.v[1], p.v[2], p.v[3]), Ic);
    const pinocchio::SE3 X(pinocchio::rpy::rpyToMatrix(p.v[13], p.v[14], p.v[15]),
                           Eigen::Vector3d(p.v[10], p.v[11], p.v[12]));
    model.inertias[fr.parentJoint] += (fr.placement * X).act(I);
  }
  n = model.nv;
  if (model.nq != model.nv) throw std::runtime_error("the model has joints with nq != nv");
  if (static_cast<long>(spec.names.size()) != n)
    throw std::runtime_error("the Pinocchio model has " + std::to_string(n) + " coordinates, roboadapt " +
                             std::to_string(spec.names.size()));
  for (long i = 0; i < n; ++i) {
    const pinocchio::JointIndex j = static_cast<pinocchio::JointIndex>(i + 1);
    if (model.names[j] != spec.names[static_cast<size_t>(i)] || model.idx_vs[j] != i || model.nvs[j] != 1)
      throw std::runtime_error("joint order differs: Pinocchio " + model.names[j] + ", roboadapt " +
                               spec.names[static_cast<size_t>(i)]);
  }
  data = pinocchio::Data(model);
  typedef Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> RowMajor;
  Kd = Eigen::Map<const RowMajor>(spec.kd.data(), n, n);
  Lambda = Eigen::Map<const RowMajor>(spec.lambda.data(), n, n);
  fv = model.damping;
  fc = CMap(spec.coulomb.data(), n);
  pi.resize(10 * n);
  for (long i = 0; i < n; ++i)
    pi.segment<10>(10 * i) = model.inertias[static_cast<size_t>(i + 1)].toDynamicParameters();
  qt.resize(n);
  qtd.resize(n);
  qdr.resize(n);
  qddr.resize(n);
  s.resize(n);
  tau.resize(n);
}

}  // namespace harness

int main(int argc, char **argv) {
  using namespace harness;
  if (argc != 3 || (std::strcmp(argv[2], "verify") != 0 && std::strcmp(argv[2], "time") != 0)) {
    std::fprintf(stderr, "usage: %s SPEC verify|time\n", argv[0]);
    return 2;
  }
  try {
    const Spec spec = read_spec(argv[1]);
    Pin pin(spec);
    const long n = pin.n, K = spec.K;
    if (ra_n() != n) throw std::runtime_error("the roboadapt controller has another n");
    if (static_cast<long>(spec.a0.size()) != ra_m()) throw std::runtime_error("a0 has the wrong length");
    if (ra_setup(spec.dt, spec.kd.data(), spec.lambda.data(), spec.gamma, spec.a0.data()) != 0)
      throw std::runtime_error("the controllers' init failed");

    std::vector<double> in(static_cast<size_t>(5 * n * K)), out(static_cast<size_t>(n * K));
    {
      FILE *f = std::fopen(spec.inputs.c_str(), "rb");
      const bool ok = f && std::fread(in.data(), sizeof(double), in.size(), f) == in.size();
      if (f) std::fclose(f);
      if (!ok) throw std::runtime_error("cannot read " + spec.inputs);
    }
    double mass = 0.0;
    for (long i = 0; i < n; ++i) mass += pin.pi[10 * i];
    std::printf("model nq %d nv %d njoints %d nframes %d mass %.17g\n", pin.model.nq, pin.model.nv,
                pin.model.njoints, pin.model.nframes, mass);
    for (long i = 1; i <= n; ++i)
      std::printf("joint %s %s damping %.17g\n", pin.model.names[static_cast<size_t>(i)].c_str(),
                  pin.model.joints[static_cast<size_t>(i)].shortname().c_str(), pin.fv[i - 1]);

    if (std::strcmp(argv[2], "verify") == 0) {
      for (int impl = 0; impl < n_impl(); ++impl) {
        if (!gives_torque(impl)) continue;
        for (long k = 0; k < K; ++k) {
          // every sample from the initial state: the adaptive step's torque then uses â(0) too
          reset(impl);
          run_pass(pin, impl, in.data() + 5 * n * k, 1, out.data() + n * k);
        }
        for (long k = 0; k < K; ++k) {
          std::printf("tau %s %ld", impl_name(impl), k);
          for (long i = 0; i < n; ++i) std::printf(" %.17g", out[static_cast<size_t>(n * k + i)]);
          std::printf("\n");
        }
      }
      for (long k = 0; k < K; ++k) {  // â after one adaptive step from â(0), per sample
        ra_reset(1);
        ra_pass(1, in.data() + 5 * n * k, 1, out.data());
        const double *a = ra_estimates(1);
        std::printf("ahat %ld", k);
        for (int j = 0; j < ra_m(); ++j) std::printf(" %.17g", a[j]);
        std::printf("\n");
      }
      return 0;
    }

    // timing: rounds; in each round every implementation in turn (the first one rotates), with
    // passes over the whole buffer until both min_passes and min_ms are reached
    double checksum = 0.0;
    for (int r = 0; r < spec.rounds; ++r) {
      for (int t = 0; t < n_impl(); ++t) {
        const int impl = (t + r) % n_impl();
        std::vector<double> per_call;
        double spent = 0.0;
        reset(impl);
        run_pass(pin, impl, in.data(), K, out.data());  // warm-up pass, not recorded
        while (static_cast<int>(per_call.size()) < spec.min_passes || spent < 1e6 * spec.min_ms) {
          reset(impl);  // every pass starts from the initial state (not timed)
          const double t0 = now_ns();
          run_pass(pin, impl, in.data(), K, out.data());
          const double t1 = now_ns();
          per_call.push_back((t1 - t0) / static_cast<double>(K));
          spent += t1 - t0;
        }
        checksum += out[static_cast<size_t>(n * K - 1)];
        std::printf("round %d %s median %.3f min %.3f passes %zu\n", r, impl_name(impl), median(per_call),
                    *std::min_element(per_call.begin(), per_call.end()), per_call.size());
        std::fflush(stdout);
      }
    }
    std::printf("checksum %.17g\n", checksum);
  } catch (const std::exception &e) {
    std::fprintf(stderr, "pinocchio_harness: %s\n", e.what());
    return 1;
  }
  return 0;
}
#endif
