#!/usr/bin/env bash
# Installs what irmocap needs on Debian bookworm: the Debian packages (compiler, CMake deps)
# and a Python virtual environment in .venv with the build and test packages from PyPI.
# Idempotent: a second run installs nothing new. Needs root (or sudo) for apt-get.
#   bash scripts/install_deps.sh          everything the tests need
#   bash scripts/install_deps.sh --demo   only what building and running irmocap needs (the demo)
set -euo pipefail
demo_only=false
[ "${1:-}" = "--demo" ] && demo_only=true
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

# libusb-1.0-0-dev: aravis-0.8.pc requires libusb-1.0.pc, which libaravis-dev does not pull in.
# cyclonedds-dev + cyclonedds-tools (idlc): camera nodes and the dds: source (IRMOCAP_WITH_DDS).
debian_packages=(build-essential pkg-config cmake ninja-build libopencv-dev libglm-dev libtomlplusplus-dev libeigen3-dev
                 libceres-dev liboscpack-dev libdeflate-dev libpng-dev libaravis-dev libusb-1.0-0-dev aravis-tools
                 cyclonedds-dev cyclonedds-tools libgtest-dev libgmock-dev python3-venv python3-dev)
# Third-party readers the tests check our outputs with (Blender imports our BVH headless, assimp
# our CSM), the browser the `irmocap ui` tests drive (chromium, through playwright) and three.js,
# which the UI serves itself (no CDN); installed without their recommended extras.
reader_packages=(blender assimp-utils chromium libjs-three)
$demo_only && reader_packages=(libjs-three)
missing=()
for p in "${debian_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
missing_readers=()
for p in "${reader_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing_readers+=("$p")
done
if [ ${#missing[@]} -gt 0 ] || [ ${#missing_readers[@]} -gt 0 ]; then
  echo "irmocap: installing Debian packages (a few minutes): ${missing[*]} ${missing_readers[*]}"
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
  echo "irmocap: creating the Python environment .venv (activate it with: source .venv/bin/activate)"
  "$python" -m venv .venv
fi
quiet_pip() {
  local out
  if ! out="$(.venv/bin/python -m pip install -q --disable-pip-version-check "$@" 2>&1)"; then
    printf '%s\n' "$out" >&2
    echo "irmocap: pip install $* failed (above)" >&2
    return 1
  fi
  printf '%s\n' "$out" | grep -v -e "^WARNING: Location" -e "^$" || true
}
if $demo_only; then
  # The build backend; `pip install .` then brings the run-time packages (pyproject.toml).
  echo "irmocap: Python build packages (scikit-build-core, pybind11) ..."
  quiet_pip "scikit-build-core>=0.10" "pybind11>=2.12"
else
  echo "irmocap: Python build and test packages (requirements-dev.txt; the first time about a minute) ..."
  quiet_pip --upgrade pip
  quiet_pip -r requirements-dev.txt
fi
