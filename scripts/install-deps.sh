#!/usr/bin/env bash
# Installs the Debian packages that building, testing and plotting lanefree need.
# (The npm packages of the browser test: scripts/install-npm-deps.sh, which `make deps` runs next.)
#
# Idempotent: asks dpkg-query which of PACKAGES are missing and installs only those
# (running `apt-get update` once first). Prints nothing when everything is present.
# Runs apt-get directly as root, through sudo otherwise.
set -euo pipefail

# One package per word; add new ones here.
PACKAGES="
  build-essential
  cmake
  ninja-build
  pkg-config
  libtomlplusplus-dev
  libcli11-dev
  libfmt-dev
  nlohmann-json3-dev
  libgtest-dev
  libgmock-dev
  libbenchmark-dev
  zlib1g-dev
  python3-numpy
  python3-matplotlib
  python3-dev
  pybind11-dev
  python3-pandas
  python3-dask
  python3-distributed
  chromium
  fonts-dejavu-core
"
# the browser test (tests/browser) runs on node and npm: the machine's own Node.js when it
# has one (it may not come from a Debian package), else Debian's
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  PACKAGES="$PACKAGES nodejs npm"
fi

# Recommended packages are left out to keep installs small; a package that needs its
# recommends (fonts for a browser, say) should be listed above by name.
APT_INSTALL_OPTS="-y -q --no-install-recommends"

is_installed() {
  local status
  status="$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null)" || return 1
  # "install ok installed" or "hold ok installed"; not "... half-installed" or "... config-files".
  [[ "$status" == *" installed" ]]
}

missing=()
for pkg in $PACKAGES; do
  if ! is_installed "$pkg"; then
    missing+=("$pkg")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi

if [[ "$(id -u)" -eq 0 ]]; then
  as_root=(env DEBIAN_FRONTEND=noninteractive)
elif command -v sudo >/dev/null 2>&1; then
  as_root=(sudo env DEBIAN_FRONTEND=noninteractive)
else
  echo "install-deps.sh: missing packages: ${missing[*]}" >&2
  echo "install-deps.sh: not root and sudo is not available; install them as root" >&2
  exit 1
fi

echo "install-deps.sh: installing ${missing[*]}"
"${as_root[@]}" apt-get update -q
# shellcheck disable=SC2086  # APT_INSTALL_OPTS is a list of words
"${as_root[@]}" apt-get install $APT_INSTALL_OPTS "${missing[@]}"

still_missing=()
for pkg in "${missing[@]}"; do
  if ! is_installed "$pkg"; then
    still_missing+=("$pkg")
  fi
done
if [[ ${#still_missing[@]} -ne 0 ]]; then
  echo "install-deps.sh: still not installed after apt-get: ${still_missing[*]}" >&2
  exit 1
fi
