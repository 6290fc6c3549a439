#!/usr/bin/env bash
# Installs the Debian 12 packages the build needs, only those missing, so it
# is safe to run again and again. Run as root.
set -euo pipefail

packages=(
  build-essential cmake ninja-build git
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libeigen3-dev
  libtorch-dev libopenblas0-pthread python3-torch
  python3-can python3-canmatrix can-utils iproute2
  slurm-wlm munge
  qemu-system-x86 busybox-static cpio
  clang libclang-rt-14-dev clang-format
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-dev libstdc++-arm-none-eabi-newlib qemu-system-arm
)

missing_packages() {
  missing=()
  for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
}

missing_packages
if ((${#missing[@]} > 0)); then
  if [[ $(id -u) -ne 0 ]]; then
    echo "deps: missing packages: ${missing[*]}; run as root (or: sudo apt-get install ${missing[*]})" >&2
    exit 1
  fi
  # Why the lock: the README's two commands may run at once on a fresh
  # machine, and the second apt-get stopped at once on apt's lock ("Could not
  # get lock /var/lib/apt/lists/lock"). One installs; the other waits, then
  # finds what is still missing. The timeouts wait out other apt users
  # (unattended-upgrades) instead of failing.
  exec 9>/run/lock/dsarl-deps.lock
  if ! flock -n 9; then
    echo "deps: another dsarl setup is installing packages; waiting for it"
    flock 9
  fi
  missing_packages
fi

if ((${#missing[@]} > 0)); then
  echo "deps: installing ${missing[*]}"
  apt-get -o DPkg::Lock::Timeout=600 update -qq
  DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "deps: all ${#packages[@]} packages present"
fi
