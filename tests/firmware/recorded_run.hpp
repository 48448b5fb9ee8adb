// recorded_run.hpp — the recorded closed-loop run with the host's expected outputs, generated at
// build time by record_run (tests/firmware/record_run.cpp) into recorded_run.cpp.
#pragma once

#include "replay.hpp"

namespace firmware {

extern const int kRecordedSamples;
extern const Sample kRecordedRun[];

}  // namespace firmware
