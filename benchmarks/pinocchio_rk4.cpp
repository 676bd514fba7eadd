// Pinocchio's forward dynamics (pinocchio::aba, C++) in the RK4 rollout that bench_mujoco.py's
// "plant" floor runs in numba: a third engine's figure for the same physics, with no Python in
// the loop. Built and run by `bench_mujoco.py --pinocchio-cpp` (headers of the `pin` and
// `cmeel-eigen` wheels, g++ -O3 -march=native: the fastest build this machine gives Pinocchio).
//
// usage: pinocchio_rk4 MODEL N TS ROUNDS q0_1 ... q0_n
// MODEL: the pinocchio::Model of the URDF in Pinocchio's text archive (Python's
// pinocchio.buildModelFromUrdf(...).saveToText(MODEL): the wheels carry no urdfdom headers)
// prints, one per line, the process CPU seconds of ROUNDS rollouts of N RK4 steps of TS from rest
// at q0 with zero torque (one warm-up rollout first), then the final q of the last rollout.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include <cstdio>
#include <cstdlib>
#include <ctime>

static double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s MODEL N TS ROUNDS q0...\n", argv[0]);
    return 2;
  }
  pinocchio::Model model;
  model.loadFromText(argv[1]);
  pinocchio::Data data(model);
  const long N = std::atol(argv[2]);
  const double h = std::atof(argv[3]);
  const int rounds = std::atoi(argv[4]);
  const int n = model.nv;
  if (argc != 5 + n || model.nq != n) {
    std::fprintf(stderr, "expected %d initial joint angles\n", n);
    return 2;
  }
  Eigen::VectorXd q0(n);
  for (int j = 0; j < n; ++j) q0[j] = std::atof(argv[5 + j]);
  const Eigen::VectorXd tau = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd q(n), v(n), qs(n), v2(n), v3(n), v4(n), k1(n), k2(n), k3(n), k4(n);
  for (int r = -1; r < rounds; ++r) {
    q = q0;
    v.setZero();
    const double c0 = cpu_seconds();
    for (long k = 0; k < N; ++k) {
      k1 = pinocchio::aba(model, data, q, v, tau);
      qs = q + 0.5 * h * v;
      v2 = v + 0.5 * h * k1;
      k2 = pinocchio::aba(model, data, qs, v2, tau);
      qs = q + 0.5 * h * v2;
      v3 = v + 0.5 * h * k2;
      k3 = pinocchio::aba(model, data, qs, v3, tau);
      qs = q + h * v3;
      v4 = v + h * k3;
      k4 = pinocchio::aba(model, data, qs, v4, tau);
      q += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4);
      v += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    const double c1 = cpu_seconds();
    if (r >= 0) std::printf("%.9f\n", c1 - c0);
  }
  for (int j = 0; j < n; ++j) std::printf("%.17g%c", q[j], j + 1 < n ? ' ' : '\n');
  return 0;
}
