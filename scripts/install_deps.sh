#!/usr/bin/env bash
# Installs what irmocap needs on Debian bookworm: the Debian packages (compiler, CMake deps)
# and a Python virtual environment in .venv with the build and test packages from PyPI.
# Idempotent: a second run installs nothing new. Needs root (or sudo) for apt-get.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

# libusb-1.0-0-dev: aravis-0.8.pc requires libusb-1.0.pc, which libaravis-dev does not pull in.
debian_packages=(build-essential pkg-config cmake ninja-build libopencv-dev libglm-dev libtomlplusplus-dev libeigen3-dev
                 libceres-dev liboscpack-dev libdeflate-dev libpng-dev libaravis-dev libusb-1.0-0-dev aravis-tools
                 libgtest-dev libgmock-dev python3-venv python3-dev)
# Third-party readers the tests check our outputs with (Blender imports our BVH headless, assimp
# our CSM), the browser the `irmocap ui` tests drive (chromium, through playwright) and three.js,
# which the UI serves itself (no CDN); installed without their recommended extras.
reader_packages=(blender assimp-utils chromium libjs-three)
missing=()
for p in "${debian_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
missing_readers=()
for p in "${reader_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing_readers+=("$p")
done
if [ ${#missing[@]} -gt 0 ] || [ ${#missing_readers[@]} -gt 0 ]; then
  echo "irmocap: installing Debian packages: ${missing[*]} ${missing_readers[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  if [ ${#missing[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
  if [ ${#missing_readers[@]} -gt 0 ]; then
    DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing_readers[@]}" >/dev/null
  fi
fi

python="${PYTHON:-python3}"
"$python" -c 'import sys; assert sys.version_info >= (3, 11), "irmocap needs Python >= 3.11"'
if [ ! -x .venv/bin/python ]; then
  "$python" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -m pip install -q -r requirements-dev.txt 2>&1 | grep -v "^WARNING: Location" || true
