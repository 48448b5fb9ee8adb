// control_loop.cpp — a 1 kHz Delta-robot control loop written against deltaest's C++ API:
// sensor read → disturbance estimators → PD controller with adaptive compensation → actuator.
//
// The robot is the simulated Plant (the full model of eq. 1 with the friction of eq. 36, RK4), the
// sensors add SplitMix64 Gaussian noise as in docs/simulation.md. The program runs the paper's
// trajectory twice — PD alone, then PD + AKF compensation scaled by λ (eq. 35) — and prints the
// RMS tracking error of both and the worst time the controller side took for one sample.
//
//   control_loop [--duration SECONDS] [--paced]
//
// --paced sleeps until each 1 ms deadline, as a real controller would (the run then takes
// `duration` of wall time); by default the loop runs as fast as it can.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "deltaest/sim.hpp"

namespace {

using namespace deltaest;
using V3 = Vec3<double>;
using Clock = std::chrono::steady_clock;

constexpr double kDt = 1e-3;                     // 1 kHz
constexpr double kSettle = 1.0;                  // s: the RMS skips the start from home

struct Summary {
  V3 rms = V3::Zero();       // RMS of θ_d − θ per joint over t ≥ kSettle [rad]
  double worst_us = 0;       // worst controller-side time of one sample [µs]
  double mean_us = 0;
  long samples = 0;
  bool ok = false;
};

Summary run(Compensation compensation, double duration, bool paced) {
  const DeltaRobot<double> robot;  // Table 2
  const Friction<double> friction;  // Table 3
  const Trajectory<double> trajectory(robot,
                                      TrajectoryConfig<double>::defaults(TrajectoryKind::kPaper));
  ControlLoopConfig<double> config;  // Table 4 AKF, σ = 5 LFDM, PD k_p = 25, k_d = 1, N = 100
  config.compensation = compensation;
  ControlLoop<double> controller(robot, kDt, config);
  Plant<double> plant(robot, friction, kDt, SimulationConfig<double>().plant.substeps);  // h = 10 µs

  Summary out;
  V3 theta0;
  if (trajectory.initial_theta(theta0) != Status::kOk ||
      plant.set_state(theta0, V3::Zero()) != Status::kOk) {
    std::fprintf(stderr, "cannot place the robot at its initial pose\n");
    return out;
  }
  // The sensor side (encoder, backward-difference velocity, accelerometer, with the noise of
  // docs/simulation.md), read from the simulated plant; on a real robot this is the fieldbus read.
  Sensors<double> sensors(SensorConfig<double>(), kDt, /*seed=*/1, plant.theta());
  const long n = std::lround(duration / kDt);
  V3 sum_sq = V3::Zero();
  long counted = 0;
  double total_us = 0;
  V3 tau = V3::Zero();
  auto deadline = Clock::now();
  for (long k = 0; k < n; ++k) {
    const double t = double(k) * kDt;
    // The physics between two samples (a real robot does this by itself).
    if (k > 0 && plant.step(tau) != Status::kOk) {
      std::fprintf(stderr, "plant failed at t = %.3f s\n", t);
      return out;
    }
    TrajectoryPoint<double> ref;
    if (trajectory.evaluate(t, ref) != Status::kOk) {
      std::fprintf(stderr, "trajectory leaves the workspace at t = %.3f s\n", t);
      return out;
    }

    // ---- one control sample: read, estimate, control, actuate ----
    const auto t0 = Clock::now();
    V3 ddtheta;
    KinematicsData<double> kin;
    if (plant.acceleration(tau, ddtheta, kin) != Status::kOk) return out;
    ControlInput<double> in;
    sensors.read(plant.theta(), plant.dtheta(), ddtheta, kin, in);
    in.theta_d = ref.theta;
    V3 command;
    const Status s = controller.step(in, command);  // AKF, LFDM, AMB observe; PD + λ ζ̂
    if (s != Status::kOk) {
      std::fprintf(stderr, "control step failed at t = %.3f s: %s\n", t, to_string(s));
      return out;
    }
    tau = command;  // actuator write
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
    // ---------------------------------------------------------------

    out.worst_us = std::max(out.worst_us, us);
    total_us += us;
    if (t >= kSettle) {
      sum_sq += (ref.theta - plant.theta()).cwiseAbs2();
      ++counted;
    }
    if (paced) {
      deadline += std::chrono::microseconds(1000);
      std::this_thread::sleep_until(deadline);
    }
  }
  out.samples = n;
  out.mean_us = total_us / double(n);
  out.rms = (sum_sq / double(std::max(counted, 1L))).cwiseSqrt();
  out.ok = counted > 0;
  return out;
}

void print(const char* name, const Summary& s) {
  std::printf("  %-22s RMS error [mrad]  %8.4f %8.4f %8.4f   (norm %8.4f)\n", name,
              1e3 * s.rms(0), 1e3 * s.rms(1), 1e3 * s.rms(2), 1e3 * s.rms.norm());
}

}  // namespace

int main(int argc, char** argv) {
  double duration = 10.0;
  bool paced = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--duration") == 0 && i + 1 < argc) {
      duration = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--paced") == 0) {
      paced = true;
    } else {
      std::fprintf(stderr, "usage: %s [--duration SECONDS] [--paced]\n", argv[0]);
      return 2;
    }
  }
  if (!(duration > kSettle)) {
    std::fprintf(stderr, "--duration must exceed %.1f s\n", kSettle);
    return 2;
  }

  std::printf("deltaest %s: 1 kHz control loop, paper trajectory, %.1f s, RMS over t >= %.1f s\n",
              DELTAEST_VERSION, duration, kSettle);
  const Summary none = run(Compensation::kNone, duration, paced);
  const Summary akf = run(Compensation::kAkf, duration, paced);
  if (!none.ok || !akf.ok) return 1;
  print("PD alone", none);
  print("PD + AKF compensation", akf);
  const double worst = std::max(none.worst_us, akf.worst_us);
  std::printf("  control step (sensor read .. actuator write): mean %.2f us, worst %.2f us "
              "over %ld samples (budget 1000 us)\n",
              0.5 * (none.mean_us + akf.mean_us), worst, none.samples + akf.samples);
  // One line for scripts (tests/test_install.py reads it).
  std::printf("summary: rms_pd=%.9e rms_akf=%.9e worst_step_us=%.3f\n", none.rms.norm(),
              akf.rms.norm(), worst);
  return 0;
}
