#!/usr/bin/env bash
# Installs the npm packages of the browser test (tests/browser: playwright-core, which drives
# Debian's /usr/bin/chromium and downloads no browser) with `npm ci`, from package-lock.json.
#
# Idempotent: skips npm when node_modules was installed from the same package-lock.json
# (a copy of it is kept in node_modules/.lanefree-lock). Prints nothing then.
set -euo pipefail

dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../tests/browser" && pwd)"
stamp="$dir/node_modules/.lanefree-lock"

if [[ -f "$stamp" ]] && cmp -s "$stamp" "$dir/package-lock.json"; then
  exit 0
fi
if ! command -v npm >/dev/null 2>&1; then
  echo "install-npm-deps.sh: npm not found: run scripts/install-deps.sh first" >&2
  exit 1
fi

echo "install-npm-deps.sh: npm ci in tests/browser"
# no browser download (playwright-core has none anyway), no audit or funding requests
(cd "$dir" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
cp "$dir/package-lock.json" "$stamp"
