#!/usr/bin/env bash
# The trace bytes on another architecture (docs/MODEL.md §12): `cosim sim`
# built for TRIPLE and run under qemu-user beside this host's build, over
# the cases below; each case's trace.csv and timing.csv must be equal byte
# for byte, and their SHA-256 is printed.
#
#   scripts/cross-check.sh [--target TRIPLE] [--out DIR] [--no-build]
#
# TRIPLE defaults to aarch64-unknown-linux-gnu. Needs the target's standard
# library (`rustup target add TRIPLE`), a C linker for it (Debian:
# `apt-get install gcc-aarch64-linux-gnu`) and qemu-user (`apt-get install
# qemu-user`). The target's cosim is built without its `top` feature, so
# without iceoryx2: only in-process commands run under qemu. DIR (default a
# temporary folder, removed at the end) holds both runs of every case and
# the operator scenarios. Exit 0 when every case is equal; 1 on a
# difference or a missing tool, named in one line.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
TRIPLE=aarch64-unknown-linux-gnu
OUT=""
BUILD=1
while [ "$#" -gt 0 ]; do
  case "$1" in
    --target) TRIPLE="$2"; shift 2 ;;
    *) common_arg "$@"; shift "$TOOK" ;;
  esac
done
arch="${TRIPLE%%-*}"
linker="$arch-linux-gnu-gcc"
qemu="qemu-$arch"
for tool in "$linker" "$qemu"; do
  command -v "$tool" >/dev/null 2>&1 \
    || { echo "cross-check.sh: '$tool' not found (Debian: apt-get install gcc-$arch-linux-gnu qemu-user)" >&2; exit 1; }
done
if [ -z "$OUT" ]; then
  OUT="$(mktemp -d)"
  trap 'rm -rf "$OUT"' EXIT
fi
mkdir -p "$OUT"

upper="$(echo "$TRIPLE" | tr 'a-z-' 'A-Z_')"
build_bins cosim
if [ "$BUILD" = 1 ]; then
  rustup target list --installed 2>/dev/null | grep -qx "$TRIPLE" \
    || { echo "cross-check.sh: no standard library for $TRIPLE (run: rustup target add $TRIPLE)" >&2; exit 1; }
  (cd "$ROOT" && env "CARGO_TARGET_${upper}_LINKER=$linker" \
    cargo build --release --quiet -p cosim --no-default-features --target "$TRIPLE") \
    || { echo "cross-check.sh: the $TRIPLE build failed" >&2; exit 1; }
fi
host="$BIN/cosim"
cross="${BIN%/release}/$TRIPLE/release/cosim"
[ -x "$cross" ] || { echo "cross-check.sh: missing $cross (run without --no-build)" >&2; exit 1; }
sysroot="/usr/$arch-linux-gnu"

# A Milstein scenario whose f and ψ use every operator of docs/MODEL.md §12
# (ψ only the differentiable ones), on example2's controller; the Bouc–Wen
# exponent picks the closed form (n = 1: expm1, log1p; n = 2: tan, atanh,
# atan) or RK4 (n = 1.5: pow). These diverge within seconds: the check is
# about the bits of every step until then.
ops='0.001*(sin(x1) + cos(x2) + tan(0.1*x1) + asin(tanh(x1)) + acos(tanh(x2)) + atan(x1) + (x1 atan2 (1 + x2^2)) + sinh(0.1*x1) + cosh(0.1*x2) + tanh(x2) + asinh(x1) + acosh(1 + x1^2) + atanh(0.5*tanh(x2)) + exp(-x1^2) + ln(1 + x1^2) + log(2 + cos(x2)) + log2(1 + x2^2) + log10(1 + x1^2) + cbrt(x1) + floor(x1) + round(x2) + ceil(x1) + trunc(x2) + fract(x1) + abs(x1)^1.5)'
psi='0.2*sin(x1)*exp(-x2^2) + 0.01*sqrt(1 + 0.01*x2^2) + 0.01*ln(2 + sinh(0.1*x1)^2) + 0.01*atan(x2)'
for n in 1.0 1.5 2.0; do
  sed -e "s/^name = \"example2\"/name = \"all-operators-n$n\"/" \
      -e 's/integrator = "euler-maruyama"/integrator = "milstein"/' \
      -e "s/^n = 2.0/n = $n/" \
      -e "s|^f   = \[\"x2 - x1 + sin(x1)\", \"u\"\]|f   = [\"x2 - x1 + $ops\", \"u\"]|" \
      -e "s|^psi = \[\"0.5\*x1/(2 + x2^2)\", \"0\"\]|psi = [\"$psi\", \"0.1*tanh(x2)\"]|" \
      "$ROOT/scenarios/example2.toml" > "$OUT/all-operators-n$n.toml"
  grep -q atan2 "$OUT/all-operators-n$n.toml" \
    || { echo "cross-check.sh: scenarios/example2.toml changed; update the operator scenario here" >&2; exit 1; }
done

# name | arguments of `cosim sim`
cases=(
  "example2-200s|--scenario example2 --duration 200"
  "example1|--scenario example1 --duration 40"
  "example1-noise0.1|--scenario example1-noise0.1 --duration 40"
  "example2-random|--scenario example2 --duration 40 --switching random:0.5"
  "example2-sqrt-latency|--scenario example2-sqrt --duration 40 --latency uniform:0.2ms:0.8ms,loss:0.05 --actuation arrival"
  "example2-printed|--scenario example2-printed --duration 40"
  "linear1|--scenario linear1"
  "diverge|--scenario diverge"
  "all-operators-n1-random|--scenario $OUT/all-operators-n1.0.toml --duration 20 --switching random:0.5"
  "all-operators-n1.5-random|--scenario $OUT/all-operators-n1.5.toml --duration 20 --switching random:0.5"
  "all-operators-n2-markov|--scenario $OUT/all-operators-n2.0.toml --duration 40 --switching markov:0.5"
)
fail=0
printf '%-28s %8s  %-16s %s\n' case rows "trace sha256" result
for c in "${cases[@]}"; do
  name="${c%%|*}"
  read -r -a args <<< "${c#*|}"
  for side in host "$arch"; do
    dir="$OUT/$name/$side"
    rm -rf "$dir"
    if [ "$side" = host ]; then
      "$host" sim "${args[@]}" --out "$dir" > "$OUT/$name.$side.log" 2>&1 || true
    else
      "$qemu" -L "$sysroot" "$cross" sim "${args[@]}" --out "$dir" > "$OUT/$name.$side.log" 2>&1 || true
    fi
    [ -s "$dir/trace.csv" ] \
      || { echo "cross-check.sh: $name on $side wrote no trace: $(tail -1 "$OUT/$name.$side.log")" >&2; exit 1; }
  done
  result=equal
  for f in trace.csv timing.csv; do
    cmp -s "$OUT/$name/host/$f" "$OUT/$name/$arch/$f" || { result="DIFFERENT ($f)"; fail=1; }
  done
  rows=$(($(wc -l < "$OUT/$name/host/trace.csv") - 1))
  sum=$(sha256sum "$OUT/$name/host/trace.csv" | cut -c1-16)
  printf '%-28s %8d  %-16s %s\n' "$name" "$rows" "$sum" "$result"
done
if [ "$fail" = 0 ]; then
  echo "cross-check.sh: every trace.csv and timing.csv equal on $(uname -m) and $TRIPLE (qemu-user)"
else
  echo "cross-check.sh: traces differ between $(uname -m) and $TRIPLE" >&2
fi
exit "$fail"
