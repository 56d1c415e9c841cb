#!/usr/bin/env bash
# Installs the Debian 12 packages angioforce needs, only those that are missing.
#   scripts/install-deps.sh build   what `make run` needs (compilers, libraries, node for the UI)
#   scripts/install-deps.sh test    plus what `make test` needs (chromium, clang for the fuzzer,
#                                   mono-devel for the C# binding test, Debian's Python with
#                                   pybind11, numpy and pytest for the Python package's tests)
set -euo pipefail
mode=${1:-build}

build_pkgs=(build-essential cmake ninja-build pkg-config git
  libeigen3-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libserialport-dev libboost-dev libmujoco-dev libpugixml-dev zlib1g-dev
  nodejs npm)
test_pkgs=(chromium clang libclang-rt-14-dev mono-devel
  python3-dev pybind11-dev python3-numpy python3-pytest)

pkgs=("${build_pkgs[@]}")
[ "$mode" = test ] && pkgs+=("${test_pkgs[@]}")

missing=()
for p in "${pkgs[@]}"; do
  # a command already on PATH counts for node/npm (e.g. installed from NodeSource)
  case $p in nodejs) command -v node >/dev/null && continue ;; npm) command -v npm >/dev/null && continue ;; esac
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "installing missing packages: ${missing[*]}"
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
