// firmware_test.cpp — the bare-metal test image: replays the recorded closed-loop run through the
// float AKF, decoupled AKF, LFDM, AMB, PD controller and the whole control step on the target,
// compares every output with the host float build's (recorded_run.cpp), and reports the stack
// each step needs. Exit code 0: all outputs within tolerance; 1: a mismatch; 2: a step or the
// configuration failed; 3/4: a processor fault or an unexpected interrupt (startup.cpp).
//
// Tolerance, per channel c and sample k: |y_k − y_ref,k| ≤ kRelTol · max(|y_ref,k|, scale_c),
// scale_c = max_k |y_ref,k| over the run. Host and target run the same source in IEEE single
// precision, but not the same instructions: the host's Eigen uses SSE packets (other summation
// orders in the 6×6 and 9×9 products), the target scalar VFP code, and the two libms (glibc,
// newlib) round sin/cos/acos/exp differently by an ulp or so. Each such difference is
// ~6e-8 relative; the filters carry it from sample to sample (the AKF through P, κ(P) ≈ 10³),
// and the control loop feeds it back through the torque. The largest difference seen is 2.1e-6
// (the control step's torque, docs/embedded.md); kRelTol = 2e-5 leaves a factor 10 for other
// compiler versions and is far below what any change of the algorithm or its tuning moves.
#include <cmath>
#include <cstddef>

#include "recorded_run.hpp"
#include "semihosting.hpp"

namespace {

using firmware::kChannels;

constexpr float kRelTol = 2e-5f;

firmware::Components components;  // static storage: the estimators' state lives in .bss

struct Check {
  float scale[kChannels] = {};
  float worst[kChannels] = {};  // largest |Δ| / max(|ref|, scale) seen
  long failures = 0;

  /// True when `got` is within tolerance of `want` for channel `ch`; records the worst ratio.
  bool compare(int ch, const float (&got)[3], const float (&want)[3]) noexcept {
    bool ok = true;
    for (int i = 0; i < 3; ++i) {
      const float ref = std::fabs(want[i]) > scale[ch] ? std::fabs(want[i]) : scale[ch];
      const float ratio = std::fabs(got[i] - want[i]) / ref;
      if (!(ratio <= kRelTol)) ok = false;  // also false for NaN
      if (!(ratio <= worst[ch])) worst[ch] = ratio;
    }
    return ok;
  }
};

void report_mismatch(int k, int ch, const float (&got)[3], const float (&want)[3]) noexcept {
  firmware::write("MISMATCH sample ");
  firmware::write_int(k);
  firmware::write(" ");
  firmware::write(firmware::kChannelNames[ch]);
  for (int i = 0; i < 3; ++i) {
    firmware::write(i == 0 ? ": got " : ", ");
    firmware::write_sci(got[i]);
  }
  for (int i = 0; i < 3; ++i) {
    firmware::write(i == 0 ? "; host " : ", ");
    firmware::write_sci(want[i]);
  }
  firmware::write("\n");
}

}  // namespace

extern "C" int firmware_main() {
  using deltaest::Status;
  const int n = firmware::kRecordedSamples;
  const firmware::Sample* const run = firmware::kRecordedRun;
  firmware::write("deltaest bare-metal test: Cortex-M7, float, ");
  firmware::write_int(n);
  firmware::write(" recorded samples\n");

  std::size_t stack_configure = 0;
  Status configured = Status::kOk;
  stack_configure = firmware::stack_usage([&] { configured = components.configure(); });
  if (configured != Status::kOk) {
    firmware::write("configure failed: ");
    firmware::write(deltaest::to_string(configured));
    firmware::write("\n");
    return 2;
  }

  Check check;
  for (int k = 0; k < n; ++k) {
    for (int ch = 0; ch < kChannels; ++ch) {
      for (int i = 0; i < 3; ++i) {
        const float a = std::fabs(run[k].out.value[ch][i]);
        if (a > check.scale[ch]) check.scale[ch] = a;
      }
    }
  }
  // The comparison can fail: a copy of the first sample shifted by twice the tolerance must be
  // refused on every channel.
  for (int ch = 0; ch < kChannels; ++ch) {
    Check probe = check;
    float shifted[3];
    for (int i = 0; i < 3; ++i) shifted[i] = run[0].out.value[ch][i] + 2 * kRelTol * check.scale[ch];
    if (probe.compare(ch, shifted, run[0].out.value[ch])) {
      firmware::write("self-check failed: a shifted output passed the comparison\n");
      return 1;
    }
  }

  using Step = Status (firmware::Components::*)(const firmware::Inputs&, firmware::Outputs&) noexcept;
  constexpr Step steps[] = {
      &firmware::Components::step_akf,  &firmware::Components::step_akf_decoupled,
      &firmware::Components::step_lfdm, &firmware::Components::step_amb,
      &firmware::Components::step_pd,   &firmware::Components::step_loop};
  constexpr int kSteps = sizeof steps / sizeof steps[0];
  const char* const step_names[kSteps] = {"AKF", "AKF (decoupled)", "LFDM", "AMB", "PD",
                                          "control step"};
  std::size_t stack[kSteps] = {};
  for (int k = 0; k < n; ++k) {
    firmware::Outputs out{};
    for (int j = 0; j < kSteps; ++j) {
      Status s = Status::kOk;
      const std::size_t used =
          firmware::stack_usage([&] { s = (components.*steps[j])(run[k].in, out); });
      if (used > stack[j]) stack[j] = used;
      if (s != Status::kOk) {
        firmware::write(step_names[j]);
        firmware::write(" failed at sample ");
        firmware::write_int(k);
        firmware::write(": ");
        firmware::write(deltaest::to_string(s));
        firmware::write("\n");
        return 2;
      }
    }
    for (int ch = 0; ch < kChannels; ++ch) {
      if (!check.compare(ch, out.value[ch], run[k].out.value[ch])) {
        if (check.failures++ < 10) report_mismatch(k, ch, out.value[ch], run[k].out.value[ch]);
      }
    }
  }

  firmware::write("channel                    max |target - host| / max(|host|, run max)\n");
  for (int ch = 0; ch < kChannels; ++ch) {
    firmware::write("  ");
    firmware::write(firmware::kChannelNames[ch]);
    firmware::write(": ");
    firmware::write_sci(check.worst[ch]);
    firmware::write(" (run max ");
    firmware::write_sci(check.scale[ch]);
    firmware::write(")\n");
  }
  firmware::write("stack high-water mark per call [bytes]: configure ");
  firmware::write_int(static_cast<long long>(stack_configure));
  for (int j = 0; j < kSteps; ++j) {
    firmware::write(", ");
    firmware::write(step_names[j]);
    firmware::write(" ");
    firmware::write_int(static_cast<long long>(stack[j]));
  }
  firmware::write("\n");
  const std::size_t state[] = {sizeof components.akf, sizeof components.akf_decoupled,
                               sizeof components.lfdm,  sizeof components.amb,
                               sizeof components.pd,    sizeof components.loop,
                               sizeof components.robot};
  const char* const state_names[] = {"AKF", "AKF (decoupled)", "LFDM", "AMB", "PD",
                                     "control loop", "robot model"};
  for (int j = 0; j < 7; ++j) {
    firmware::write(j == 0 ? "state [bytes]: " : ", ");
    firmware::write(state_names[j]);
    firmware::write(" ");
    firmware::write_int(static_cast<long long>(state[j]));
  }
  firmware::write("\n");
  if (check.failures > 0) {
    firmware::write_int(check.failures);
    firmware::write(" outputs outside the tolerance\nFAIL\n");
    return 1;
  }
  firmware::write("PASS: every output within ");
  firmware::write_sci(kRelTol);
  firmware::write(" of the host float build\n");
  return 0;
}
