#!/usr/bin/env bash
# Installs suhmo's build and test dependencies from Debian 12 packages (idempotent; needs root or sudo).
# Optional parts: SUHMO_SETUP_MEDIA=0 skips dlib/FFmpeg/giflib (extraction, GIFs);
#                 SUHMO_SETUP_TORCH=1 adds python3-torch + OpenBLAS (only for the PyTorch cross-check and benchmarks).
set -euo pipefail
packages=(build-essential cmake g++ libeigen3-dev catch2 libcxxopts-dev libstb-dev libdnnl-dev libopenmpi-dev openmpi-bin)
if [ "${SUHMO_SETUP_MEDIA:-1}" = 1 ]; then
  packages+=(libdlib-dev libdlib-data libavformat-dev libavcodec-dev libswscale-dev libavutil-dev libgif-dev
             libblas-dev liblapack-dev pkg-config)
fi
if [ "${SUHMO_SETUP_TORCH:-0}" = 1 ]; then
  packages+=(python3-torch python3-numpy libopenblas0-openmp)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages already installed"
  exit 0
fi
echo "setup: installing with apt-get: ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
