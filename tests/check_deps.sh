#!/usr/bin/env bash
# The dependency check fails, naming the package, when scripts/setup lacks one that the suite
# uses: a copy of scripts/setup without clang-tools-19 (the X86 and NVPTX builds' offload
# packager) must make scripts/check-deps fail with "add 'clang-tools-19'", and the real one pass.
set -uo pipefail
src=$1 work=$2
rm -rf "$work" && mkdir -p "$work/scripts"
fail() { echo "check_deps: FAIL: $*" >&2; exit 1; }
"$src/scripts/check-deps" > "$work/real.txt" 2>&1 || { cat "$work/real.txt"; fail "the real scripts/setup does not cover the suite"; }
cp "$src/scripts/check-deps" "$work/scripts/"
sed 's/ clang-tools-19//' "$src/scripts/setup" > "$work/scripts/setup"
chmod +x "$work/scripts/setup"
grep -q clang-tools-19 "$work/scripts/setup" && fail "could not remove clang-tools-19 from the copy"
if "$work/scripts/check-deps" > "$work/less.txt" 2>&1; then
  cat "$work/less.txt"; fail "check-deps passed without clang-tools-19 in setup"
fi
grep -q "clang-offload-packager.*add 'clang-tools-19'" "$work/less.txt" || { cat "$work/less.txt"; fail "the message does not name clang-tools-19"; }
echo "check_deps: the real setup passes; without clang-tools-19 it fails naming it"
