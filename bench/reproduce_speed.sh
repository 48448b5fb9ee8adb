#!/usr/bin/env bash
# The wall and CPU time of `deltaest reproduce` for two installed trees, measured alternately
# (A, B, A, B, ...) so that a change of the machine's load falls on both alike.
#
#   bench/reproduce_speed.sh A_PYTHONPATH B_PYTHONPATH [PAIRS] [JOBS...]
#
# Each tree is a directory holding a `deltaest` package with its `_core` extension (for
# example a copy of an older commit's site-packages/deltaest); an empty string uses the
# installed package. PAIRS defaults to 3, JOBS to "1 default". Prints one line per run (wall,
# CPU = user + sys from /usr/bin/time -v, the load average before it) and the medians.
# DELTAEST (default: `deltaest` on PATH) is the command run, REPRODUCE_ARGS (e.g.
# "--duration 1") extra arguments. The runs write to a temporary directory removed at the end.
set -euo pipefail
a=${1?A_PYTHONPATH}; b=${2?B_PYTHONPATH}; pairs=${3:-3}; shift $(( $# < 3 ? $# : 3 ))
jobs_list=${*:-1 default}
cmd=${DELTAEST:-deltaest}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for jobs in $jobs_list; do
  for rep in $(seq "$pairs"); do
    for side in A B; do
      tree=$a; [ "$side" = B ] && tree=$b
      args=(reproduce --out "$tmp/out_$side" --force ${REPRODUCE_ARGS:-})
      [ "$jobs" != default ] && args+=(--jobs "$jobs")
      load=$(cut -d' ' -f1 /proc/loadavg)
      PYTHONPATH=$tree /usr/bin/time -v -o "$tmp/time" "$cmd" "${args[@]}" > /dev/null 2>&1
      wall=$(awk -F': ' '/Elapsed \(wall/ {n = split($2, p, ":"); s = 0;
             for (i = 1; i <= n; i++) s = 60 * s + p[i]; print s}' "$tmp/time")
      cpu=$(awk -F': ' '/User time|System time/ {s += $2} END {print s}' "$tmp/time")
      echo "jobs=$jobs $side wall $wall s cpu $cpu s load $load" | tee -a "$tmp/runs"
    done
  done
  for side in A B; do
    awk -v side="$side" -v jobs="jobs=$jobs" '
      function median(x, n,    i, j, t) {
        for (i = 1; i <= n; i++)
          for (j = i + 1; j <= n; j++)
            if (x[j] < x[i]) { t = x[i]; x[i] = x[j]; x[j] = t }
        if (n % 2) return x[(n + 1) / 2]
        return (x[n / 2] + x[n / 2 + 1]) / 2
      }
      $1 == jobs && $2 == side { w[++n] = $4; c[n] = $7 }
      END { printf "%s %s median wall %.1f s cpu %.1f s\n", jobs, side, median(w, n), median(c, n) }
    ' "$tmp/runs"
  done
done
