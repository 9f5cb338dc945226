// pinocchio's side of scripts/bench_dynamics.sh: median and p99 time per
// call (ns) of the algorithms in core/benches/common/mod.rs, as JSON on stdout.
//
//   bench ROBOT.urdf STATE.txt CONTACT_FRAME [BATCHES [CASE N]]
//
// With CASE and N, calls that case N times, untimed, and prints nothing (for
// `valgrind --tool=callgrind`, like `bench_dynamics --profile CASE N`).
//
// STATE.txt is written by `bench_dynamics --state-out`: stride's q (one angle
// per continuous joint), v, a, q1, one vector per line. Continuous joints are
// converted to pinocchio's (cos, sin). Timing matches
// core/examples/bench_dynamics.rs: warm up 50 ms, batches of calls of at
// least 20 us, median and p99 over BATCHES batches.

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Clock = std::chrono::steady_clock;

// Keeps the optimiser from dropping a result.
template <typename T> inline void keep(const T &x) { asm volatile("" : : "g"(&x) : "memory"); }

static std::vector<double> read_line(std::istream &in) {
  std::string line;
  std::getline(in, line);
  std::istringstream s(line);
  std::vector<double> out;
  double x;
  while (s >> x) out.push_back(x);
  return out;
}

// stride's q (nq_stride) to pinocchio's (continuous joints as cos, sin).
static Eigen::VectorXd to_pinocchio_q(const pin::Model &model, const std::vector<double> &qs) {
  Eigen::VectorXd q(model.nq);
  size_t k = 0;
  for (pin::JointIndex j = 1; j < (pin::JointIndex)model.njoints; ++j) {
    const int iq = model.idx_qs[j], nq = model.nqs[j], nv = model.nvs[j];
    if (nq == 2 && nv == 1) {  // revolute unbounded
      q[iq] = std::cos(qs.at(k));
      q[iq + 1] = std::sin(qs.at(k));
      k += 1;
    } else {
      for (int i = 0; i < nq; ++i) q[iq + i] = qs.at(k++);
    }
  }
  if (k != qs.size()) throw std::runtime_error("state: q has the wrong size for this model");
  return q;
}

// {median, p99} over the batches of the time per call, in ns.
static std::pair<double, double> time_ns(const std::function<void()> &run, int batches) {
  auto warm = Clock::now();
  while (Clock::now() - warm < std::chrono::milliseconds(50)) run();
  long reps = 1;
  for (;; reps *= 2) {
    auto t = Clock::now();
    for (long i = 0; i < reps; ++i) run();
    if (Clock::now() - t >= std::chrono::microseconds(20) || reps >= (1L << 20)) break;
  }
  std::vector<double> per_call(batches);
  for (int b = 0; b < batches; ++b) {
    auto t = Clock::now();
    for (long i = 0; i < reps; ++i) run();
    per_call[b] = std::chrono::duration<double, std::nano>(Clock::now() - t).count() / reps;
  }
  std::sort(per_call.begin(), per_call.end());
  return {per_call[per_call.size() / 2], per_call[per_call.size() * 99 / 100]};
}

int main(int argc, char **argv) {
  if (argc < 4) {
    std::cerr << "usage: bench ROBOT.urdf STATE.txt CONTACT_FRAME [BATCHES [CASE N]]\n";
    return 2;
  }
  const int batches = argc > 4 ? std::atoi(argv[4]) : 2000;
  pin::Model model;
  pin::urdf::buildModel(argv[1], pin::JointModelFreeFlyer(), model);
  pin::Data data(model);

  std::ifstream state(argv[2]);
  const Eigen::VectorXd q = to_pinocchio_q(model, read_line(state));
  const std::vector<double> vs = read_line(state), as = read_line(state);
  const Eigen::VectorXd q1 = to_pinocchio_q(model, read_line(state));
  if ((int)vs.size() != model.nv || (int)as.size() != model.nv) throw std::runtime_error("state: v or a has the wrong size");
  const Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXd>(vs.data(), model.nv);
  const Eigen::VectorXd a = Eigen::Map<const Eigen::VectorXd>(as.data(), model.nv);

  // stride's frames are URDF links: pinocchio's BODY frames (a link may share
  // its name with its joint's frame).
  if (!model.existFrame(argv[3], pin::BODY)) throw std::runtime_error(std::string("no body frame ") + argv[3]);
  const pin::FrameIndex frame = model.getFrameId(argv[3], pin::BODY);
  pin::Data::Matrix6x jac = pin::Data::Matrix6x::Zero(6, model.nv);
  Eigen::VectorXd out_q(model.nq), out_v(model.nv);

  // Same order and names as CASES in core/benches/common/mod.rs.
  const std::vector<std::pair<std::string, std::function<void()>>> cases = {
      {"fk+frames", [&] { pin::forwardKinematics(model, data, q); pin::updateFramePlacements(model, data); }},
      {"joint jacobians", [&] { keep(pin::computeJointJacobians(model, data, q)); }},
      {"frame jacobian", [&] { pin::getFrameJacobian(model, data, frame, pin::LOCAL_WORLD_ALIGNED, jac); keep(jac); }},
      {"crba", [&] { keep(pin::crba(model, data, q)); }},
      {"crba, both triangles", [&] {
         pin::crba(model, data, q);
         data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
         keep(data.M);
       }},
      {"rnea", [&] { keep(pin::rnea(model, data, q, v, a)); }},
      {"nle", [&] { keep(pin::nonLinearEffects(model, data, q, v)); }},
      {"gravity", [&] { keep(pin::computeGeneralizedGravity(model, data, q)); }},
      {"com", [&] { keep(pin::centerOfMass(model, data, q, false)); }},
      {"com + J_com", [&] { keep(pin::jacobianCenterOfMass(model, data, q)); }},
      {"ccrba", [&] { keep(pin::ccrba(model, data, q, v)); }},
      {"dccrba", [&] { keep(pin::dccrba(model, data, q, v)); }},
      {"integrate", [&] { pin::integrate(model, q, v, out_q); keep(out_q); }},
      {"difference", [&] { pin::difference(model, q, q1, out_v); keep(out_v); }},
  };

  if (argc > 6) {
    const auto it = std::find_if(cases.begin(), cases.end(), [&](const auto &c) { return c.first == argv[5]; });
    if (it == cases.end()) throw std::runtime_error(std::string("no case ") + argv[5]);
    pin::computeJointJacobians(model, data, q);
    pin::updateFramePlacements(model, data);
    for (long n = std::atol(argv[6]), i = 0; i < n; ++i) it->second();
    return 0;
  }
  std::printf("{\n  \"library\": \"pinocchio %s\",\n  \"robot\": \"%s\",\n  \"nq\": %d,\n  \"nv\": %d,\n  \"contact_frame\": \"%s\",\n  \"median_ns\": {\n",
              PINOCCHIO_VERSION, model.name.c_str(), model.nq, model.nv, argv[3]);
  std::vector<std::pair<double, double>> times;
  for (const auto &c : cases) {
    // getFrameJacobian reads data.J and data.oMi: fill them first.
    pin::computeJointJacobians(model, data, q);
    pin::updateFramePlacements(model, data);
    times.push_back(time_ns(c.second, batches));
  }
  for (size_t i = 0; i < cases.size(); ++i)
    std::printf("    \"%s\": %.2f%s\n", cases[i].first.c_str(), times[i].first, i + 1 < cases.size() ? "," : "");
  std::printf("  },\n  \"p99_ns\": {\n");
  for (size_t i = 0; i < cases.size(); ++i)
    std::printf("    \"%s\": %.2f%s\n", cases[i].first.c_str(), times[i].second, i + 1 < cases.size() ? "," : "");
  // Cross-check that both sides ran the same robot at the same state.
  pin::centerOfMass(model, data, q);
  pin::rnea(model, data, q, v, a);
  std::printf("  },\n  \"check\": {\"com\": [%.17g, %.17g, %.17g], \"tau_norm\": %.17g}\n}\n", data.com[0][0], data.com[0][1],
              data.com[0][2], data.tau.norm());
  return 0;
}
