#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz (clang++-14, AddressSanitizer,
# UndefinedBehaviorSanitizer) and runs each for a while (docs/realtime.md, "Sanitizers and
# fuzzing").
#
#   scripts/fuzz.sh [--seconds N] [--smoke] [--no-build] [--jobs N] [HARNESS...]
#
# Default: every harness for 300 s, on a corpus kept in fuzz-corpus/<harness>/ (git-ignored,
# seeded on first use) that grows from run to run; inputs that fail are written to
# fuzz-corpus/crashes/. Rerun one with  build/fuzz/tests/fuzz/<harness> <file>.
# --smoke: a short run of each (default 5 s) on a fresh copy of the seeds, with a fixed random
# seed, for the test command.
# --no-build: run the harnesses already in $FUZZ_BUILD_DIR (default build/fuzz).
# --jobs N: harnesses run at once, one per core by default (nproc).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=300
smoke=no
build_first=yes
jobs=$(nproc)
harnesses=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --smoke) smoke=yes; seconds=5; shift ;;
    --no-build) build_first=no; shift ;;
    --jobs) jobs=$2; shift 2 ;;
    -h|--help) sed -n 2,14p "$0"; exit 0 ;;
    *) harnesses+=("$1"); shift ;;
  esac
done

build=${FUZZ_BUILD_DIR:-build/fuzz}
if [ "$build_first" = yes ]; then
  CXX=${FUZZ_CXX:-clang++-14} cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" -DDELTAEST_BUILD_FUZZERS=ON -DDELTAEST_BUILD_PYTHON=OFF \
    > "$build.log" 2>&1 || { cat "$build.log"; exit 1; }
  rm -f "$build.log"
  cmake --build "$build" -j 2 --target deltaest_fuzzers
fi
if [ ${#harnesses[@]} -eq 0 ]; then
  read -r -a harnesses < "$build/tests/fuzz/harnesses.txt"
fi

# Seed inputs, the same for every harness (each reads the bytes its own way, fuzz_input.hpp):
# the first byte picks double (odd) or float (even); then the flags and choices of the
# configuration (a zero byte: the paper's robot, tuning, T; up to 9 of them, for the control
# loop), then numbers, each a selector byte >= 48 and two bytes: 0x7fff is the centre of the
# argument's typical range, 0xffff its upper end; selector bytes 0-31 are special values.
write_seeds() {
  local dir=$1 i
  mkdir -p "$dir"
  local centre='' edge='' specials='' paper='\x00\x00\x00\x00\x00\x00\x00\x00\x00'
  for i in $(seq 1 120); do centre+='\xff\x7f\xff'; edge+='\xff\xff\xff'; done
  for i in $(seq 0 31); do specials+="$(printf '\\x%02x' "$i")"'\xff\x7f\xff'; done
  printf '\x01\x00'"$centre" > "$dir/double_centre"
  printf '\x00\x00'"$centre" > "$dir/float_centre"
  printf '\x01\x01'"$centre" > "$dir/double_tuned"
  printf '\x01'"$paper$centre" > "$dir/double_paper"
  printf '\x00'"$paper$centre" > "$dir/float_paper"
  printf '\x01\x00'"$edge" > "$dir/double_edge"
  printf '\x01'"$paper$specials$centre" > "$dir/double_specials"
  printf '\x00'"$paper$specials$centre" > "$dir/float_specials"
}

seed_option=()
if [ "$smoke" = yes ]; then
  seed_option=(-seed=1)  # the same inputs on every run (as far as the time allows)
  corpus_root=$build/smoke-corpus
  crashes=$build/crashes
  rm -rf "$corpus_root"
else
  corpus_root=fuzz-corpus
  crashes=fuzz-corpus/crashes
fi
mkdir -p "$crashes"

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# Reports with file and line: Debian's llvm-14 installs the symbolizer under a versioned name.
if [ -z "${ASAN_SYMBOLIZER_PATH:-}" ] && [ -x /usr/lib/llvm-14/bin/llvm-symbolizer ]; then
  export ASAN_SYMBOLIZER_PATH=/usr/lib/llvm-14/bin/llvm-symbolizer
fi
# run_one HARNESS: one harness for $seconds; its line of the table goes to $build/HARNESS.result.
run_one() {
  local h=$1 corpus=$corpus_root/$1 log=$build/$1.log execs rate
  [ -d "$corpus" ] || write_seeds "$corpus"
  if "$build/tests/fuzz/$h" "$corpus" -max_total_time="$seconds" -max_len=4096 -timeout=10 \
      -rss_limit_mb=2048 "${seed_option[@]}" -print_final_stats=1 -artifact_prefix="$crashes/$h-" > "$log" 2>&1; then
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
    printf '%-24s %12s %10s %8s\n' "$h" "$execs" "$rate" "$(ls "$corpus" | wc -l)" > "$build/$h.result"
  else
    printf '%-24s FAILED, log: %s\n' "$h" "$log" > "$build/$h.result"
  fi
}

# One harness per core at a time (each is one process); the table in the order of the list.
for h in "${harnesses[@]}"; do
  rm -f "$build/$h.result"
  run_one "$h" &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
done
wait
printf '%-24s %12s %10s %8s\n' harness executions 'exec/s' corpus
failed=()
for h in "${harnesses[@]}"; do
  cat "$build/$h.result"
  if grep -q FAILED "$build/$h.result"; then
    tail -n 40 "$build/$h.log"
    failed+=("$h")
  fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzzing found failures in: ${failed[*]} (inputs in $crashes/)"
  exit 1
fi
