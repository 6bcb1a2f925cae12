#!/usr/bin/env bash
# Installs every Debian package that cad2skill's build and tests need.
# Idempotent: quiet and fast when everything is already present.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git clang-format clang libclang-rt-14-dev
  libassimp-dev libeigen3-dev
  libbullet-dev libbullet-extras-dev
  libocct-data-exchange-dev libocct-foundation-dev libocct-modeling-data-dev
  libocct-modeling-algorithms-dev
  libembree-dev libtbb-dev libopencv-dev
  libonnx-dev libprotobuf-dev protobuf-compiler
  libtorch-dev libopenblas0-pthread
  liblz4-dev libbz2-dev
  libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libgles-dev
  nlohmann-json3-dev libyaml-cpp-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev libspdlog-dev libfmt-dev
  chromium
  slurm-wlm munge
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages: ${missing[*]}" >&2
  echo "install-deps: run as root (or with sudo) to install them" >&2
  exit 1
fi

echo "install-deps: installing ${#missing[@]} package(s): ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# Packages with daemons (slurm-wlm, munge) are installed, not started: the Slurm test starts its
# own. Where no policy says so already, one that denies starting services is in place meanwhile.
policy=/usr/sbin/policy-rc.d
if [ ! -e "$policy" ]; then
  printf '#!/bin/sh\nexit 101\n' > "$policy"
  chmod 755 "$policy"
  trap 'rm -f "$policy"' EXIT
fi
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
