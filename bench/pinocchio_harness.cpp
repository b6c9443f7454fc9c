// pinocchio_harness.cpp -- timing and verification harness of bench/bench_pinocchio.py.
//
// Compiled once per run (g++ -std=c++17 -O2 -DNDEBUG, no -march: the compiler's generic
// target) and linked, per robot variant, with a small C adapter (ra_* below) that
// bench_pinocchio.py writes from its RA_ADAPTER template and compiles, together with the
// sources roboadapt generated, with roboadapt's own CFLAGS.  Every implementation is called
// the same way: a tight loop over the same pre-generated input samples, timed per pass over
// the whole buffer with clock_gettime(CLOCK_MONOTONIC).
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
//                                   (a rigid load, added to the inertia of the frame's joint)
//   names N NAME...                 expected joint (coordinate) order, checked
//   inputs PATH K                   K samples of (q, qd, q_d, qd_d, qdd_d), 5N doubles each
//   dt V | gamma V | kd N*N values | lambda N*N values | a0 M values
//   coulomb N values                (Coulomb friction; viscous comes from model.damping)
//   rounds R | min_passes P | min_ms T
//
// The Pinocchio model is built in C++ from the URDF: pinocchio::urdf::buildModel, then
// pinocchio::buildReducedModel with the locked joints at their values.  The template
// algorithms are instantiated in this translation unit (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
// is not defined), so they are compiled with the flags above, like roboadapt's C.
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/math.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

extern "C" {
// the roboadapt side (C adapter around the generated <robot>_slotine_li and
// <robot>_slotine_li_gradient controllers); which = 0: law only, 1: law + adaptation
int ra_n(void);
int ra_m(void);
int ra_setup(double dt, const double *Kd, const double *Lambda, double gamma, const double *a0);
void ra_reset(int which);
void ra_pass(int which, const double *in, long K, double *tau_out);
const double *ra_estimates(int which);
}

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
typedef Eigen::Map<const VectorXd> CMap;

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

std::vector<double> read_values(std::istringstream &ls, long count, const std::string &key) {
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
      s.urdf = rest.substr(rest.find_first_not_of(' '));
    } else if (key == "lock") {
      std::string j;
      double v;
      ls >> j >> v;
      s.locks.emplace_back(j, v);
    } else if (key == "payload") {
      Spec::Payload p;
      ls >> p.frame;
      std::vector<double> v = read_values(ls, 16, key);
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
      long m;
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
  if (n < 1 || s.kd.empty() || s.lambda.empty() || s.coulomb.empty() || s.inputs.empty() || s.K < 1)
    throw std::runtime_error("spec: incomplete");
  return s;
}

double now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
}

// The Pinocchio implementations: one object holding the model, its data and every buffer,
// so that nothing is allocated inside the timed loops.
struct Pin {
  pinocchio::Model model;
  pinocchio::Data data;
  long n;
  MatrixXd Kd, Lambda;
  VectorXd fv, fc, pi;  // viscous (model.damping), Coulomb, stacked dynamic parameters
  VectorXd qt, qtd, qdr, qddr, s, tau;

  explicit Pin(const Spec &spec) {
    pinocchio::Model full;
    pinocchio::urdf::buildModel(spec.urdf, full);
    std::vector<pinocchio::JointIndex> lock;
    VectorXd q_ref = pinocchio::neutral(full);
    for (const auto &l : spec.locks) {
      if (!full.existJointName(l.first)) throw std::runtime_error("no joint " + l.first);
      const pinocchio::JointIndex j = full.getJointId(l.first);
      lock.push_back(j);
      if (full.nqs[j] != 1) throw std::runtime_error("can only lock 1-dof joints: " + l.first);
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
    Kd = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> >(
        spec.kd.data(), n, n);
    Lambda = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> >(
        spec.lambda.data(), n, n);
    fv = model.damping;
    fc = CMap(spec.coulomb.data(), n);
    pi.resize(10 * n);
    for (long i = 0; i < n; ++i) pi.segment<10>(10 * i) = model.inertias[static_cast<size_t>(i + 1)].toDynamicParameters();
    qt.resize(n); qtd.resize(n); qdr.resize(n); qddr.resize(n); s.resize(n); tau.resize(n);
  }

  // q̃, q̃̇, q̇_r = q̇_d − Λq̃, q̈_r = q̈_d − Λq̃̇, s = q̇ − q̇_r (as the generated controller)
  template <class V>
  void reference(const V &q, const V &qd, const V &q_d, const V &qd_d, const V &qdd_d) {
    qt = q - q_d;
    qtd = qd - qd_d;
    qdr = qd_d;
    qdr.noalias() -= Lambda * qt;
    qddr = qdd_d;
    qddr.noalias() -= Lambda * qtd;
    s = qd - qdr;
  }

  template <class V>
  void friction_and_damping(const V &qd) {
    tau.noalias() -= Kd * s;
    for (long i = 0; i < n; ++i) tau[i] += fv[i] * qd[i] + fc[i] * static_cast<double>((qd[i] > 0.0) - (qd[i] < 0.0));
  }

  // 0: rnea(q, q̇, q̈_d), Pinocchio's inverse dynamics (no friction, no reference signals)
  void pass_rnea(const double *in, long K, double *out) {
    for (long k = 0; k < K; ++k) {
      const double *x = in + 5 * n * k;
      pinocchio::rnea(model, data, CMap(x, n), CMap(x + n, n), CMap(x + 4 * n, n));
      std::memcpy(out + n * k, data.tau.data(), sizeof(double) * static_cast<size_t>(n));
    }
  }

  // 1: the Slotine–Li law by crba + computeCoriolisMatrix + computeGeneralizedGravity
  void pass_sl_crba(const double *in, long K, double *out) {
    for (long k = 0; k < K; ++k) {
      const double *x = in + 5 * n * k;
      const CMap q(x, n), qd(x + n, n);
      reference(q, qd, CMap(x + 2 * n, n), CMap(x + 3 * n, n), CMap(x + 4 * n, n));
      pinocchio::crba(model, data, q);
      pinocchio::computeCoriolisMatrix(model, data, q, qd);
      pinocchio::computeGeneralizedGravity(model, data, q);
      tau.noalias() = data.M.selfadjointView<Eigen::Upper>() * qddr;
      tau.noalias() += data.C * qdr;
      tau += data.g;
      friction_and_damping(qd);
      std::memcpy(out + n * k, tau.data(), sizeof(double) * static_cast<size_t>(n));
    }
  }

  // 2: the same law as rnea(q, q̇, q̈_r) − C(q, q̇) s  (since C q̇_r = C q̇ − C s)
  void pass_sl_rnea(const double *in, long K, double *out) {
    for (long k = 0; k < K; ++k) {
      const double *x = in + 5 * n * k;
      const CMap q(x, n), qd(x + n, n);
      reference(q, qd, CMap(x + 2 * n, n), CMap(x + 3 * n, n), CMap(x + 4 * n, n));
      pinocchio::rnea(model, data, q, qd, qddr);
      pinocchio::computeCoriolisMatrix(model, data, q, qd);
      tau = data.tau;
      tau.noalias() -= data.C * s;
      friction_and_damping(qd);
      std::memcpy(out + n * k, tau.data(), sizeof(double) * static_cast<size_t>(n));
    }
  }

  // 3: computeJointTorqueRegressor(q, q̇, q̈_r)·π − K_d s + friction.  NOT the Slotine–Li law:
  // the regressor is Y(q, q̇, q̈) of the inverse dynamics, i.e. it uses q̇_r = q̇.
  void pass_regressor(const double *in, long K, double *out) {
    for (long k = 0; k < K; ++k) {
      const double *x = in + 5 * n * k;
      const CMap q(x, n), qd(x + n, n);
      reference(q, qd, CMap(x + 2 * n, n), CMap(x + 3 * n, n), CMap(x + 4 * n, n));
      pinocchio::computeJointTorqueRegressor(model, data, q, qd, qddr);
      tau.noalias() = data.jointTorqueRegressor * pi;
      friction_and_damping(qd);
      std::memcpy(out + n * k, tau.data(), sizeof(double) * static_cast<size_t>(n));
    }
  }
};

const char *const IMPL[] = {"ra_law", "ra_adaptive", "pin_rnea", "pin_sl_crba", "pin_sl_rnea_cs", "pin_regressor"};
const int NIMPL = 6;

void run_pass(Pin &pin, int impl, const double *in, long K, double *out) {
  switch (impl) {
    case 0: ra_pass(0, in, K, out); break;
    case 1: ra_pass(1, in, K, out); break;
    case 2: pin.pass_rnea(in, K, out); break;
    case 3: pin.pass_sl_crba(in, K, out); break;
    case 4: pin.pass_sl_rnea(in, K, out); break;
    default: pin.pass_regressor(in, K, out); break;
  }
}

void reset(int impl) {
  if (impl == 0 || impl == 1) ra_reset(impl);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 3 || (std::strcmp(argv[2], "verify") != 0 && std::strcmp(argv[2], "time") != 0)) {
    std::fprintf(stderr, "usage: %s SPEC verify|time\n", argv[0]);
    return 2;
  }
  try {
    const Spec spec = read_spec(argv[1]);
    Pin pin(spec);
    const long n = pin.n, K = spec.K;
    if (ra_n() != n) throw std::runtime_error("roboadapt controller has a different n");
    if (static_cast<long>(spec.a0.size()) != ra_m()) throw std::runtime_error("a0 has the wrong length");
    if (ra_setup(spec.dt, spec.kd.data(), spec.lambda.data(), spec.gamma, spec.a0.data()) != 0)
      throw std::runtime_error("controller init failed");

    std::vector<double> in(static_cast<size_t>(5 * n * K)), out(static_cast<size_t>(n * K));
    {
      FILE *f = std::fopen(spec.inputs.c_str(), "rb");
      if (!f || std::fread(in.data(), sizeof(double), in.size(), f) != in.size())
        throw std::runtime_error("cannot read " + spec.inputs);
      std::fclose(f);
    }
    std::printf("model nq %d nv %d njoints %d nframes %d\n", pin.model.nq, pin.model.nv, pin.model.njoints,
                pin.model.nframes);
    for (long i = 1; i <= n; ++i)
      std::printf("joint %s %s damping %.17g\n", pin.model.names[static_cast<size_t>(i)].c_str(),
                  pin.model.joints[static_cast<size_t>(i)].shortname().c_str(), pin.fv[i - 1]);

    if (std::strcmp(argv[2], "verify") == 0) {
      for (int impl = 0; impl < NIMPL; ++impl) {
        for (long k = 0; k < K; ++k) {
          // every sample from the initial state: the adaptive step's torque then uses â(0) too
          reset(impl);
          run_pass(pin, impl, in.data() + 5 * n * k, 1, out.data() + n * k);
        }
        for (long k = 0; k < K; ++k) {
          std::printf("tau %s %ld", IMPL[impl], k);
          for (long i = 0; i < n; ++i) std::printf(" %.17g", out[static_cast<size_t>(n * k + i)]);
          std::printf("\n");
        }
      }
      // â after one adaptive step from â(0), per sample
      for (long k = 0; k < K; ++k) {
        ra_reset(1);
        ra_pass(1, in.data() + 5 * n * k, 1, out.data());
        const double *a = ra_estimates(1);
        std::printf("ahat %ld", k);
        for (int j = 0; j < ra_m(); ++j) std::printf(" %.17g", a[j]);
        std::printf("\n");
      }
      return 0;
    }

    // timing: rounds; in each round every implementation in turn (the starting one rotates),
    // passes over the whole buffer until min_passes and min_ms are both reached
    double checksum = 0.0;
    for (int r = 0; r < spec.rounds; ++r) {
      for (int t = 0; t < NIMPL; ++t) {
        const int impl = (t + r) % NIMPL;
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
        std::printf("round %d %s median %.3f min %.3f passes %zu\n", r, IMPL[impl], median(per_call),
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
