# Sourced by the tests (tests/integration/lib.sh) and the bridge benchmark.
# The npm folder of a test's independent clients ($1: the test's folder, with
# package.json and its *.mjs), installed once per user (npm's cache too), not
# once per build tree; sets npm_dir. False when npm or the registry is missing
# (the log: $npm_dir/npm-install.log).
npm_checks() {
  local src="$1"
  npm_dir="${QUAD_NPM_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/quad-testbed}/$(basename "$src")_check"
  mkdir -p "$npm_dir"
  cmp -s "$src/package.json" "$npm_dir/package.json" || rm -rf "$npm_dir/node_modules" "$npm_dir/.installed"  # other versions
  cp "$src"/package.json "$src"/*.mjs "$npm_dir/"
  [ -f "$npm_dir/.installed" ] && return 0
  command -v npm >/dev/null 2>&1 || { echo "npm not found" > "$npm_dir/npm-install.log"; return 1; }
  (cd "$npm_dir" && timeout 300 npm install --no-audit --no-fund --loglevel=error > "$npm_dir/npm-install.log" 2>&1) || return 1
  touch "$npm_dir/.installed"
}
