#!/usr/bin/env bash
# CONTRIBUTING.md's recipes "Adding a disturbance kind" and "Adding a reference kind", checked.
#
# Each recipe is four patches here, one per step (<recipe>-<k>-<step>.patch), that together add
# a toy kind exactly as CONTRIBUTING.md says: the disturbance `torque_ramp` and the reference
# `parked`. On a copy of the working tree (tracked and untracked, not ignored, files as they are
# now, so it can run before a commit), for each recipe:
#
#   - all four steps: `cargo test -p wmr-sim --test kinds_documented` must pass (the toy kind
#     builds, is documented, runs and, for a disturbance, acts), and `cargo fmt --check` too;
#   - without step k (the other three applied): that command must fail, as CONTRIBUTING.md says
#     it does: steps 1-3 forgotten fail to compile, step 4 (the docs) forgotten fails the test.
#
# It prints one line per case and exits 1 if any case is not as it must be (with the end of
# that case's cargo output), 0 otherwise. The copy, and the build unless it is kept (below), are
# removed on exit.
#
#   .ci/recipes/check.sh
#   WMR_RECIPES_TARGET_DIR=target/recipes .ci/recipes/check.sh   # keep the build: reruns are incremental
#
# Without WMR_RECIPES_TARGET_DIR the build goes to the temporary folder (a cold build each run).
# A path given is used as CARGO_TARGET_DIR (relative: to the repository root), with the copy
# beside it at a fixed path that keeps the files' times, so a rerun rebuilds only what the
# patches change, incrementally (one run at a time per path: a second one stops at once).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(git -C "$here" rev-parse --show-toplevel)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/wmr-recipes.XXXXXX")
tree=$tmp/tree
trap 'rm -rf "$tmp" "$tree"' EXIT
trap 'exit 130' INT TERM
if [ -n "${WMR_RECIPES_TARGET_DIR:-}" ]; then
    target=$WMR_RECIPES_TARGET_DIR
    case $target in /*) ;; *) target=$root/$target ;; esac
    mkdir -p "$target"
    exec 9>"$target/recipes.lock"
    flock -n 9 || { echo "recipes: another run is using $target"; exit 1; }
    # The copy at a fixed path beside the build: rustc's incremental caches name the source
    # files by their paths, so they stay valid from one run to the next.
    tree=$target/recipes-tree
    rm -rf "$tree"
else
    target=$tmp/target
fi
export CARGO_TARGET_DIR=$target CARGO_TERM_COLOR=never RUST_BACKTRACE=0

start=$SECONDS
echo "recipes: copying $root (its working tree) to $tree; CARGO_TARGET_DIR=$target"
mkdir -p "$tree"
(cd "$root" && git ls-files -z --cached --others --exclude-standard |
    tar --null --files-from=- --ignore-failed-read --warning=no-failed-read -cf - | tar -xf - -C "$tree")
# A repository of its own in the copy (nothing is committed): `git apply` and `git checkout`
# work on it whatever repository the temporary folder is in.
git -C "$tree" init -q && git -C "$tree" add -A

# The file each step edits (CONTRIBUTING.md); a patch that edits another is wrong.
declare -A file=(
    [disturbance-1]=crates/wmr-sim/src/disturbance_spec.rs [disturbance-2]=crates/wmr-sim/src/disturbance.rs
    [disturbance-3]=crates/wmr-sim/src/build.rs [disturbance-4]=docs/scenarios.md
    [reference-1]=crates/wmr-sim/src/reference_spec.rs [reference-2]=crates/wmr-sim/src/reference.rs
    [reference-3]=crates/wmr-sim/src/build.rs [reference-4]=docs/scenarios.md
)
steps=(spec runtime build docs)
wrong=0

patch_of() { ls "$here/$1-$2-"*.patch; }

# apply RECIPE CASE K...: applies those steps' patches to the copy (or says which does not apply).
apply() {
    local recipe=$1 label=$2 k p
    shift 2
    for k in "$@"; do
        p=$(patch_of "$recipe" "$k")
        if ! git -C "$tree" apply "$p" 2>"$tmp/apply.log"; then
            echo "$recipe: $label: $(basename "$p") does not apply to this tree -- WRONG (update the patch):"
            sed 's/^/    | /' "$tmp/apply.log"
            return 1
        fi
    done
}

# outcome: runs the test on the copy; prints "pass", "fails to compile" or "the test fails".
outcome() {
    if (cd "$tree" && cargo test -p wmr-sim --test kinds_documented) >"$tmp/cargo.log" 2>&1; then
        echo pass
    elif grep -q '^error: could not compile' "$tmp/cargo.log"; then
        echo "fails to compile"
    else
        echo "the test fails"
    fi
}

# why: the first compile error or test problem of the last cargo output (what caught the case).
why() {
    grep -m1 -E '^error(\[E[0-9]+\])?: |has no example|does not (parse|build|act)|the run does not complete' "$tmp/cargo.log" |
        grep -v '^error: could not compile' | sed 's/^ *//; s/: add a .*//' | cut -c1-140
}

# report RECIPE CASE GOT EXPECTED T0: one line; a wrong case adds the end of cargo's output.
report() {
    local secs=$((SECONDS - $5))
    if [ "$3" = "$4" ]; then
        if [ "$3" = pass ]; then echo "$1: $2: pass (${secs} s)"; else echo "$1: $2: $3 (as it must; ${secs} s): $(why)"; fi
    else
        echo "$1: $2: $3 -- WRONG, it must: $4 (${secs} s)"
        sed 's/^/    | /' "$tmp/cargo.log" | tail -n 30
        wrong=$((wrong + 1))
    fi
}

for recipe in disturbance reference; do
    for k in 1 2 3 4; do
        p=$(patch_of "$recipe" "$k")
        touched=$(git -C "$tree" apply --numstat "$p" | cut -f3)
        if [ "$touched" != "${file[$recipe-$k]}" ]; then
            echo "$recipe: $(basename "$p") edits '$touched', not step $k's file ${file[$recipe-$k]}"
            wrong=$((wrong + 1))
        fi
    done

    t0=$SECONDS
    if apply "$recipe" "all 4 steps" 1 2 3 4; then
        got=$(outcome)
        if [ "$got" = pass ] && ! (cd "$tree" && cargo fmt --all --check) >"$tmp/cargo.log" 2>&1; then
            got="passes but is not rustfmt-clean"
        fi
        report "$recipe" "all 4 steps" "$got" pass "$t0"
        # Step 4 first: from here it only reverts the docs, so nothing is rebuilt.
        t0=$SECONDS
        git -C "$tree" apply -R "$(patch_of "$recipe" 4)"
        report "$recipe" "without step 4 (docs)" "$(outcome)" "the test fails" "$t0"
    else
        wrong=$((wrong + 1))
    fi
    for k in 1 2 3; do
        git -C "$tree" checkout -q -- .
        t0=$SECONDS
        others=()
        for j in 1 2 3 4; do [ "$j" = "$k" ] || others+=("$j"); done
        label="without step $k (${steps[k - 1]})"
        if apply "$recipe" "$label" "${others[@]}"; then
            report "$recipe" "$label" "$(outcome)" "fails to compile" "$t0"
        else
            wrong=$((wrong + 1))
        fi
    done
    git -C "$tree" checkout -q -- .
done

if [ "$wrong" -eq 0 ]; then
    echo "recipes: every case as it must be ($((SECONDS - start)) s)"
else
    echo "recipes: $wrong case(s) wrong ($((SECONDS - start)) s)"
    exit 1
fi
