#!/usr/bin/env bash
# Builds the six firmware binaries (release) in f32 and in f64, runs each in QEMU (mps2-an386, see
# .cargo/config.toml) under a timeout, prints their result lines and the size of each ELF.
#
#   ./run.sh                 # all six: pd ct nn gt mpc mpc_horizons
#   ./run.sh gt ct           # some
#   TIMEOUT=120 ./run.sh     # seconds per run (default 90; a run takes ~12-15 s)
#   SCALARS=f32 ./run.sh     # only the f32 build (default: f32 and f64)
#
# Needs qemu-system-arm, and a `size` for ARM ELF: arm-none-eabi-size (Debian
# binutils-arm-none-eabi) or llvm-size (rustup component llvm-tools).
# Exit status: 0 if every firmware exited 0, 2 if a tool above is missing (nothing was built), else 1.
set -euo pipefail
cd "$(dirname "$0")"

bins=("$@")
[ ${#bins[@]} -eq 0 ] && bins=(pd ct nn gt mpc mpc_horizons)
timeout_s=${TIMEOUT:-90}
target=thumbv7em-none-eabihf

if command -v arm-none-eabi-size >/dev/null; then
    size_tool=arm-none-eabi-size
elif size_tool=$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-size 2>/dev/null | head -n1) && [ -n "$size_tool" ]; then
    :
else
    echo "run.sh: no arm-none-eabi-size or llvm-size (apt-get install binutils-arm-none-eabi, or rustup component add llvm-tools)" >&2
    exit 2
fi
command -v qemu-system-arm >/dev/null || { echo "run.sh: qemu-system-arm not found (apt-get install qemu-system-arm)" >&2; exit 2; }
rustup target list --installed 2>/dev/null | grep -qx "$target" \
    || { echo "run.sh: target $target not installed (rustup target add $target)" >&2; exit 2; }

# Two builds: the f32 default (the FPU's precision) and the feature `f64` (software floating
# point), each in its own target dir so that both ELFs stay.
scalars=(${SCALARS:-f32 f64})
for s in "${scalars[@]}"; do
    case $s in
        f32) cargo build --release --bins ;;
        f64) cargo build --release --bins --features f64 --target-dir target/f64 ;;
        *) echo "run.sh: unknown scalar $s (f32 or f64)" >&2; exit 2 ;;
    esac
done
elf_dir_of() { [ "$1" = f32 ] && echo "target/$target/release" || echo "target/f64/$target/release"; }

# The runner of .cargo/config.toml, so that this script and `cargo run` run the same machine.
runner=$(sed -n 's/^runner *= *"\(.*\)"$/\1/p' .cargo/config.toml)
# The twelve runs at once: each QEMU sleeps most of its time (virtual time follows the host's clock
# while the core waits for SysTick), and the instruction counts do not depend on the host's load.
logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
run_one() { # scalar bin
    local start rc ms
    start=$(date +%s%N)
    # shellcheck disable=SC2086 # the runner is a command line
    if timeout --foreground "$timeout_s" $runner "$(elf_dir_of "$1")/$2" </dev/null >"$logs/$1-$2.out" 2>&1; then
        rc=0
    else
        rc=$?
    fi
    ms=$((($(date +%s%N) - start) / 1000000))
    printf 'wmr-firmware controller=%s scalar=%s exit=%d wall_s=%d.%03d%s\n' "$2" "$1" "$rc" $((ms / 1000)) $((ms % 1000)) \
        "$([ "$rc" -eq 124 ] && echo ' timeout=true' || true)" >>"$logs/$1-$2.out"
    echo "$rc" >"$logs/$1-$2.rc"
}
for s in "${scalars[@]}"; do
    for b in "${bins[@]}"; do
        run_one "$s" "$b" &
    done
done
wait
status=0
for s in "${scalars[@]}"; do
    for b in "${bins[@]}"; do
        echo "== $b ($s)"
        cat "$logs/$s-$b.out"
        [ "$(cat "$logs/$s-$b.rc")" -eq 0 ] || status=1
    done
done

echo "== size ($size_tool; text = flash, data = flash + RAM, bss = RAM; the stack is not included)"
for s in "${scalars[@]}"; do
    echo "-- $s"
    (cd "$(elf_dir_of "$s")" && "$size_tool" "${bins[@]}")
done
exit $status
