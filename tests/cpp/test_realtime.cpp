// test_realtime.cpp — the real-time guarantees of docs/realtime.md, for double and float: no heap
// allocation in any per-sample function (10^5 calls each), bit-identical results from two fresh
// objects fed the same inputs, noexcept on every step function, and the float build of the
// estimators against the double build on the same data.
//
// Allocation is detected three independent ways, all armed only around the calls under test:
//  1. counting replacements of the global operator new / new[] / delete / delete[] (plain,
//     sized, aligned and nothrow forms) in this test binary;
//  2. on glibc (without AddressSanitizer), counting replacements of malloc / calloc / realloc /
//     free / aligned_alloc / posix_memalign / memalign that forward to glibc's __libc_* entry
//     points. Eigen's heap path (internal::aligned_malloc) calls std::malloc, not operator new,
//     so (1) alone would miss a dynamic-size Eigen temporary;
//  3. Eigen's own runtime check: EIGEN_RUNTIME_NO_MALLOC, defined before any Eigen include, and
//     Eigen::internal::set_is_malloc_allowed(false) while armed. That check is an eigen_assert,
//     which NDEBUG (the Release build) compiles out, so this TU defines eigen_assert to record
//     the failure instead of aborting (the functions under test are noexcept; nothing may throw).
//
// ODR note: EIGEN_RUNTIME_NO_MALLOC and the eigen_assert below change the bodies of Eigen's
// inline functions in this TU (an is_malloc_allowed() check, active assertions); the library
// compiles the same inline functions without them. The linker keeps one copy of each; the copies
// differ only in checks that never fire on correct code, which is acceptable in a test binary.
// This file is therefore its own executable, deltaest_realtime_tests (tests/cpp/CMakeLists.txt):
// linked with other test files, the linker kept their unchecked copy of the out-of-line
// Eigen::internal::aligned_malloc of an AVX build, and (3) went blind. Even so, (3) watches only
// the Eigen code compiled in this TU — the members of the model, the estimators, the controller
// and the plant, which the libraries instantiate explicitly (extern template), are compiled
// without it — while (1) and (2) see every allocation,
// wherever it was compiled. The AllocationProbe tests show that each of the three really fires
// on an allocation.
#define EIGEN_RUNTIME_NO_MALLOC

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
/// Called by eigen_assert in this TU; records instead of aborting (defined below).
void record_eigen_assert(const char* expr, const char* file, int line) noexcept;
}  // namespace
#define eigen_assert(x) \
  ((x) ? static_cast<void>(0) : record_eigen_assert(#x, __FILE__, __LINE__))

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "deltaest/sim.hpp"

// =============================================================================================
// Allocation counters and the replacement allocation functions (global scope, as required)
// =============================================================================================

namespace {

std::atomic<bool> g_armed{false};
std::atomic<long> g_new_calls{0};
std::atomic<long> g_delete_calls{0};
std::atomic<long> g_malloc_calls{0};
std::atomic<long> g_free_calls{0};
std::atomic<long> g_eigen_asserts{0};
const char* g_first_eigen_assert = nullptr;

inline bool armed() noexcept { return g_armed.load(std::memory_order_relaxed); }
inline void note(std::atomic<long>& counter) noexcept {
  if (armed()) counter.fetch_add(1, std::memory_order_relaxed);
}

void record_eigen_assert(const char* expr, const char* /*file*/, int /*line*/) noexcept {
  if (g_eigen_asserts.fetch_add(1, std::memory_order_relaxed) == 0) g_first_eigen_assert = expr;
}

}  // namespace

// AddressSanitizer brings its own malloc and free; replacing them as well would hand memory that
// its runtime allocated (its strdup, for one) to glibc's free. Under ASan (-DDELTAEST_SANITIZE)
// detector (2) is therefore left out; (1) and (3) stay, and ASan watches the heap itself.
#if defined(__SANITIZE_ADDRESS__)
#define DELTAEST_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DELTAEST_TEST_ASAN 1
#endif
#endif

#if defined(__GLIBC__) && !defined(DELTAEST_TEST_ASAN)
// glibc's malloc entry points under their internal names: the replacements below forward to them.
extern "C" {
void* __libc_malloc(std::size_t size) noexcept;
void* __libc_calloc(std::size_t count, std::size_t size) noexcept;
void* __libc_realloc(void* ptr, std::size_t size) noexcept;
void __libc_free(void* ptr) noexcept;
void* __libc_memalign(std::size_t alignment, std::size_t size) noexcept;

void* malloc(std::size_t size) noexcept {
  note(g_malloc_calls);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  note(g_malloc_calls);
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) noexcept {
  note(g_malloc_calls);
  return __libc_realloc(ptr, size);
}
void free(void* ptr) noexcept {
  if (ptr != nullptr) note(g_free_calls);
  __libc_free(ptr);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  note(g_malloc_calls);
  return __libc_memalign(alignment, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  note(g_malloc_calls);
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  note(g_malloc_calls);
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return 22;  // EINVAL
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}  // extern "C"

namespace {
void* raw_alloc(std::size_t size) noexcept { return __libc_malloc(size == 0 ? 1 : size); }
void* raw_aligned_alloc(std::size_t size, std::size_t alignment) noexcept {
  return __libc_memalign(alignment, size == 0 ? 1 : size);
}
void raw_free(void* ptr) noexcept { __libc_free(ptr); }
constexpr bool kCountsMalloc = true;
constexpr const char* kMallocNotCounted = "";
}  // namespace
#else
namespace {
void* raw_alloc(std::size_t size) noexcept { return std::malloc(size == 0 ? 1 : size); }
void* raw_aligned_alloc(std::size_t size, std::size_t alignment) noexcept {
  const std::size_t rounded = (size + alignment - 1) / alignment * alignment;
  return std::aligned_alloc(alignment, rounded == 0 ? alignment : rounded);
}
void raw_free(void* ptr) noexcept { std::free(ptr); }
constexpr bool kCountsMalloc = false;
#if defined(DELTAEST_TEST_ASAN)
constexpr const char* kMallocNotCounted =
    "malloc is not replaced under AddressSanitizer, which provides malloc itself";
#else
constexpr const char* kMallocNotCounted = "malloc is counted on glibc only";
#endif
}  // namespace
#endif

void* operator new(std::size_t size) {
  note(g_new_calls);
  if (void* p = raw_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  note(g_new_calls);
  if (void* p = raw_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  note(g_new_calls);
  return raw_alloc(size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  note(g_new_calls);
  return raw_alloc(size);
}
void* operator new(std::size_t size, std::align_val_t al) {
  note(g_new_calls);
  if (void* p = raw_aligned_alloc(size, static_cast<std::size_t>(al))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t al) {
  note(g_new_calls);
  if (void* p = raw_aligned_alloc(size, static_cast<std::size_t>(al))) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  note(g_new_calls);
  return raw_aligned_alloc(size, static_cast<std::size_t>(al));
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  note(g_new_calls);
  return raw_aligned_alloc(size, static_cast<std::size_t>(al));
}

namespace {
void counted_delete(void* ptr) noexcept {
  if (ptr != nullptr) note(g_delete_calls);
  raw_free(ptr);
}
}  // namespace

void operator delete(void* p) noexcept { counted_delete(p); }
void operator delete[](void* p) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  counted_delete(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  counted_delete(p);
}

namespace deltaest {
namespace {

// =============================================================================================
// The probe
// =============================================================================================

/// What happened on the heap while the probe was armed.
struct AllocationCounts {
  long news = 0, deletes = 0, mallocs = 0, frees = 0, eigen_asserts = 0;
  const char* first_eigen_assert = nullptr;

  bool none() const noexcept {
    return news == 0 && deletes == 0 && mallocs == 0 && frees == 0 && eigen_asserts == 0;
  }
  friend std::ostream& operator<<(std::ostream& os, const AllocationCounts& c) {
    os << "operator new: " << c.news << ", operator delete: " << c.deletes
       << ", malloc family: " << c.mallocs << ", free: " << c.frees
       << ", Eigen assertions: " << c.eigen_asserts;
    if (c.first_eigen_assert != nullptr) os << " (first: " << c.first_eigen_assert << ")";
    return os;
  }
};

/// Arms all three detectors on construction; finish() disarms and returns the counts. Nothing
/// that allocates (gtest assertions, output) may run between the two.
class AllocationProbe {
 public:
  AllocationProbe() noexcept {
    for (auto* c : {&g_new_calls, &g_delete_calls, &g_malloc_calls, &g_free_calls,
                    &g_eigen_asserts}) {
      c->store(0, std::memory_order_relaxed);
    }
    g_first_eigen_assert = nullptr;
    Eigen::internal::set_is_malloc_allowed(false);
    g_armed.store(true, std::memory_order_seq_cst);
  }
  AllocationProbe(const AllocationProbe&) = delete;
  AllocationProbe& operator=(const AllocationProbe&) = delete;
  ~AllocationProbe() { disarm(); }

  AllocationCounts finish() noexcept {
    disarm();
    AllocationCounts c;
    c.news = g_new_calls.load();
    c.deletes = g_delete_calls.load();
    c.mallocs = g_malloc_calls.load();
    c.frees = g_free_calls.load();
    c.eigen_asserts = g_eigen_asserts.load();
    c.first_eigen_assert = g_first_eigen_assert;
    return c;
  }

 private:
  static void disarm() noexcept {
    g_armed.store(false, std::memory_order_seq_cst);
    Eigen::internal::set_is_malloc_allowed(true);
  }
};

/// Calls `f(k)` for k = 0 … calls−1 with the probe armed; returns what the heap saw.
template <typename F>
AllocationCounts count_allocations(int calls, F&& f) {
  AllocationProbe probe;
  for (int k = 0; k < calls; ++k) f(k);
  return probe.finish();
}

/// Keeps results observable so the optimiser cannot drop an inlined call.
volatile double g_sink = 0;
void* volatile g_escape = nullptr;
template <typename Derived>
void consume(const Eigen::MatrixBase<Derived>& m) noexcept {
  g_sink = g_sink + static_cast<double>(m.coeff(0, 0));
}

constexpr int kNoAllocCalls = 100000;      // 10^5 calls of every per-sample function
constexpr int kDeterminismSteps = 10000;   // 10^4 steps of every stateful object
constexpr int kRecordedSamples = 2000;     // one 2 s period of the paper trajectory at 1 kHz
constexpr int kPlantSubsteps = 10;         // RK4 substeps of the Plant under test

// =============================================================================================
// Realistic inputs: one period of the paper's closed-loop experiment, recorded once in double
// =============================================================================================

template <typename Scalar>
struct Sample {
  using V3 = Vec3<Scalar>;
  V3 theta, dtheta;      ///< true joint state at t_k [rad, rad/s]
  V3 p;                  ///< FK(θ) [m]
  V3 theta_m, dtheta_m;  ///< encoder angle and noisy backward-difference velocity
  V3 accel;              ///< noisy platform acceleration [m/s²]
  V3 theta_d;            ///< desired joint angles [rad]
  V3 tau_prev;           ///< torque held over [t_{k−1}, t_k] [N·m]
  MeasVec<Scalar> z;     ///< [θ_m; θ̇_m], the AKF measurement
  V3 e;                  ///< tracking error θ_d − θ_m [rad]

  template <typename To>
  Sample<To> cast() const {
    Sample<To> s;
    s.theta = theta.template cast<To>();
    s.dtheta = dtheta.template cast<To>();
    s.p = p.template cast<To>();
    s.theta_m = theta_m.template cast<To>();
    s.dtheta_m = dtheta_m.template cast<To>();
    s.accel = accel.template cast<To>();
    s.theta_d = theta_d.template cast<To>();
    s.tau_prev = tau_prev.template cast<To>();
    s.z = z.template cast<To>();
    s.e = e.template cast<To>();
    return s;
  }
};

/// The loop of docs/simulation.md (AKF compensating, default sensors and substeps, seed 7),
/// recorded.
std::vector<Sample<double>> record_closed_loop() {
  using V3 = Vec3<double>;
  const double dt = 1e-3;
  const DeltaRobot<double> robot;
  const Friction<double> friction;
  const Trajectory<double> trajectory(robot,
                                      TrajectoryConfig<double>::defaults(TrajectoryKind::kPaper));
  Plant<double> plant(robot, friction, dt, SimulationConfig<double>().plant.substeps);
  ControlLoopConfig<double> cc;
  cc.compensation = Compensation::kAkf;
  ControlLoop<double> loop(robot, dt, cc);

  V3 theta0;
  if (trajectory.initial_theta(theta0) != Status::kOk ||
      plant.set_state(theta0, V3::Zero()) != Status::kOk) {
    throw std::runtime_error("record_closed_loop: bad initial pose");
  }
  std::vector<Sample<double>> out(kRecordedSamples);
  Sensors<double> sensors(SensorConfig<double>(), dt, /*seed=*/7, plant.theta());
  for (int k = 0; k < kRecordedSamples; ++k) {
    Sample<double>& s = out[std::size_t(k)];
    s.tau_prev = loop.applied_torque();
    if (k > 0 && plant.step(s.tau_prev) != Status::kOk) {
      throw std::runtime_error("record_closed_loop: plant step failed");
    }
    V3 dd;
    KinematicsData<double> kin;
    TrajectoryPoint<double> ref;
    if (plant.acceleration(s.tau_prev, dd, kin) != Status::kOk ||
        trajectory.evaluate(k * dt, ref) != Status::kOk) {
      throw std::runtime_error("record_closed_loop: model failed");
    }
    s.theta = plant.theta();
    s.dtheta = plant.dtheta();
    s.p = kin.p;
    ControlInput<double> in;
    sensors.read(s.theta, s.dtheta, dd, kin, in);
    in.theta_d = ref.theta;
    s.theta_m = in.theta;
    s.dtheta_m = in.dtheta;
    s.accel = in.accel;
    s.theta_d = ref.theta;
    s.z << s.theta_m, s.dtheta_m;
    s.e = s.theta_d - s.theta_m;
    V3 tau;
    if (loop.step(in, tau) != Status::kOk) {
      throw std::runtime_error("record_closed_loop: control step failed");
    }
  }
  return out;
}

/// The recording in `Scalar` (float: every value rounded once from the double recording).
template <typename Scalar>
const std::vector<Sample<Scalar>>& recorded() {
  static const std::vector<Sample<Scalar>> data = [] {
    const std::vector<Sample<double>> d = record_closed_loop();
    std::vector<Sample<Scalar>> s;
    s.reserve(d.size());
    for (const auto& x : d) s.push_back(x.template cast<Scalar>());
    return s;
  }();
  return data;
}

template <typename Scalar>
ControlInput<Scalar> control_input(const Sample<Scalar>& s) noexcept {
  ControlInput<Scalar> in;
  in.theta = s.theta_m;
  in.dtheta = s.dtheta_m;
  in.accel = s.accel;
  in.theta_d = s.theta_d;
  return in;
}

/// The sample time of the recording, T = 1 ms.
template <typename Scalar>
constexpr Scalar kDt = Scalar(1e-3);

template <typename Scalar>
ControlLoopConfig<Scalar> akf_compensation(bool decoupled) {
  ControlLoopConfig<Scalar> c;
  c.compensation = Compensation::kAkf;
  c.akf_decoupled = decoupled;
  return c;
}

template <typename A, typename B>
bool same_bits(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) noexcept {
  static_assert(std::is_same_v<typename A::Scalar, typename B::Scalar>);
  return a.size() == b.size() &&
         std::memcmp(a.derived().data(), b.derived().data(),
                     sizeof(typename A::Scalar) * std::size_t(a.size())) == 0;
}

// =============================================================================================
// The probe itself can fail: each detector fires on a real allocation
// =============================================================================================

TEST(AllocationProbe, CountsOperatorNew) {
  volatile std::size_t n = 64;
  AllocationProbe probe;
  int* p = new int[n];
  g_escape = p;
  delete[] p;
  const AllocationCounts c = probe.finish();
  EXPECT_EQ(c.news, 1) << c;
  EXPECT_EQ(c.deletes, 1) << c;
}

TEST(AllocationProbe, CountsStdVector) {
  volatile std::size_t n = 10;
  AllocationProbe probe;
  {
    std::vector<double> v(n, 1.0);
    g_escape = v.data();
  }
  const AllocationCounts c = probe.finish();
  EXPECT_GE(c.news, 1) << c;
  EXPECT_FALSE(c.none());
}

TEST(AllocationProbe, CountsMallocAndEigenDynamicTemporaries) {
  volatile int n = 9;
  AllocationProbe probe;
  {
    const Eigen::VectorXd v = Eigen::VectorXd::Constant(n, 2.0);
    g_sink = g_sink + v.sum();
  }
  const AllocationCounts c = probe.finish();
  // Eigen's heap path is std::malloc → seen by the malloc counter (glibc) and by Eigen's check.
  if (kCountsMalloc) {
    EXPECT_GE(c.mallocs, 1) << c;
  }
  EXPECT_GE(c.eigen_asserts, 1) << c;
  EXPECT_FALSE(c.none());
}

TEST(AllocationProbe, CountsAllocationsMadeInsideSharedLibraries) {
  // strdup allocates inside libc.so: the replacement malloc is seen from there too (glibc), the
  // same way operator new is seen from inside libstdc++.so.
  if (!kCountsMalloc) GTEST_SKIP() << kMallocNotCounted;
  AllocationProbe probe;
  char* copy = strdup("allocated by libc");
  g_escape = copy;
  std::free(copy);
  const AllocationCounts c = probe.finish();
  EXPECT_EQ(c.mallocs, 1) << c;
  EXPECT_EQ(c.frees, 1) << c;
}

TEST(AllocationProbe, QuietWhenNothingAllocates) {
  volatile double x = 1.5;
  const AllocationCounts c = count_allocations(1000, [&](int k) {
    Eigen::Matrix<double, 9, 9> m = Eigen::Matrix<double, 9, 9>::Constant(x + k);
    consume(m * m);
  });
  EXPECT_TRUE(c.none()) << c;
}

// =============================================================================================
// No heap allocation in any per-sample function, 10^5 calls each, double and float
// =============================================================================================

template <typename Scalar>
class Realtime : public ::testing::Test {
 protected:
  using V3 = Vec3<Scalar>;
  using M3 = Mat3<Scalar>;
  Realtime() : data(recorded<Scalar>()) {}

  const Sample<Scalar>& at(int k) const noexcept { return data[std::size_t(k) % data.size()]; }

  const std::vector<Sample<Scalar>>& data;
  const DeltaRobot<Scalar> robot;
  const Friction<Scalar> friction;
  int ok = 0;  // calls that returned Status::kOk: proves the calls did their real work
};

using Scalars = ::testing::Types<double, float>;
TYPED_TEST_SUITE(Realtime, Scalars);

// Each test: fresh objects built outside the probe, 10^5 calls inside it, then every counter must
// be zero and every call must have succeeded (an early-out error path would prove nothing).
#define EXPECT_ALLOCATION_FREE(counts)                   \
  do {                                                   \
    const AllocationCounts c_ = (counts);                \
    EXPECT_TRUE(c_.none()) << c_;                        \
    EXPECT_EQ(this->ok, kNoAllocCalls) << "calls that returned kOk"; \
  } while (0)

TYPED_TEST(Realtime, InverseKinematicsAllocatesNothing) {
  typename TestFixture::V3 theta;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.ik(this->at(k).p, theta) == Status::kOk;
    consume(theta);
  }));
}

TYPED_TEST(Realtime, ForwardKinematicsAllocatesNothing) {
  typename TestFixture::V3 p;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.fk(this->at(k).theta, p) == Status::kOk;
    consume(p);
  }));
}

TYPED_TEST(Realtime, JacobianAllocatesNothing) {
  typename TestFixture::M3 J;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.jacobian(this->at(k).theta, J) == Status::kOk;
    consume(J);
  }));
}

TYPED_TEST(Realtime, JacobianDotAllocatesNothing) {
  typename TestFixture::M3 Jdot;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.jacobian_dot(this->at(k).theta, this->at(k).dtheta, Jdot) == Status::kOk;
    consume(Jdot);
  }));
}

TYPED_TEST(Realtime, KinematicsAllocatesNothing) {
  KinematicsData<TypeParam> kin;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.kinematics(this->at(k).theta, this->at(k).dtheta, kin) == Status::kOk;
    consume(kin.Jdot);
  }));
}

TYPED_TEST(Realtime, MassMatrixAllocatesNothing) {
  typename TestFixture::M3 M;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.mass_matrix(this->at(k).theta, M) == Status::kOk;
    consume(M);
  }));
}

TYPED_TEST(Realtime, CoriolisAllocatesNothing) {
  typename TestFixture::M3 C;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.coriolis(this->at(k).theta, this->at(k).dtheta, C) == Status::kOk;
    consume(C);
  }));
}

TYPED_TEST(Realtime, GravityAllocatesNothing) {
  typename TestFixture::V3 G;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += this->robot.gravity(this->at(k).theta, G) == Status::kOk;
    consume(G);
  }));
}

TYPED_TEST(Realtime, ForwardDynamicsWithFrictionAllocatesNothing) {
  typename TestFixture::V3 dd;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    const auto& s = this->at(k);
    this->ok +=
        this->robot.forward_dynamics(s.theta, s.dtheta, s.tau_prev, this->friction, dd) ==
        Status::kOk;
    consume(dd);
  }));
}

TYPED_TEST(Realtime, FrictionTorqueAllocatesNothing) {
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    consume(this->friction.torque(this->at(k).dtheta_m));
    ++this->ok;
  }));
}

TYPED_TEST(Realtime, AkfStepAllocatesNothing) {
  Akf<TypeParam> akf;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += akf.step(this->at(k).z, this->at(k).tau_prev) == Status::kOk;
    consume(akf.estimate());
  }));
}

TYPED_TEST(Realtime, AkfPredictAllocatesNothing) {
  Akf<TypeParam> akf;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += akf.predict(this->at(k).tau_prev) == Status::kOk;
    consume(akf.x());
  }));
}

TYPED_TEST(Realtime, AkfDecoupledStepAllocatesNothing) {
  AkfDecoupled<TypeParam> akf;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += akf.step(this->at(k).z, this->at(k).tau_prev) == Status::kOk;
    consume(akf.estimate());
  }));
}

TYPED_TEST(Realtime, AkfDecoupledPredictAllocatesNothing) {
  AkfDecoupled<TypeParam> akf;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += akf.predict(this->at(k).tau_prev) == Status::kOk;
    consume(akf.x());
  }));
}

TYPED_TEST(Realtime, LfdmStepAllocatesNothing) {
  Lfdm<TypeParam> lfdm;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += lfdm.step(this->at(k).dtheta_m, this->at(k).tau_prev) == Status::kOk;
    consume(lfdm.estimate());
  }));
}

TYPED_TEST(Realtime, AmbStepAllocatesNothing) {
  Amb<TypeParam> amb(this->robot);
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    const auto& s = this->at(k);
    this->ok += amb.step(s.theta_m, s.dtheta_m, s.accel, s.tau_prev) == Status::kOk;
    consume(amb.estimate());
  }));
}

TYPED_TEST(Realtime, MomentumObserverStepAllocatesNothing) {
  MomentumObserver<TypeParam> observer;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    const auto& s = this->at(k);
    this->ok += observer.step(s.theta_m, s.dtheta_m, s.tau_prev) == Status::kOk;
    consume(observer.estimate());
  }));
}

TYPED_TEST(Realtime, EsoStepAllocatesNothing) {
  Eso<TypeParam> eso;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += eso.step(this->at(k).theta_m, this->at(k).tau_prev) == Status::kOk;
    consume(eso.estimate());
  }));
}

TYPED_TEST(Realtime, ModelAidedAkfStepAllocatesNothing) {
  ModelAidedAkf<TypeParam> filter;
  ASSERT_EQ(filter.configure(AkfConfig<TypeParam>(), this->robot, TypeParam(1e-3), &this->friction),
            Status::kOk);
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += filter.step(this->at(k).z, this->at(k).tau_prev) == Status::kOk;
    consume(filter.estimate());
  }));
}

TYPED_TEST(Realtime, PdControllerStepAllocatesNothing) {
  PdController<TypeParam> pd;
  typename TestFixture::V3 tau = TestFixture::V3::Zero();
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += pd.step(this->at(k).e, tau) == Status::kOk;
    consume(tau);
  }));
}

TYPED_TEST(Realtime, ConfigureAllocatesNothing) {
  // configure() is what firmware calls at start-up instead of the throwing constructors: it must
  // not touch the heap either, on success or on a rejected value (every other call is bad).
  using S = TypeParam;
  const DeltaRobot<S> robot;
  ControlLoop<S> loop;
  DeltaRobot<S> model;
  ControlLoopConfig<S> good, bad;
  bad.akf.n_r = S(1);
  DeltaParams<S> bad_params;
  bad_params.la = S(-1);
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls / 2, [&](int k) {
    const bool ok = k % 2 == 0;  // two checks per call: this->ok counts kNoAllocCalls in all
    this->ok += (loop.configure(robot, kDt<S>, ok ? good : bad) == Status::kOk) == ok;
    this->ok += (model.configure(ok ? DeltaParams<S>() : bad_params) == Status::kOk) == ok;
    consume(loop.lambda());
  }));
}

TYPED_TEST(Realtime, ObserverConfigureAllocatesNothing) {
  // The observers' configure(), on success and on a rejected value (every other call is bad).
  using S = TypeParam;
  const DeltaRobot<S> robot;
  const Friction<S> friction;
  MomentumObserver<S> momentum;
  Eso<S> eso;
  ModelAidedAkf<S> aided;
  MomentumObserverConfig<S> bad_gain;
  bad_gain.gain(1) = S(0);
  EsoConfig<S> bad_bandwidth;
  bad_bandwidth.bandwidth(2) = -S(1);
  AkfConfig<S> bad_akf;
  bad_akf.n_r = S(1);
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls / 2, [&](int k) {
    const bool ok = k % 2 == 0;  // two checks per call: this->ok counts kNoAllocCalls in all
    this->ok += (momentum.configure(ok ? MomentumObserverConfig<S>() : bad_gain, robot, kDt<S>) ==
                 Status::kOk) == ok;
    this->ok += (eso.configure(ok ? EsoConfig<S>() : bad_bandwidth, robot.nominal_inertia(),
                               kDt<S>) == Status::kOk) == ok;
    const Status s = aided.configure(ok ? AkfConfig<S>() : bad_akf, robot, kDt<S>, &friction);
    consume(aided.estimate());
    if ((s == Status::kOk) != ok) this->ok -= 1;
  }));
}

TYPED_TEST(Realtime, AdaptiveGainAllocatesNothing) {
  const AdaptiveGainConfig<TypeParam> gain;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    consume(adaptive_gain(gain, this->at(k).e));
    ++this->ok;
  }));
}

TYPED_TEST(Realtime, ControlLoopStepAllocatesNothing) {
  for (const bool decoupled : {false, true}) {
    SCOPED_TRACE(decoupled ? "decoupled AKF" : "full AKF");
    this->ok = 0;
    ControlLoop<TypeParam> loop(this->robot, kDt<TypeParam>, akf_compensation<TypeParam>(decoupled));
    typename TestFixture::V3 tau = TestFixture::V3::Zero();
    EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
      this->ok += loop.step(control_input(this->at(k)), tau) == Status::kOk;
      consume(tau);
    }));
  }
}

TYPED_TEST(Realtime, ControlLoopStepThroughFaultsAllocatesNothing) {
  // The faulty path: the injector's dropped samples, NaN channels, accelerometer dropouts and a
  // stuck encoder on the recorded measurements, a torque limit, and (second pass) an AKF whose
  // huge ζ̂₁(0) makes its innovation overflow early on, so that the held, predicted, failed and
  // fading branches all run inside the checked calls.
  using S = TypeParam;
  for (const bool failing : {false, true}) {
    SCOPED_TRACE(failing ? "AKF failing" : "AKF healthy");
    this->ok = 0;
    ControlLoopConfig<S> config = akf_compensation<S>(false);
    config.torque_limit = Vec3<S>::Constant(S(2));
    config.fade_samples = 5;
    if (failing) config.akf.x0(2 * kJoints) = std::sqrt(std::numeric_limits<S>::max()) / S(2.1);
    ControlLoop<S> loop(this->robot, kDt<S>, config);
    FaultConfig<S> faults;
    faults.dropout_prob = S(0.05);
    faults.nan_prob = S(0.01);
    faults.accel_dropout_prob = S(0.02);
    faults.stuck_encoder = {2, S(1), S(2)};
    faults.torque_limit = Vec3<S>::Constant(S(1.5));
    FaultInjector<S> inject(faults, 5);
    typename TestFixture::V3 tau = TestFixture::V3::Zero();
    EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
      ControlInput<S> in = control_input(this->at(k));
      inject.apply(S(k % 4000) * kDt<S>, in);
      this->ok += loop.step(in, tau) == Status::kOk;
      consume(inject.saturate(tau));
    }));
    EXPECT_GT(inject.counts().dropped, 0);
    EXPECT_EQ(loop.health(Estimator::kAkf) == Health::kFailed, failing);
  }
}

TYPED_TEST(Realtime, ControlLoopStepWithEachBaselineAllocatesNothing) {
  // Each baseline compensating with the other two observing (observers = all three), with a
  // friction model, on the clean recording and through the injected faults (held, predicted and
  // skipped samples, fading), so that every branch of the baselines runs inside the checked calls.
  using S = TypeParam;
  const Friction<S> friction;
  for (const Compensation c :
       {Compensation::kMomentum, Compensation::kEso, Compensation::kAkfModel}) {
    for (const bool faulty : {false, true}) {
      SCOPED_TRACE(std::string("compensation ") + std::to_string(int(c)) +
                   (faulty ? ", faults" : ", clean"));
      this->ok = 0;
      ControlLoopConfig<S> config;
      config.compensation = c;
      config.observers = kObserverBits;
      config.fade_samples = 5;
      ControlLoop<S> loop(this->robot, kDt<S>, config, &friction);
      FaultConfig<S> faults;
      if (faulty) {
        faults.dropout_prob = S(0.05);
        faults.nan_prob = S(0.01);
        faults.accel_dropout_prob = S(0.02);
      }
      FaultInjector<S> inject(faults, 5);
      typename TestFixture::V3 tau = TestFixture::V3::Zero();
      EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
        ControlInput<S> in = control_input(this->at(k));
        inject.apply(S(k % 4000) * kDt<S>, in);
        this->ok += loop.step(in, tau) == Status::kOk;
        consume(tau);
      }));
      for (const Estimator e : {Estimator::kMomentum, Estimator::kEso, Estimator::kAkfModel}) {
        EXPECT_NE(loop.health(e), Health::kOff) << to_string(e);
        EXPECT_NE(loop.health(e), Health::kFailed) << to_string(e);
      }
      EXPECT_EQ(inject.counts().dropped > 0, faulty);
    }
  }
}

TYPED_TEST(Realtime, PlantStepAllocatesNothing) {
  // The plant under PD control following the recorded reference (100 s of motion), with each
  // integrator. The number of RK4 substeps only repeats the same loop body (4 model evaluations
  // each), so 10 substeps prove what the experiments' 100 would, in a tenth of the time. The
  // adaptive plant runs its step-size control, rejections and sample boundaries inside the
  // checked calls.
  for (const Integrator integrator : {Integrator::kRk4, Integrator::kDormandPrince}) {
    SCOPED_TRACE(integrator == Integrator::kRk4 ? "RK4" : "Dormand-Prince");
    this->ok = 0;
    PlantConfig<TypeParam> config;
    config.integrator = integrator;
    config.substeps = kPlantSubsteps;
    Plant<TypeParam> plant(this->robot, this->friction, TypeParam(1e-3), config);
    ASSERT_EQ(plant.set_state(this->at(0).theta, this->at(0).dtheta), Status::kOk);
    PdController<TypeParam> pd;
    typename TestFixture::V3 tau = this->at(0).tau_prev;
    EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
      this->ok += plant.step(tau) == Status::kOk;
      pd.step(this->at(k + 1).theta_d - plant.theta(), tau);
      consume(plant.theta());
    }));
    if (integrator == Integrator::kDormandPrince) {
      EXPECT_GT(plant.stats().rejected, 0) << "the run must exercise rejected steps too";
    }
  }
}

TYPED_TEST(Realtime, TrajectoryAndNoiseAllocateNothing) {
  const Trajectory<TypeParam> traj(this->robot,
                                   TrajectoryConfig<TypeParam>::defaults(TrajectoryKind::kPaper));
  SplitMix64 rng(3);
  TrajectoryPoint<TypeParam> pt;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += traj.evaluate(TypeParam(k % 2000) * TypeParam(1e-3), pt) == Status::kOk;
    g_sink = g_sink + rng.normal();
    consume(pt.ddtheta);
  }));
}

// =============================================================================================
// noexcept on every step function (compile-time)
// =============================================================================================

template <typename S>
constexpr bool all_step_functions_are_noexcept() {
  using V3 = Vec3<S>;
  using M3 = Mat3<S>;
  using std::declval;
  // Model.
  static_assert(noexcept(declval<const DeltaRobot<S>&>().ik(declval<const V3&>(), declval<V3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().fk(declval<const V3&>(), declval<V3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().jacobian(declval<const V3&>(),
                                                                   declval<M3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().jacobian_dot(
      declval<const V3&>(), declval<const V3&>(), declval<M3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().kinematics(
      declval<const V3&>(), declval<const V3&>(), declval<KinematicsData<S>&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().mass_matrix(declval<const V3&>(),
                                                                      declval<M3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().coriolis(
      declval<const V3&>(), declval<const V3&>(), declval<M3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().gravity(declval<const V3&>(),
                                                                  declval<V3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().forward_dynamics(
      declval<const V3&>(), declval<const V3&>(), declval<const V3&>(), declval<V3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().forward_dynamics(
      declval<const V3&>(), declval<const V3&>(), declval<const V3&>(),
      declval<const Friction<S>&>(), declval<V3&>())));
  static_assert(noexcept(declval<const DeltaRobot<S>&>().forward_dynamics(
      declval<const V3&>(), declval<const V3&>(), declval<const V3&>(),
      declval<const Friction<S>*>(), declval<V3&>(), declval<KinematicsData<S>&>())));
  static_assert(noexcept(declval<const Friction<S>&>().torque(declval<const V3&>())));
  // Estimators.
  static_assert(noexcept(declval<Akf<S>&>().step(declval<const MeasVec<S>&>(),
                                                 declval<const V3&>())));
  static_assert(noexcept(declval<Akf<S>&>().predict(declval<const V3&>())));
  static_assert(noexcept(declval<Akf<S>&>().reset()));
  static_assert(noexcept(declval<const Akf<S>&>().estimate()));
  static_assert(noexcept(declval<AkfDecoupled<S>&>().step(declval<const MeasVec<S>&>(),
                                                          declval<const V3&>())));
  static_assert(noexcept(declval<AkfDecoupled<S>&>().predict(declval<const V3&>())));
  static_assert(noexcept(declval<AkfDecoupled<S>&>().reset()));
  static_assert(noexcept(declval<Lfdm<S>&>().step(declval<const V3&>(), declval<const V3&>())));
  static_assert(noexcept(declval<Lfdm<S>&>().reset()));
  static_assert(noexcept(declval<Amb<S>&>().step(declval<const V3&>(), declval<const V3&>(),
                                                 declval<const V3&>(), declval<const V3&>())));
  static_assert(noexcept(declval<MomentumObserver<S>&>().step(
      declval<const V3&>(), declval<const V3&>(), declval<const V3&>())));
  static_assert(noexcept(declval<MomentumObserver<S>&>().reset()));
  static_assert(noexcept(declval<Eso<S>&>().step(declval<const V3&>(), declval<const V3&>())));
  static_assert(noexcept(declval<Eso<S>&>().reset()));
  static_assert(noexcept(declval<ModelAidedAkf<S>&>().step(declval<const MeasVec<S>&>(),
                                                           declval<const V3&>())));
  static_assert(noexcept(declval<ModelAidedAkf<S>&>().reset()));
  // Control.
  static_assert(noexcept(declval<PdController<S>&>().step(declval<const V3&>(), declval<V3&>())));
  static_assert(noexcept(adaptive_gain(declval<const AdaptiveGainConfig<S>&>(),
                                       declval<const V3&>())));
  static_assert(noexcept(declval<ControlLoop<S>&>().step(declval<const ControlInput<S>&>(),
                                                         declval<V3&>())));
  static_assert(noexcept(declval<ControlLoop<S>&>().reset()));
  static_assert(noexcept(declval<ControlLoop<S>&>().health(Estimator::kAkf)));
  static_assert(noexcept(declval<FaultInjector<S>&>().apply(declval<S>(),
                                                            declval<ControlInput<S>&>())));
  static_assert(noexcept(declval<FaultInjector<S>&>().saturate(declval<const V3&>())));
  static_assert(noexcept(declval<const FaultConfig<S>&>().validate()));
  // Configuration without exceptions (firmware): default construction and configure().
  static_assert(std::is_nothrow_default_constructible_v<DeltaRobot<S>>);
  static_assert(std::is_nothrow_default_constructible_v<Friction<S>>);
  static_assert(std::is_nothrow_default_constructible_v<Akf<S>>);
  static_assert(std::is_nothrow_default_constructible_v<AkfDecoupled<S>>);
  static_assert(std::is_nothrow_default_constructible_v<Lfdm<S>>);
  static_assert(std::is_nothrow_default_constructible_v<Amb<S>>);
  static_assert(std::is_nothrow_default_constructible_v<MomentumObserver<S>>);
  static_assert(std::is_nothrow_default_constructible_v<Eso<S>>);
  static_assert(std::is_nothrow_default_constructible_v<ModelAidedAkf<S>>);
  static_assert(std::is_nothrow_default_constructible_v<PdController<S>>);
  static_assert(std::is_nothrow_default_constructible_v<ControlLoop<S>>);
  static_assert(noexcept(declval<DeltaRobot<S>&>().configure(declval<const DeltaParams<S>&>())));
  static_assert(noexcept(declval<Friction<S>&>().configure(declval<const FrictionParams<S>&>())));
  static_assert(noexcept(declval<Akf<S>&>().configure(declval<const AkfConfig<S>&>(),
                                                      declval<S>(), declval<S>())));
  static_assert(noexcept(declval<AkfDecoupled<S>&>().configure(declval<const AkfConfig<S>&>(),
                                                               declval<S>(), declval<S>())));
  static_assert(noexcept(declval<Lfdm<S>&>().configure(declval<const LfdmConfig<S>&>(),
                                                       declval<S>(), declval<S>())));
  static_assert(noexcept(declval<Amb<S>&>().configure(declval<const DeltaRobot<S>&>())));
  static_assert(noexcept(declval<MomentumObserver<S>&>().configure(
      declval<const MomentumObserverConfig<S>&>(), declval<const DeltaRobot<S>&>(), declval<S>())));
  static_assert(noexcept(declval<Eso<S>&>().configure(declval<const EsoConfig<S>&>(),
                                                      declval<S>(), declval<S>())));
  static_assert(noexcept(declval<ModelAidedAkf<S>&>().configure(
      declval<const AkfConfig<S>&>(), declval<const DeltaRobot<S>&>(), declval<S>(),
      declval<const Friction<S>*>())));
  static_assert(noexcept(declval<MomentumObserver<S>&>().restore(
      declval<const typename MomentumObserver<S>::State&>())));
  static_assert(noexcept(declval<Eso<S>&>().restore(declval<const typename Eso<S>::State&>())));
  static_assert(noexcept(declval<ModelAidedAkf<S>&>().restore(
      declval<const typename ModelAidedAkf<S>::State&>())));
  static_assert(noexcept(declval<PdController<S>&>().configure(declval<const PdConfig<S>&>(),
                                                               declval<S>())));
  static_assert(noexcept(declval<ControlLoop<S>&>().configure(
      declval<const DeltaRobot<S>&>(), declval<S>(), declval<const ControlLoopConfig<S>&>())));
  static_assert(noexcept(declval<const ControlLoopConfig<S>&>().validate()));
  // Simulation.
  static_assert(noexcept(declval<Plant<S>&>().step(declval<const V3&>())));
  static_assert(noexcept(declval<Plant<S>&>().set_state(declval<const V3&>(),
                                                        declval<const V3&>())));
  static_assert(noexcept(declval<const Plant<S>&>().acceleration(
      declval<const V3&>(), declval<V3&>(), declval<KinematicsData<S>&>())));
  static_assert(noexcept(declval<const Trajectory<S>&>().evaluate(
      declval<S>(), declval<TrajectoryPoint<S>&>())));
  static_assert(noexcept(declval<SplitMix64&>().normal()));
  return true;
}
static_assert(all_step_functions_are_noexcept<double>());
static_assert(all_step_functions_are_noexcept<float>());

// =============================================================================================
// Determinism: two fresh objects, the same inputs, bit-identical outputs over 10^4 steps
// =============================================================================================

TYPED_TEST(Realtime, AkfIsDeterministic) {
  Akf<TypeParam> a, b;
  for (int k = 0; k < kDeterminismSteps; ++k) {
    ASSERT_EQ(a.step(this->at(k).z, this->at(k).tau_prev), Status::kOk);
    ASSERT_EQ(b.step(this->at(k).z, this->at(k).tau_prev), Status::kOk);
    ASSERT_TRUE(same_bits(a.x(), b.x())) << "step " << k;
    ASSERT_TRUE(same_bits(a.P(), b.P())) << "step " << k;
  }
  EXPECT_TRUE(same_bits(a.q_diag(), b.q_diag()));
  EXPECT_TRUE(same_bits(a.r_diag(), b.r_diag()));
  EXPECT_TRUE(same_bits(a.e_bar(), b.e_bar()));
  EXPECT_TRUE(same_bits(a.omega_bar(), b.omega_bar()));
  // reset() is a fresh object: the same run again gives the same bits.
  const StateVec<TypeParam> x_first = a.x();
  a.reset();
  for (int k = 0; k < kDeterminismSteps; ++k) a.step(this->at(k).z, this->at(k).tau_prev);
  EXPECT_TRUE(same_bits(a.x(), x_first));
  EXPECT_TRUE(same_bits(a.P(), b.P()));
}

TYPED_TEST(Realtime, AkfDecoupledIsDeterministic) {
  AkfDecoupled<TypeParam> a, b;
  for (int k = 0; k < kDeterminismSteps; ++k) {
    // Every 10th sample dropped: predict() is covered too.
    const bool drop = k % 10 == 9;
    const Status sa = drop ? a.predict(this->at(k).tau_prev) : a.step(this->at(k).z, this->at(k).tau_prev);
    const Status sb = drop ? b.predict(this->at(k).tau_prev) : b.step(this->at(k).z, this->at(k).tau_prev);
    ASSERT_EQ(sa, Status::kOk);
    ASSERT_EQ(sb, Status::kOk);
    ASSERT_TRUE(same_bits(a.x(), b.x())) << "step " << k;
    ASSERT_TRUE(same_bits(a.P(), b.P())) << "step " << k;
  }
  EXPECT_TRUE(same_bits(a.q_diag(), b.q_diag()));
  EXPECT_TRUE(same_bits(a.r_diag(), b.r_diag()));
}

TYPED_TEST(Realtime, AkfWithDroppedSamplesIsDeterministic) {
  Akf<TypeParam> a, b;
  for (int k = 0; k < kDeterminismSteps; ++k) {
    const bool drop = k % 10 == 9;
    ASSERT_EQ(drop ? a.predict(this->at(k).tau_prev) : a.step(this->at(k).z, this->at(k).tau_prev),
              Status::kOk);
    ASSERT_EQ(drop ? b.predict(this->at(k).tau_prev) : b.step(this->at(k).z, this->at(k).tau_prev),
              Status::kOk);
    ASSERT_TRUE(same_bits(a.x(), b.x())) << "step " << k;
    ASSERT_TRUE(same_bits(a.P(), b.P())) << "step " << k;
  }
}

TYPED_TEST(Realtime, LfdmAndAmbAreDeterministic) {
  Lfdm<TypeParam> la, lb;
  Amb<TypeParam> aa(this->robot), ab(this->robot);
  for (int k = 0; k < kDeterminismSteps; ++k) {
    const auto& s = this->at(k);
    ASSERT_EQ(la.step(s.dtheta_m, s.tau_prev), Status::kOk);
    ASSERT_EQ(lb.step(s.dtheta_m, s.tau_prev), Status::kOk);
    ASSERT_EQ(aa.step(s.theta_m, s.dtheta_m, s.accel, s.tau_prev), Status::kOk);
    ASSERT_EQ(ab.step(s.theta_m, s.dtheta_m, s.accel, s.tau_prev), Status::kOk);
    ASSERT_TRUE(same_bits(la.estimate(), lb.estimate())) << "step " << k;
    ASSERT_TRUE(same_bits(aa.estimate(), ab.estimate())) << "step " << k;
  }
}

TYPED_TEST(Realtime, ObserversAreDeterministic) {
  MomentumObserver<TypeParam> ma, mb;
  Eso<TypeParam> ea, eb;
  ModelAidedAkf<TypeParam> fa, fb;
  for (int k = 0; k < kDeterminismSteps; ++k) {
    const auto& s = this->at(k);
    ASSERT_EQ(ma.step(s.theta_m, s.dtheta_m, s.tau_prev), Status::kOk);
    ASSERT_EQ(mb.step(s.theta_m, s.dtheta_m, s.tau_prev), Status::kOk);
    ASSERT_EQ(ea.step(s.theta_m, s.tau_prev), Status::kOk);
    ASSERT_EQ(eb.step(s.theta_m, s.tau_prev), Status::kOk);
    ASSERT_EQ(fa.step(s.z, s.tau_prev), Status::kOk);
    ASSERT_EQ(fb.step(s.z, s.tau_prev), Status::kOk);
    ASSERT_TRUE(same_bits(ma.estimate(), mb.estimate())) << "step " << k;
    ASSERT_TRUE(same_bits(ea.estimate(), eb.estimate())) << "step " << k;
    ASSERT_TRUE(same_bits(fa.estimate(), fb.estimate())) << "step " << k;
  }
}

TYPED_TEST(Realtime, ControlLoopIsDeterministic) {
  using V3 = typename TestFixture::V3;
  for (const bool decoupled : {false, true}) {
    ControlLoop<TypeParam> a(this->robot, kDt<TypeParam>, akf_compensation<TypeParam>(decoupled));
    ControlLoop<TypeParam> b(this->robot, kDt<TypeParam>, akf_compensation<TypeParam>(decoupled));
    for (int k = 0; k < kDeterminismSteps; ++k) {
      V3 ta, tb;
      ASSERT_EQ(a.step(control_input(this->at(k)), ta), Status::kOk);
      ASSERT_EQ(b.step(control_input(this->at(k)), tb), Status::kOk);
      ASSERT_TRUE(same_bits(ta, tb)) << "step " << k << ", decoupled " << decoupled;
      ASSERT_TRUE(same_bits(a.akf_estimate(), b.akf_estimate())) << "step " << k;
      ASSERT_TRUE(same_bits(a.lfdm_estimate(), b.lfdm_estimate())) << "step " << k;
      ASSERT_TRUE(same_bits(a.amb_estimate(), b.amb_estimate())) << "step " << k;
      ASSERT_TRUE(same_bits(a.lambda(), b.lambda())) << "step " << k;
    }
  }
}

TYPED_TEST(Realtime, PlantIsDeterministic) {
  using V3 = typename TestFixture::V3;
  Plant<TypeParam> a(this->robot, this->friction, TypeParam(1e-3), kPlantSubsteps);
  Plant<TypeParam> b(this->robot, this->friction, TypeParam(1e-3), kPlantSubsteps);
  ASSERT_EQ(a.set_state(this->at(0).theta, V3::Zero()), Status::kOk);
  ASSERT_EQ(b.set_state(this->at(0).theta, V3::Zero()), Status::kOk);
  PdController<TypeParam> pa, pb;
  V3 ta = V3::Zero(), tb = V3::Zero();
  for (int k = 0; k < kDeterminismSteps; ++k) {
    ASSERT_EQ(a.step(ta), Status::kOk);
    ASSERT_EQ(b.step(tb), Status::kOk);
    ASSERT_TRUE(same_bits(a.theta(), b.theta())) << "step " << k;
    ASSERT_TRUE(same_bits(a.dtheta(), b.dtheta())) << "step " << k;
    pa.step(this->at(k + 1).theta_d - a.theta(), ta);
    pb.step(this->at(k + 1).theta_d - b.theta(), tb);
  }
}

// =============================================================================================
// The float build against the double build on the same data
// =============================================================================================
//
// float has a 24-bit mantissa, ε_f = 2⁻²³ ≈ 1.19e-7 (unit roundoff 6e-8); double's ε_d ≈ 2.2e-16
// is 10⁹ times smaller, so the double run serves as the exact answer. The float run gets the same
// recording rounded once to float. Errors are measured on the whole 2 s run (2000 samples), as the
// largest deviation relative to the largest magnitude of the double result (N·m for the
// estimates), so a near-zero crossing cannot blow up a ratio.

/// max_k ‖a_k − b_k‖∞ / max_k ‖b_k‖∞ over two runs.
struct RelativeError {
  double max_abs_diff = 0, max_ref = 0;
  template <typename A, typename B>
  void add(const A& f, const B& d) {
    max_abs_diff = std::max(max_abs_diff, (f.template cast<double>() - d).cwiseAbs().maxCoeff());
    max_ref = std::max(max_ref, d.cwiseAbs().maxCoeff());
  }
  double value() const { return max_abs_diff / max_ref; }
};

constexpr double kFloatEps = std::numeric_limits<float>::epsilon();  // ε_f = 2⁻²³

std::string sci(double v) {
  std::ostringstream os;
  os.precision(3);
  os << std::scientific << v;
  return os.str();
}

TEST(FloatAgainstDouble, Lfdm) {
  // Per joint the LFDM is two first-order filters with pole a = e^(−σT) = 0.995: each step adds
  // ≲ 2 roundings (relative ε_f) to a state of size |τ|, and the pole forgets them with time
  // constant 1/(1 − a) = 200 samples, so the accumulated error is ≲ 200·2·ε_f ≈ 4.8e-5 relative in
  // the worst (coherent) case, ~sqrt(200)·ε_f typically. Accepted: 400·ε_f; measured ~3e-6.
  const auto& d = recorded<double>();
  const auto& f = recorded<float>();
  Lfdm<double> ld;
  Lfdm<float> lf;
  RelativeError err;
  for (std::size_t k = 0; k < d.size(); ++k) {
    ASSERT_EQ(ld.step(d[k].dtheta_m, d[k].tau_prev), Status::kOk);
    ASSERT_EQ(lf.step(f[k].dtheta_m, f[k].tau_prev), Status::kOk);
    err.add(lf.estimate(), ld.estimate());
  }
  RecordProperty("relative_error", sci(err.value()));
  EXPECT_GT(err.max_ref, 0.1);  // the run exercises the estimator (ζ of order 1 N·m)
  EXPECT_LT(err.value(), 400 * kFloatEps);
}

TEST(FloatAgainstDouble, Amb) {
  // The AMB has no memory: ζ̂ = τ − Ī J⁻¹(a − J̇θ̇), with J and J̇ from the closed-form kinematics
  // (a chain of about 30 float operations on O(0.1–1) values: relative error ≲ 30·ε_f) and an LU
  // solve that amplifies that by at most κ(J), which is measured below (< 3 on this run). The
  // rounding of τ itself adds ε_f/2. Accepted: 30·κ(J)·ε_f relative, ≈ 1e-5 here; measured ~3e-7.
  const auto& d = recorded<double>();
  const auto& f = recorded<float>();
  const DeltaRobot<double> robot_d;
  const DeltaRobot<float> robot_f;
  Amb<double> ad(robot_d);
  Amb<float> af(robot_f);
  RelativeError err;
  double kappa = 0;
  for (std::size_t k = 0; k < d.size(); ++k) {
    ASSERT_EQ(ad.step(d[k].theta_m, d[k].dtheta_m, d[k].accel, d[k].tau_prev), Status::kOk);
    ASSERT_EQ(af.step(f[k].theta_m, f[k].dtheta_m, f[k].accel, f[k].tau_prev), Status::kOk);
    err.add(af.estimate(), ad.estimate());
    Mat3<double> J;
    ASSERT_EQ(robot_d.jacobian(d[k].theta_m, J), Status::kOk);
    const Eigen::SelfAdjointEigenSolver<Mat3<double>> eig(J.transpose() * J,
                                                          Eigen::EigenvaluesOnly);
    kappa = std::max(kappa, std::sqrt(eig.eigenvalues()(2) / eig.eigenvalues()(0)));
  }
  RecordProperty("relative_error", sci(err.value()));
  RecordProperty("max_condition_J", sci(kappa));
  EXPECT_LT(kappa, 10.0);
  EXPECT_GT(err.max_ref, 0.1);
  EXPECT_LT(err.value(), 30 * kappa * kFloatEps);
}

/// Runs the full (or decoupled) AKF in double and float over the recording; returns the relative
/// error of ζ̂ and the largest condition number κ(P) of the double run.
template <typename DoubleFilter, typename FloatFilter>
std::pair<RelativeError, double> akf_float_error() {
  const auto& d = recorded<double>();
  const auto& f = recorded<float>();
  DoubleFilter fd;
  FloatFilter ff;
  RelativeError err;
  double kappa = 0;
  for (std::size_t k = 0; k < d.size(); ++k) {
    if (fd.step(d[k].z, d[k].tau_prev) != Status::kOk ||
        ff.step(f[k].z, f[k].tau_prev) != Status::kOk) {
      ADD_FAILURE() << "step " << k << " failed";
      break;
    }
    err.add(ff.estimate(), fd.estimate());
    {
      const Eigen::SelfAdjointEigenSolver<StateMat<double>> eig(fd.P(), Eigen::EigenvaluesOnly);
      kappa = std::max(kappa, eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff());
    }
  }
  return {err, kappa};
}

// The AKF's float error. A conventional Kalman filter run in floating point with unit roundoff u
// perturbs P by a relative amount of order κ(P)·u per step (Verhaegen & Van Dooren, IEEE TAC
// 31(10), 1986: the error is governed by the conditioning of P and of S = HP⁻Hᵀ + R). Here the
// update is the Cholesky form of that step (P = P⁻ − WᵀW in double, its Joseph form G Gᵀ in
// float, docs/estimators.md) and S is well conditioned (R ≥ 0.1·I is added to it), so κ(P)
// decides. The filter is exponentially stable, so these per-step
// perturbations do not accumulate beyond a constant factor, and the gain K and hence ζ̂ inherit a
// relative error of at most κ(P)·ε_f. κ(P) is measured along the double run: it starts at 1
// (P(0) = 100·I) and stays below ~1e3 on this run, where the well-measured θ meets the
// unmeasured ζ; we require κ(P) < 1e4 (float P keeps at least three significant digits) and accept
// max|ζ̂_f − ζ̂_d| ≤ κ(P)·ε_f · max|ζ̂_d| (≈ 1e-4 relative, ≈ 0.1 mN·m on ζ of order 1 N·m, far
// below the estimator's own error against the true ζ). The measured error is ~1e-6: the bound
// has about two orders of margin, and a float formulation that squared κ (for instance forming
// S⁻¹ or K P⁻ Hᵀ by explicit inverses) would fail it.
TEST(FloatAgainstDouble, Akf) {
  const auto [err, kappa] = akf_float_error<Akf<double>, Akf<float>>();
  RecordProperty("relative_error", sci(err.value()));
  RecordProperty("max_condition_P", sci(kappa));
  EXPECT_GT(err.max_ref, 0.1);  // the estimate is of order 1 N·m on this run
  EXPECT_GT(kappa, 10.0);       // P is not trivially conditioned: the bound is not vacuous
  EXPECT_LT(kappa, 1e4);
  EXPECT_LT(err.value(), kappa * kFloatEps);
}

TEST(FloatAgainstDouble, AkfDecoupled) {
  // Same argument as the full AKF; its 9×9 P (zero cross-joint blocks) has the same spectrum as
  // the union of the per-joint 3×3 covariances.
  const auto [err, kappa] = akf_float_error<AkfDecoupled<double>, AkfDecoupled<float>>();
  RecordProperty("relative_error", sci(err.value()));
  RecordProperty("max_condition_P", sci(kappa));
  EXPECT_GT(err.max_ref, 0.1);
  EXPECT_GT(kappa, 10.0);
  EXPECT_LT(kappa, 1e4);
  EXPECT_LT(err.value(), kappa * kFloatEps);
}


// =============================================================================================
// Joints: the AKFs the library compiles for N = 1 and 6 joints (extern template, no new
// instantiation here), fed with the recording's joints (joint 0 for N = 1; joints 0–2 twice for
// N = 6): no allocation in 10^5 steps and predictions, and noexcept. (A failed step leaves
// their state unchanged: test_joints.cpp.)
// =============================================================================================

template <typename Filter>
class JointsRealtime : public ::testing::Test {
 protected:
  using S = typename Filter::JVec::Scalar;
  static constexpr int n = Filter::kJointCount;
  JointsRealtime() : data(recorded<S>()) {}
  typename Filter::JVec u(int k) const noexcept {
    const Sample<S>& s = data[std::size_t(k) % data.size()];
    typename Filter::JVec out;
    for (int j = 0; j < n; ++j) out(j) = s.tau_prev(j % kJoints);
    return out;
  }
  typename Filter::MVec z(int k) const noexcept {
    const Sample<S>& s = data[std::size_t(k) % data.size()];
    typename Filter::MVec out;
    for (int j = 0; j < n; ++j) {
      out(j) = s.z(j % kJoints);
      out(n + j) = s.z(kJoints + j % kJoints);
    }
    return out;
  }
  const std::vector<Sample<S>>& data;
  int ok = 0;
};

using JointFilters =
    ::testing::Types<AkfN<double, 1>, AkfN<double, 6>, AkfN<float, 1>, AkfN<float, 6>,
                     AkfDecoupledN<double, 1>, AkfDecoupledN<double, 6>,
                     AkfDecoupledN<float, 1>, AkfDecoupledN<float, 6>>;
TYPED_TEST_SUITE(JointsRealtime, JointFilters);

TYPED_TEST(JointsRealtime, StepAndPredictAllocateNothingAndAreNoexcept) {
  using F = TypeParam;
  using std::declval;
  static_assert(noexcept(declval<F&>().step(declval<const typename F::MVec&>(),
                                            declval<const typename F::JVec&>())));
  static_assert(noexcept(declval<F&>().predict(declval<const typename F::JVec&>())));
  static_assert(noexcept(declval<F&>().reset()));
  static_assert(noexcept(declval<F&>().restore(declval<const typename F::State&>())));
  static_assert(noexcept(declval<F&>().configure(declval<const typename F::Config&>(),
                                                 declval<const typename F::JVec&>(),
                                                 declval<typename TestFixture::S>())));
  static_assert(std::is_nothrow_default_constructible_v<F>);
  F f;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += f.step(this->z(k), this->u(k)) == Status::kOk;
    consume(f.estimate());
  }));
  this->ok = 0;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += f.predict(this->u(k)) == Status::kOk;
    consume(f.x());
  }));
}

// The LFDM and the ESO on N joints, per-joint filters: joint j is stepped on the recorded run's
// joint j mod 3.
template <typename Filter>
class PerJointRealtime : public ::testing::Test {
 protected:
  using S = typename Filter::JVec::Scalar;
  using JVec = typename Filter::JVec;
  static constexpr int n = Filter::kJointCount;
  static constexpr bool kLfdm = std::is_same_v<Filter, Lfdm<S, n>>;  // else the ESO
  PerJointRealtime() : data(recorded<S>()) {}
  static JVec repeat(const Vec3<S>& v) noexcept {
    JVec out;
    for (int j = 0; j < n; ++j) out(j) = v(j % kJoints);
    return out;
  }
  /// The filter's first input: θ̇_m for the LFDM, θ_m for the ESO.
  JVec first(int k) const noexcept {
    const Sample<S>& s = data[std::size_t(k) % data.size()];
    return repeat(kLfdm ? s.dtheta_m : s.theta_m);
  }
  JVec u(int k) const noexcept { return repeat(data[std::size_t(k) % data.size()].tau_prev); }
  const std::vector<Sample<S>>& data;
  int ok = 0;
};

using PerJointFilters = ::testing::Types<Lfdm<double, 1>, Lfdm<double, 6>, Lfdm<float, 1>,
                                         Lfdm<float, 6>, Eso<double, 1>, Eso<double, 6>,
                                         Eso<float, 1>, Eso<float, 6>>;
TYPED_TEST_SUITE(PerJointRealtime, PerJointFilters);

TYPED_TEST(PerJointRealtime, StepAllocatesNothingAndIsNoexcept) {
  using F = TypeParam;
  using JVec = typename TestFixture::JVec;
  using std::declval;
  static_assert(noexcept(declval<F&>().step(declval<const JVec&>(), declval<const JVec&>())));
  static_assert(noexcept(declval<F&>().reset()));
  static_assert(noexcept(declval<F&>().restore(declval<const typename F::State&>())));
  static_assert(noexcept(declval<F&>().configure(declval<const typename F::Config&>(),
                                                 declval<const JVec&>(),
                                                 declval<typename TestFixture::S>())));
  static_assert(std::is_nothrow_default_constructible_v<F>);
  F f;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    this->ok += f.step(this->first(k), this->u(k)) == Status::kOk;
    consume(f.estimate());
  }));
}

// The momentum observer on the caller's model (N = 1, 3, 6): joint j is stepped on the recorded
// run's joint j mod 3, with a coupled constant M and a C that moves with the sample; step and
// step_products in turn.
template <typename Observer>
class ModelMomentumRealtime : public ::testing::Test {
 protected:
  using S = typename Observer::JVec::Scalar;
  using JVec = typename Observer::JVec;
  using JMat = typename Observer::JMat;
  static constexpr int n = Observer::kJointCount;
  ModelMomentumRealtime() : data(recorded<S>()) {
    M = JMat::Constant(S(1e-3));
    M.diagonal().array() += S(4e-3);
  }
  JVec joints(const Vec3<S>& v) const noexcept {
    JVec out;
    for (int j = 0; j < n; ++j) out(j) = v(j % kJoints);
    return out;
  }
  const Sample<S>& sample(int k) const noexcept { return data[std::size_t(k) % data.size()]; }
  JMat C(int k) const noexcept { return JMat::Constant(S(1e-4) * sample(k).dtheta_m(0)); }
  const std::vector<Sample<S>>& data;
  JMat M;
  int ok = 0;
};

using ModelMomentumObservers =
    ::testing::Types<MomentumObserverN<double, 1>, MomentumObserverN<double, 3>,
                     MomentumObserverN<double, 6>, MomentumObserverN<float, 1>,
                     MomentumObserverN<float, 3>, MomentumObserverN<float, 6>>;
TYPED_TEST_SUITE(ModelMomentumRealtime, ModelMomentumObservers);

TYPED_TEST(ModelMomentumRealtime, StepAllocatesNothingAndIsNoexcept) {
  using F = TypeParam;
  using JVec = typename TestFixture::JVec;
  using JMat = typename TestFixture::JMat;
  using std::declval;
  static_assert(noexcept(declval<F&>().step(declval<const JVec&>(), declval<const JVec&>(),
                                            declval<const JMat&>(), declval<const JMat&>(),
                                            declval<const JVec&>())));
  static_assert(noexcept(declval<F&>().step_products(
      declval<const JVec&>(), declval<const JVec&>(), declval<const JMat&>(),
      declval<const JVec&>(), declval<const JVec&>(), declval<const JVec&>())));
  static_assert(noexcept(declval<F&>().skip()));
  static_assert(noexcept(declval<F&>().reset()));
  static_assert(noexcept(declval<F&>().restore(declval<const typename F::State&>())));
  static_assert(noexcept(declval<F&>().configure(declval<const typename F::Config&>(),
                                                 declval<const JVec&>(),
                                                 declval<typename TestFixture::S>())));
  static_assert(std::is_nothrow_default_constructible_v<F>);
  F f;
  EXPECT_ALLOCATION_FREE(count_allocations(kNoAllocCalls, [&](int k) {
    const Sample<typename TestFixture::S>& s = this->sample(k);
    const JVec w = this->joints(s.dtheta_m), tau = this->joints(s.tau_prev);
    const JMat C = this->C(k);
    const Status status =
        k % 2 ? f.step(w, tau, this->M, C, tau)
              : f.step_products(w, tau, this->M, C * w, C.transpose() * w, tau);
    this->ok += status == Status::kOk;
    consume(f.estimate());
  }));
}

}  // namespace
}  // namespace deltaest
