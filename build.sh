#!/usr/bin/env bash
# vsds set-up, build and run. The README's two commands:
#   bash build.sh demo   install what is missing, build, run the main job (the demo report)
#   bash build.sh test   install what is missing, build, run the whole test suite
# Also: bash build.sh build (set-up and build only), bash build.sh bench (run the benchmarks and
# write their tables to reports/bench/), bash build.sh format (clang-format the C++ sources),
#   bash build.sh sanitize (clang AddressSanitizer + UBSan build in build-sanitize/: the test suite
#   and every libFuzzer target of tests/fuzz, its corpus and VSDS_FUZZ_SECONDS (20) of new inputs).
#   VSDS_SANITIZE_SCOPE=full (the default) builds and runs the whole suite under the sanitizers;
#   =ci a quicker share: every fuzz target and the test programs of the parsing stages and the
#   real-time steps (SANITIZE_CI_TESTS below).
#   bash build.sh test (the README's second command, which .ci/run calls) runs the sanitize stage
#   after the normal suite: the whole suite and every fuzz corpus, with no new fuzz inputs unless
#   VSDS_FUZZ_SECONDS says so; VSDS_SANITIZE_IN_TEST=0 skips it (a quick local run).
# Idempotent: packages already installed are not touched, an up-to-date build does nothing.
set -euo pipefail
cd "$(dirname "$0")"

# Every Debian 12 package the build, the tests and the report need. build-essential and cmake
# because a minimal install has no compiler. pybind11-dev, python3-dev and python3-numpy build the
# Python module (build/python/vsds), python3-pytest runs its suite. libcpp-httplib-dev serves the
# live monitor (src/monitor) and libjs-dygraphs is the charting library its page loads from vsds.
PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev libsuitesparse-dev libnlopt-cxx-dev libboost-dev
  nlohmann-json3-dev libcli11-dev libmatio-dev liblapacke-dev libssl-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcomedi-dev
  python3 python3-matplotlib
  pybind11-dev python3-dev python3-numpy python3-pytest
  clang-format
  clang libclang-rt-14-dev
  libcpp-httplib-dev libjs-dygraphs
)
# Test-only: installed by `bash build.sh test` alone, never a runtime or build dependency. Octave
# loads the MAT files vsds writes and checks their values (tests/matfile/octave_mat_test.py).
# chromium, chromium-driver and python3-selenium drive the monitor page in a headless browser
# (tests/monitor/browser_e2e.py).
TEST_PACKAGES=(octave chromium chromium-driver python3-selenium)

# Installs what is missing of the packages given (apt-get as root; otherwise prints the line).
install_missing() {
  local missing=()
  for p in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" -ne 0 ]; then
      echo "vsds: these Debian packages are missing; install them as root and re-run:" >&2
      echo "  apt-get update && apt-get install -y ${missing[*]}" >&2
      exit 2
    fi
    echo "vsds: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}
if [ "${1:-demo}" = "test" ]; then
  install_missing "${PACKAGES[@]}" "${TEST_PACKAGES[@]}"
else
  install_missing "${PACKAGES[@]}"
fi

# The C++ sources clang-format checks (bash build.sh test) and rewrites (bash build.sh format).
cxx_sources() {
  local dirs=()
  for d in src apps tests python; do [ -d "$d" ] && dirs+=("$d"); done
  find "${dirs[@]}" \( -name '*.cc' -o -name '*.h' \) -print0
}

JOBS=${VSDS_JOBS:-2}
mkdir -p build
cmake_args=(-S . -B build -DCMAKE_BUILD_TYPE=Release)
if [ "${CI:-}" = "true" ]; then cmake_args+=(-DVSDS_WERROR=ON); fi
if [ ! -f build/CMakeCache.txt ] || [ "${CI:-}" = "true" ]; then
  if ! cmake "${cmake_args[@]}" >build/configure.log 2>&1; then
    cat build/configure.log >&2
    echo "vsds: cmake configure failed (log: build/configure.log)" >&2
    exit 1
  fi
fi
# The build log goes to a file; only failures are shown, so an up-to-date tree prints nothing.
if ! cmake --build build -j"$JOBS" >build/build.log 2>&1; then
  grep -E -B2 -A12 'error|Error' build/build.log | head -n 200 >&2 || tail -n 100 build/build.log >&2
  echo "vsds: build failed (full log: build/build.log)" >&2
  exit 1
fi

# The test programs of VSDS_SANITIZE_SCOPE=ci: the parsers and writers of bad input (JSON, text,
# atomic files; logs and MAT files; the controller config; the UDP, Net F/T and log-writer paths),
# and the simulated rig's and the controller's real-time steps (their allocation counter runs
# through ASan's hooks there).
SANITIZE_CI_TESTS=(common_test ingest_test matfile_test config_test runtime_test sim_test control_test)

# The checking build: the suite under AddressSanitizer + UBSan, then the fuzz targets. Its own
# folder and compiler (clang, for libFuzzer); the normal build above stays g++.
sanitize_stage() {
  local dir=build-sanitize scope=${1:-full} default_seconds=${2:-20}
  mkdir -p "$dir"
  if [ ! -f "$dir/CMakeCache.txt" ] || [ "${CI:-}" = "true" ]; then
    local args=(-S . -B "$dir" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG"
      -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DVSDS_FUZZ=ON
      -DVSDS_BUILD_BENCHMARKS=OFF -DVSDS_TEST_TIMEOUT_SCALE=4)
    if command -v ccache >/dev/null; then args+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
    if ! cmake "${args[@]}" >"$dir/configure.log" 2>&1; then
      cat "$dir/configure.log" >&2
      echo "vsds: sanitize configure failed (log: $dir/configure.log)" >&2
      return 1
    fi
  fi
  local targets=()
  if [ "$scope" = ci ]; then
    mapfile -t targets <"$dir/fuzz/targets.txt"
    targets=(--target "${targets[@]}" "${SANITIZE_CI_TESTS[@]}")
  elif [ "$scope" != full ]; then
    echo "vsds: VSDS_SANITIZE_SCOPE must be full or ci, not '$scope'" >&2
    return 2
  fi
  if ! cmake --build "$dir" -j"$JOBS" "${targets[@]}" >"$dir/build.log" 2>&1; then
    grep -E -B2 -A12 'error|Error' "$dir/build.log" | head -n 200 >&2 || tail -n 100 "$dir/build.log" >&2
    echo "vsds: sanitize build failed (full log: $dir/build.log)" >&2
    return 1
  fi
  # Undefined behaviour and memory errors abort the test that hit them, with a stack trace.
  export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  # Third-party leaks that are not vsds' (tests/fuzz/lsan.supp says which and why).
  export LSAN_OPTIONS="suppressions=$PWD/tests/fuzz/lsan.supp:print_suppressions=0"
  # Scope ci runs its test programs (each labelled with its name) and the fuzz corpora.
  local select=()
  if [ "$scope" = ci ]; then
    local labels
    labels=$(IFS='|'; echo "fuzz|${SANITIZE_CI_TESTS[*]}")
    select=(-L "^($labels)\$")
  fi
  ctest --test-dir "$dir" --output-on-failure -j"$JOBS" "${select[@]}"
  # New inputs for a bounded time per target, from its committed corpus; new interesting inputs go
  # to a scratch folder (the committed corpus stays as reviewed), crashes to fuzz-artifacts/.
  # `test` runs the corpora only (above, deterministic): new inputs for a time budget explore a
  # machine-dependent number of inputs, and found a libhdf5 hang on a corrupt v7.3 file that vsds
  # does not guard yet (tests/fuzz/README.md). VSDS_FUZZ_SECONDS=N turns them on in any scope.
  local seconds=${VSDS_FUZZ_SECONDS:-$default_seconds} failed=0
  if [ "$seconds" = 0 ]; then return 0; fi
  mkdir -p "$dir/fuzz-artifacts"
  while read -r target; do
    [ -n "$target" ] || continue
    local scratch="$dir/fuzz-new/$target"
    mkdir -p "$scratch"
    if ! "$dir/fuzz/$target" -max_total_time="$seconds" -seed=1 -rss_limit_mb=2048 -timeout=20 \
        -artifact_prefix="$dir/fuzz-artifacts/$target-" "$scratch" "tests/fuzz/corpus/$target" \
        >"$dir/fuzz-$target.log" 2>&1; then
      tail -n 40 "$dir/fuzz-$target.log" >&2
      echo "vsds: fuzz target $target failed (log: $dir/fuzz-$target.log; reproducer in $dir/fuzz-artifacts/)" >&2
      failed=1
    fi
  done <"$dir/fuzz/targets.txt"
  return $failed
}

case "${1:-demo}" in
  demo)
    ./build/bin/vsds demo --out reports/demo
    ;;
  test)
    # The tree is kept clang-formatted (.clang-format, Google style); an unformatted file fails here.
    if ! cxx_sources | xargs -0 clang-format --dry-run -Werror 2>build/format.log; then
      head -n 40 build/format.log >&2
      echo "vsds: files not clang-formatted (run: bash build.sh format)" >&2
      exit 1
    fi
    ctest --test-dir build --output-on-failure -j"$JOBS"
    if [ "${VSDS_SANITIZE_IN_TEST:-1}" = "1" ]; then sanitize_stage "${VSDS_SANITIZE_SCOPE:-full}" 0; fi
    ;;
  sanitize)
    sanitize_stage "${VSDS_SANITIZE_SCOPE:-full}"
    ;;
  build)
    ;;
  format)
    cxx_sources | xargs -0 clang-format -i
    ;;
  bench)
    # Every tests/bench/*_bench program, one table per stage into reports/bench/ (stamped with the
    # commit, date, CPU and load; the READMEs link to or embed them).
    /usr/bin/python3 tests/bench/make_tables.py --build-dir build
    # The fidelity design on five perturbed rigs, the workflow re-run on each (~5 min on 2 cores).
    /usr/bin/python3 tests/bench/fidelity_robustness.py --build-dir build
    # data/designs/README.md's weight and fidelity studies on the demo's artifacts (~1.5 min).
    /usr/bin/python3 tests/bench/design_studies.py --build-dir build
    # The tracking NRMSE budget of the demo's fidelity runs, one rig noise source off at a time,
    # and the same design with the ripple band (~10 min on 2 cores).
    /usr/bin/python3 tests/bench/tracking_budget.py --build-dir build
    /usr/bin/python3 tests/bench/rig_calibration.py --build-dir build  # data/rig/README.md (~20 s CPU)
    # The monitor's end-to-end run in headless chromium, its two pages saved for the report.
    /usr/bin/python3 tests/monitor/browser_e2e.py --vsds build/bin/vsds --source . \
      --work build/tmp/monitor_e2e_bench --screenshots reports/monitor
    # Resident memory after a 1- and a 10-minute lock-step run (issue 19: long runs stream; ~1 min).
    /usr/bin/python3 tests/bench/long_run_memory.py --build-dir build
    ;;
  *)
    echo "usage: bash build.sh [demo|test|build|bench|format|sanitize]" >&2
    exit 2
    ;;
esac
