#!/usr/bin/env bash
# Installs everything cycles-filter needs from Debian 12 packages (as root, or through sudo).
set -euo pipefail
packages=(
  cmake g++ make pkg-config python3 nodejs
  libopenimageio-dev openimageio-tools libopenexr-dev libdeflate-dev libisal-dev libopencolorio-dev libtbb-dev
  nlohmann-json3-dev libcli11-dev libgtest-dev libbenchmark-dev
  blender blender-data librsvg2-bin clang libclang-rt-14-dev xvfb xauth libgl1-mesa-dri
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "install-deps: apt-get install ${missing[*]}"
$sudo apt-get update -q
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
