#!/usr/bin/env bash
# vsds set-up, build and run. The README's two commands:
#   bash build.sh demo   install what is missing, build, run the main job (the demo report)
#   bash build.sh test   install what is missing, build, run the whole test suite
# Also: bash build.sh build (set-up and build only), bash build.sh bench (run the benchmarks and
# write their tables to reports/bench/).
# Idempotent: packages already installed are not touched, an up-to-date build does nothing.
set -euo pipefail
cd "$(dirname "$0")"

# Every Debian 12 package the build, the tests and the report need. build-essential and cmake
# because a minimal install has no compiler.
PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev libsuitesparse-dev libnlopt-cxx-dev
  nlohmann-json3-dev libcli11-dev libmatio-dev liblapacke-dev libssl-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcomedi-dev
  python3 python3-matplotlib
  clang-format
)

missing=()
for p in "${PACKAGES[@]}"; do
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
    ;;
  *)
    echo "usage: bash build.sh [demo|test|build|bench|format]" >&2
    exit 2
    ;;
esac
