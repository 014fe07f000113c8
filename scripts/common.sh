# Sourced by the scripts that run a release binary: sets ROOT (the
# checkout), BIN (its release folder) and SCRIPT, and defines
#
#   build_bins BINARY...
#   build_then_exec BINARY [ARGS...]
#
# `build_bins` builds with `cargo build --release --quiet --workspace
# --bins` unless BUILD=0 (--no-build) or cargo is absent, and checks that
# each BIN/BINARY exists. `build_then_exec` drops --no-build from ARGS,
# does that for BINARY, and execs it with the rest of ARGS (in the
# caller's folder). The build is `--workspace --bins`: the features of the
# whole workspace, as `cargo build --release --workspace` and the tests
# resolve them, so that a script after the tests (or the tests after a
# script) rebuilds nothing. A subset of the packages (`-p ...`) resolves
# other features and rebuilds every crate.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[1]}")/.." && pwd)"
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release"
SCRIPT="$(basename "${BASH_SOURCE[1]}")"

# For the scripts that parse their own arguments: `usage` prints the
# caller's header comment (its --help), `bad_arg ARG` says in one line that
# ARG is unknown and exits 1.
usage() {
  awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$ROOT/scripts/$SCRIPT"
}
bad_arg() {
  echo "$SCRIPT: unknown argument '$1' (see --help)" >&2
  exit 1
}

# The flags of those scripts that are alike in each: `common_arg "$@"`
# takes --out DIR (sets OUT), --no-build (sets BUILD=0) or -h/--help, and
# sets TOOK to the words it took; anything else is refused (`bad_arg`).
common_arg() {
  case "$1" in
    --out)
      [ "$#" -ge 2 ] || { echo "$SCRIPT: --out needs a folder" >&2; exit 1; }
      OUT="$2"; TOOK=2 ;;
    --no-build) BUILD=0; TOOK=1 ;;
    -h|--help) usage; exit 0 ;;
    *) bad_arg "$1" ;;
  esac
}

build_bins() {
  if [ "${BUILD:-1}" = 1 ] && command -v cargo >/dev/null 2>&1; then
    (cd "$ROOT" && cargo build --release --quiet --workspace --bins) \
      || { echo "$SCRIPT: cargo build failed" >&2; exit 1; }
  fi
  local b
  for b in "$@"; do
    [ -x "$BIN/$b" ] || { echo "$SCRIPT: missing $BIN/$b (run: cargo build --release --workspace)" >&2; exit 1; }
  done
}

build_then_exec() {
  local binary="$1" a
  shift
  local args=()
  for a in "$@"; do
    case "$a" in
      --no-build) BUILD=0 ;;
      *) args+=("$a") ;;
    esac
  done
  build_bins "$binary"
  exec "$BIN/$binary" "${args[@]}"
}
