// bench_main.cpp — per-step latency of deltaest's real-time functions (Google Benchmark), each
// reported as mean and worst case.
//
//   BM_AkfStep           Akf<double>::step, the structured full 9-state filter
//   BM_AkfDecoupledStep  AkfDecoupled<double>::step, three per-joint 3-state filters
//   BM_AkfStepFloat, BM_AkfDecoupledStepFloat  the same two in float (the recording rounded once)
//   BM_AkfStep6, BM_AkfDecoupledStep6  AkfN<double, 6>, AkfDecoupledN<double, 6>: the two on six
//                        joints (18 states), joint j fed the recording's joint j mod 3
//   BM_AkfNaive          bench::AkfNaive<double>::step, the literal dense transcription
//   BM_LfdmStep          Lfdm<double>::step
//   BM_AmbStep           Amb<double>::step (kinematics + a 3×3 LU solve)
//   BM_ControlStep       ControlLoop<double>::step: one full 1 kHz sample (AKF + LFDM + AMB
//                        observing, PD, λ, AKF compensation), 10^6 samples, with p99.9
//   BM_ControlStepPath   the same 10^6 samples, each replayed 5 times from a copy of the loop's
//                        state and timed by its fastest replay: the code path's own worst
//                        case, without the machine's interrupts and preemption
//   BM_ControlStepColdCache  as BM_ControlStepPath, 2000 samples, 3 replays each, with L1 and L2
//                        evicted before every replay (other tasks ran since the last sample)
//   BM_ControlStepEvictionSize/<bytes>  the same for buffers of 16 KiB to 8 MiB (not in
//                        compare.py's set)
//   BM_PlantStep         Plant<double>::step: one T = 1 ms with the default plant (adaptive
//                        Dormand–Prince, default tolerance), counter evals_per_sample
//   BM_PlantStepRk4      the same with RK4 at the default 100 substeps (400 model evaluations),
//                        the baseline
//   BM_Kinematics        DeltaRobot<double>::kinematics: FK + J + J̇
//   BM_MomentumObserverStep  MomentumObserver<double>::step (kinematics, M, Cᵀθ̇, G, a 3×3 LLT)
//   BM_MomentumObserverStep6  MomentumObserverN<double, 6>::step, the model given (6×6 LLT)
//   BM_EsoStep           Eso<double>::step, three 3-state current observers
//   BM_ModelAidedAkfStep ModelAidedAkf<double>::step with the friction model (AKF + model)
//
// Inputs are realistic: one closed-loop run of docs/simulation.md (the paper trajectory, AKF
// compensating, default sensor noise) is recorded once, 4000 samples, and every benchmark cycles
// through it. Each iteration is bracketed by two std::chrono::steady_clock reads (manual timing,
// so the benchmark's own time is the bracketed time), and the counters are
//   mean_ns, max_ns (and p99_9_ns, p50_ns and n_over_5us, the samples at or above the 5 µs
//   budget, for BM_ControlStep and BM_ControlStepPath): the bracketed times minus clock_ns, the
//   median cost of an empty bracket measured at start-up.
// Run:  deltaest_bench --benchmark_format=json  (--benchmark_filter=BM_AkfStep, ...).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <unistd.h>

#include "akf_naive.hpp"
#include "deltaest/sim.hpp"

namespace {

using namespace deltaest;
using V3 = Vec3<double>;
using Clock = std::chrono::steady_clock;

constexpr double kDt = 1e-3;
constexpr int kSamples = 4000;  // two periods of the paper trajectory at 1 kHz
// RK4 steps per sample: the experiments' default (docs/simulation.md, 100 → 400 model evaluations).
const int kSubsteps = SimulationConfig<double>().plant.substeps;

// ---- the recorded closed-loop run ----------------------------------------------------------

struct Sample {
  V3 theta, dtheta;  // true joint state at t_k
  MeasVec<double> z;  // [θ_m; θ̇_m]
  V3 accel;           // measured platform acceleration
  V3 tau_prev;        // torque held over [t_{k−1}, t_k]
  V3 theta_d;         // desired angles
  ControlInput<double> in;
};

std::vector<Sample> record() {
  const DeltaRobot<double> robot;
  const Friction<double> friction;
  const Trajectory<double> trajectory(robot,
                                      TrajectoryConfig<double>::defaults(TrajectoryKind::kPaper));
  Plant<double> plant(robot, friction, kDt, kSubsteps);
  ControlLoopConfig<double> cc;
  cc.compensation = Compensation::kAkf;
  ControlLoop<double> loop(robot, kDt, cc);
  V3 theta0;
  if (trajectory.initial_theta(theta0) != Status::kOk ||
      plant.set_state(theta0, V3::Zero()) != Status::kOk) {
    throw std::runtime_error("bench: bad initial pose");
  }
  std::vector<Sample> out(kSamples);
  Sensors<double> sensors(SensorConfig<double>(), kDt, /*seed=*/1, plant.theta());
  for (int k = 0; k < kSamples; ++k) {
    Sample& s = out[std::size_t(k)];
    s.tau_prev = loop.applied_torque();
    if (k > 0 && plant.step(s.tau_prev) != Status::kOk) throw std::runtime_error("bench: plant");
    V3 dd;
    KinematicsData<double> kin;
    TrajectoryPoint<double> ref;
    if (plant.acceleration(s.tau_prev, dd, kin) != Status::kOk ||
        trajectory.evaluate(k * kDt, ref) != Status::kOk) {
      throw std::runtime_error("bench: model");
    }
    s.theta = plant.theta();
    s.dtheta = plant.dtheta();
    sensors.read(s.theta, s.dtheta, dd, kin, s.in);
    s.z << s.in.theta, s.in.dtheta;
    s.accel = s.in.accel;
    s.theta_d = ref.theta;
    s.in.theta_d = s.theta_d;
    V3 tau;
    if (loop.step(s.in, tau) != Status::kOk) throw std::runtime_error("bench: control");
  }
  return out;
}

const std::vector<Sample>& data() {
  static const std::vector<Sample> d = record();
  return d;
}

// ---- timing --------------------------------------------------------------------------------

/// Median cost [ns] of an empty bracket `t0 = now(); t1 = now();`.
double clock_overhead_ns() {
  static const double overhead = [] {
    std::vector<std::int64_t> d(200000);
    for (auto& x : d) {
      const auto t0 = Clock::now();
      const auto t1 = Clock::now();
      x = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
    }
    std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
    return double(d[d.size() / 2]);
  }();
  return overhead;
}

/// The budget of one control step: 0.5 % of the 1 ms sample.
constexpr double kBudgetNs = 5000;

/// Sets p50_ns, p99_9_ns and n_over_5us (the samples at or over kBudgetNs) from per-sample times
/// [ns] already net of the clock overhead (reordered in place).
void set_distribution(benchmark::State& state, std::vector<float>& net_ns) {
  if (net_ns.empty()) return;
  const auto quantile = [&](double q) {
    const std::size_t i = std::min(net_ns.size() - 1, std::size_t(q * double(net_ns.size())));
    std::nth_element(net_ns.begin(), net_ns.begin() + std::ptrdiff_t(i), net_ns.end());
    return double(net_ns[i]);
  };
  state.counters["p50_ns"] = quantile(0.5);
  state.counters["p99_9_ns"] = quantile(0.999);
  state.counters["n_over_5us"] = double(std::count_if(
      net_ns.begin(), net_ns.end(), [](float t) { return double(t) >= kBudgetNs; }));
}

/// Runs `body(k)` once per benchmark iteration, k cycling through the recording, timing each call
/// alone; `after(k)` runs outside the bracket. Sets the counters described at the top.
template <typename Body, typename After>
void run_timed(benchmark::State& state, Body&& body, After&& after, bool percentiles) {
  const double overhead = clock_overhead_ns();
  const auto net = [&](double ns) { return std::max(0.0, ns - overhead); };
  std::vector<float> times;
  if (percentiles) times.reserve(std::size_t(state.max_iterations));
  const std::size_t n = data().size();
  std::size_t k = 0;
  double sum = 0, worst = 0;
  std::int64_t count = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    body(k);
    const auto t1 = Clock::now();
    const double ns = double(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
    state.SetIterationTime(ns * 1e-9);
    sum += ns;
    worst = std::max(worst, ns);
    ++count;
    if (percentiles) times.push_back(float(net(ns)));
    after(k);
    if (++k == n) k = 0;
  }
  if (count == 0) return;
  state.counters["mean_ns"] = net(sum / double(count));
  state.counters["max_ns"] = net(worst);
  state.counters["clock_ns"] = overhead;
  if (percentiles) set_distribution(state, times);
}

template <typename Body>
void run_timed(benchmark::State& state, Body&& body, bool percentiles = false) {
  run_timed(state, std::forward<Body>(body), [](std::size_t) {}, percentiles);
}

// ---- the benchmarks ------------------------------------------------------------------------

/// Times a fresh `Filter`'s step over the inputs z[k], u[k] (one per recorded sample).
template <typename Filter, typename Z, typename U>
void time_akf_steps(benchmark::State& state, const std::vector<Z>& z, const std::vector<U>& u) {
  Filter akf;
  run_timed(state, [&](std::size_t k) {
    const Status s = akf.step(z[k], u[k]);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(akf.x().data());
    benchmark::ClobberMemory();
  });
}

/// One AKF-like filter's step over the recording (the full, the decoupled or the naive AKF).
/// In float the recording is rounded once, before the timing.
template <typename Filter>
void run_akf(benchmark::State& state) {
  using S = typename std::decay_t<decltype(std::declval<Filter>().x())>::Scalar;
  std::vector<MeasVec<S>> z;
  std::vector<Vec3<S>> u;
  for (const auto& s : data()) {
    z.push_back(s.z.template cast<S>());
    u.push_back(s.tau_prev.template cast<S>());
  }
  time_akf_steps<Filter>(state, z, u);
}

void BM_AkfStep(benchmark::State& state) { run_akf<Akf<double>>(state); }
BENCHMARK(BM_AkfStep)->UseManualTime();

/// An AKF on N joints stepped over the recording, joint j taking the Delta's joint j mod 3.
template <typename Filter>
void run_akf_joints(benchmark::State& state) {
  constexpr int n = Filter::kJointCount;
  std::vector<typename Filter::MVec> z(data().size());
  std::vector<typename Filter::JVec> u(data().size());
  for (std::size_t k = 0; k < data().size(); ++k) {
    for (int j = 0; j < n; ++j) {
      z[k](j) = data()[k].z(j % kJoints);
      z[k](n + j) = data()[k].z(kJoints + j % kJoints);
      u[k](j) = data()[k].tau_prev(j % kJoints);
    }
  }
  time_akf_steps<Filter>(state, z, u);
}

void BM_AkfStep6(benchmark::State& state) { run_akf_joints<AkfN<double, 6>>(state); }
BENCHMARK(BM_AkfStep6)->UseManualTime();

void BM_AkfDecoupledStep6(benchmark::State& state) {
  run_akf_joints<AkfDecoupledN<double, 6>>(state);
}
BENCHMARK(BM_AkfDecoupledStep6)->UseManualTime();

void BM_AkfDecoupledStep(benchmark::State& state) { run_akf<AkfDecoupled<double>>(state); }
BENCHMARK(BM_AkfDecoupledStep)->UseManualTime();

void BM_AkfStepFloat(benchmark::State& state) { run_akf<Akf<float>>(state); }
BENCHMARK(BM_AkfStepFloat)->UseManualTime();

void BM_AkfDecoupledStepFloat(benchmark::State& state) { run_akf<AkfDecoupled<float>>(state); }
BENCHMARK(BM_AkfDecoupledStepFloat)->UseManualTime();

void BM_AkfNaive(benchmark::State& state) { run_akf<bench::AkfNaive<double>>(state); }
BENCHMARK(BM_AkfNaive)->UseManualTime();

void BM_LfdmStep(benchmark::State& state) {
  const auto& d = data();
  Lfdm<double> lfdm;
  run_timed(state, [&](std::size_t k) {
    const Status s = lfdm.step(d[k].in.dtheta, d[k].tau_prev);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(lfdm.estimate().data());
    benchmark::ClobberMemory();
  });
}
BENCHMARK(BM_LfdmStep)->UseManualTime();

void BM_AmbStep(benchmark::State& state) {
  const auto& d = data();
  const DeltaRobot<double> robot;
  Amb<double> amb(robot);
  run_timed(state, [&](std::size_t k) {
    const Status s = amb.step(d[k].in.theta, d[k].in.dtheta, d[k].accel, d[k].tau_prev);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(amb.estimate().data());
    benchmark::ClobberMemory();
  });
}
BENCHMARK(BM_AmbStep)->UseManualTime();

/// The loop every BM_ControlStep* benchmark runs: default configuration, AKF compensating.
ControlLoop<double> akf_control_loop() {
  ControlLoopConfig<double> cc;
  cc.compensation = Compensation::kAkf;
  return ControlLoop<double>(DeltaRobot<double>(), kDt, cc);
}

void BM_ControlStep(benchmark::State& state) {
  const auto& d = data();
  ControlLoop<double> loop = akf_control_loop();
  V3 tau = V3::Zero();
  run_timed(
      state,
      [&](std::size_t k) {
        const Status s = loop.step(d[k].in, tau);
        benchmark::DoNotOptimize(s);
        benchmark::DoNotOptimize(tau.data());
        benchmark::ClobberMemory();
      },
      /*percentiles=*/true);
}
BENCHMARK(BM_ControlStep)->UseManualTime()->Iterations(1000000);

/// One iteration per recorded sample k: `replays` times, `before()` runs and then loop.step is
/// replayed from a fresh copy of the loop's state, each replay timed alone; the fastest replay is
/// the sample's time. Then the loop advances by one ordinary step. Sets mean_ns, max_ns,
/// clock_ns, worst_sample (the iteration of max_ns) and, if `distribution`, p50_ns, p99_9_ns
/// and n_over_5us.
template <typename Before>
void run_replayed(benchmark::State& state, int replays, Before&& before, bool distribution) {
  const auto& d = data();
  ControlLoop<double> loop = akf_control_loop();
  const double overhead = clock_overhead_ns();
  std::vector<float> times;
  times.reserve(std::size_t(state.max_iterations));
  double sum = 0, worst = 0;
  std::int64_t worst_sample = 0;
  std::size_t k = 0;
  V3 tau = V3::Zero();
  for (auto _ : state) {
    double fastest = std::numeric_limits<double>::infinity();
    for (int r = 0; r < replays; ++r) {
      ControlLoop<double> replay(loop);
      before();
      benchmark::ClobberMemory();
      V3 tau_replay;
      const auto t0 = Clock::now();
      const Status s = replay.step(d[k].in, tau_replay);
      const auto t1 = Clock::now();
      benchmark::DoNotOptimize(s);
      benchmark::DoNotOptimize(tau_replay.data());
      benchmark::ClobberMemory();
      fastest = std::min(
          fastest, double(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count()));
    }
    state.SetIterationTime(fastest * 1e-9);
    const double net = std::max(0.0, fastest - overhead);
    if (net > worst) {
      worst = net;
      worst_sample = std::int64_t(times.size());
    }
    sum += net;
    times.push_back(float(net));
    const Status s = loop.step(d[k].in, tau);
    benchmark::DoNotOptimize(s);
    if (++k == d.size()) k = 0;
  }
  if (times.empty()) return;
  state.counters["mean_ns"] = sum / double(times.size());
  state.counters["max_ns"] = worst;
  state.counters["clock_ns"] = overhead;
  state.counters["worst_sample"] = double(worst_sample);
  state.counters["replays"] = replays;
  if (distribution) set_distribution(state, times);
}

void BM_ControlStepPath(benchmark::State& state) {
  // The execution time of the control step's own code path, without the machine's interference:
  // each of the 10^6 samples replayed 5 times from a copy of the loop's state, the fastest kept.
  // Interrupts, preemption and vCPU steal, which almost never hit the same sample five times in
  // a row, drop out; anything that depends on the data (branches, the failure paths, the AKF's
  // adaptation) stays, since every replay of a sample takes the same path. Caches are warm, as
  // in BM_ControlStep.
  run_replayed(state, 5, [] {}, /*distribution=*/true);
}
BENCHMARK(BM_ControlStepPath)->UseManualTime()->Iterations(1000000);

/// Bytes written before each replay of BM_ControlStepColdCache: four times the L2 cache, so
/// that the loop's data and code are evicted from L1 and L2 (the L3 of a server may keep them).
std::size_t eviction_bytes() {
  long l2 = -1;
#if defined(_SC_LEVEL2_CACHE_SIZE)
  l2 = sysconf(_SC_LEVEL2_CACHE_SIZE);
#endif
  return std::size_t(l2 > 0 ? 4 * l2 : 8L << 20);
}

/// run_replayed(state, 3, ...) with `bytes` written through before every replay.
void run_evicted(benchmark::State& state, std::size_t bytes) {
  std::vector<unsigned char> junk(bytes, 1);
  run_replayed(
      state, 3,
      [&] {
        for (std::size_t i = 0; i < junk.size(); i += 64) {
          junk[i] = static_cast<unsigned char>(junk[i] + 1);
        }
      },
      /*distribution=*/false);
  state.counters["eviction_bytes"] = double(junk.size());
}

void BM_ControlStepColdCache(benchmark::State& state) {
  // BM_ControlStepPath with cold caches: before each of 3 replays of a sample a buffer of
  // eviction_bytes() is written through, as if other tasks had run on the core since the last
  // sample. 2000 samples, since each costs three buffer sweeps.
  run_evicted(state, eviction_bytes());
}
BENCHMARK(BM_ControlStepColdCache)->UseManualTime()->Iterations(2000);

void BM_ControlStepEvictionSize(benchmark::State& state) {
  // Where the cold-cache time goes: BM_ControlStepColdCache with the buffer size as argument
  // [bytes], from a third of a typical L1d to four times a typical L2 (docs/realtime.md).
  // Not part of bench/compare.py's set; run it with --benchmark_filter=EvictionSize.
  run_evicted(state, std::size_t(state.range(0)));
}
BENCHMARK(BM_ControlStepEvictionSize)
    ->UseManualTime()
    ->Iterations(2000)
    ->Arg(16 << 10)
    ->Arg(256 << 10)
    ->Arg(1 << 20)
    ->Arg(8 << 20);

void run_plant(benchmark::State& state, const PlantConfig<double>& config) {
  // The plant under PD control following the recorded reference; only plant.step is timed.
  const auto& d = data();
  const DeltaRobot<double> robot;
  const Friction<double> friction;
  Plant<double> plant(robot, friction, kDt, config);
  if (plant.set_state(d[0].theta, d[0].dtheta) != Status::kOk) {
    state.SkipWithError("set_state failed");
    return;
  }
  PdController<double> pd;
  V3 tau = d[0].tau_prev;
  run_timed(
      state,
      [&](std::size_t) {
        const Status s = plant.step(tau);
        benchmark::DoNotOptimize(s);
        benchmark::ClobberMemory();
      },
      [&](std::size_t k) { pd.step(d[(k + 1) % d.size()].theta_d - plant.theta(), tau); },
      false);
  state.counters["evals_per_sample"] =
      double(plant.stats().evaluations) / double(std::max<std::int64_t>(state.iterations(), 1));
}

void BM_PlantStep(benchmark::State& state) {
  run_plant(state, PlantConfig<double>{});  // the default plant
}
BENCHMARK(BM_PlantStep)->UseManualTime();

void BM_PlantStepRk4(benchmark::State& state) {
  PlantConfig<double> config;
  config.integrator = Integrator::kRk4;
  config.substeps = kSubsteps;
  run_plant(state, config);
}
BENCHMARK(BM_PlantStepRk4)->UseManualTime();

void BM_Kinematics(benchmark::State& state) {
  const auto& d = data();
  const DeltaRobot<double> robot;
  KinematicsData<double> kin;
  run_timed(state, [&](std::size_t k) {
    const Status s = robot.kinematics(d[k].theta, d[k].dtheta, kin);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(kin.Jdot.data());
    benchmark::ClobberMemory();
  });
}
BENCHMARK(BM_Kinematics)->UseManualTime();

// ---- the observers beyond the paper (docs/estimators.md) -------------------------------------

void BM_MomentumObserverStep(benchmark::State& state) {
  const auto& d = data();
  MomentumObserver<double> observer(MomentumObserverConfig<double>(), DeltaRobot<double>(), kDt);
  run_timed(state, [&](std::size_t k) {
    const Status s = observer.step(d[k].in.theta, d[k].in.dtheta, d[k].tau_prev);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(observer.estimate().data());
    benchmark::ClobberMemory();
  });
}
BENCHMARK(BM_MomentumObserverStep)->UseManualTime();

/// The momentum observer on the caller's model for six joints: the model (a coupled constant M,
/// a C that moves with θ̇, G) is made before the timing, so the time is the observer's alone
/// (M, C θ̇ and Cᵀθ̇, a 6×6 LLT); joint j takes the Delta's joint j mod 3.
void BM_MomentumObserverStep6(benchmark::State& state) {
  using F = MomentumObserverN<double, 6>;
  const auto& d = data();
  std::vector<F::JVec> w(d.size()), tau(d.size());
  std::vector<F::JMat> C(d.size());
  for (std::size_t k = 0; k < d.size(); ++k) {
    for (int j = 0; j < 6; ++j) {
      w[k](j) = d[k].in.dtheta(j % kJoints);
      tau[k](j) = d[k].tau_prev(j % kJoints);
    }
    C[k] = F::JMat::Constant(1e-3 * w[k](0));
  }
  F::JMat M = F::JMat::Constant(1e-3);
  M.diagonal().array() += DeltaRobot<double>().nominal_inertia();
  const F::JVec G = F::JVec::Constant(0.5);
  F observer(MomentumObserverConfig<double, 6>(), DeltaRobot<double>().nominal_inertia(), kDt);
  run_timed(state, [&](std::size_t k) {
    const Status s = observer.step(w[k], tau[k], M, C[k], G);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(observer.estimate().data());
    benchmark::ClobberMemory();
  });
}
BENCHMARK(BM_MomentumObserverStep6)->UseManualTime();

void BM_EsoStep(benchmark::State& state) {
  const auto& d = data();
  Eso<double> eso(EsoConfig<double>(), DeltaRobot<double>().nominal_inertia(), kDt);
  run_timed(state, [&](std::size_t k) {
    const Status s = eso.step(d[k].in.theta, d[k].tau_prev);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(eso.estimate().data());
    benchmark::ClobberMemory();
  });
}
BENCHMARK(BM_EsoStep)->UseManualTime();

void BM_ModelAidedAkfStep(benchmark::State& state) {
  const auto& d = data();
  const Friction<double> friction;
  ModelAidedAkf<double> filter(AkfConfig<double>(), DeltaRobot<double>(), kDt, &friction);
  run_timed(state, [&](std::size_t k) {
    const Status s = filter.step(d[k].z, d[k].tau_prev);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(filter.estimate().data());
    benchmark::ClobberMemory();
  });
}
BENCHMARK(BM_ModelAidedAkfStep)->UseManualTime();

}  // namespace

#ifndef DELTAEST_BENCH_BUILD_TYPE
#define DELTAEST_BENCH_BUILD_TYPE "unknown"
#endif
#ifndef DELTAEST_BENCH_ARCH_FLAGS
#define DELTAEST_BENCH_ARCH_FLAGS ""
#endif

int main(int argc, char** argv) {
  data();  // record before any timing
  benchmark::AddCustomContext("deltaest_version", DELTAEST_VERSION);
  benchmark::AddCustomContext("deltaest_build_type", DELTAEST_BENCH_BUILD_TYPE);
  benchmark::AddCustomContext("deltaest_arch_flags", *DELTAEST_BENCH_ARCH_FLAGS
                                                         ? DELTAEST_BENCH_ARCH_FLAGS
                                                         : "none (portable baseline)");
#if defined(__VERSION__)
  benchmark::AddCustomContext("deltaest_compiler", __VERSION__);
#endif
  benchmark::AddCustomContext("deltaest_clock_overhead_ns", std::to_string(clock_overhead_ns()));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
