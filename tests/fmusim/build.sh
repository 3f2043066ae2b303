#!/usr/bin/env bash
# Builds fmusim (Reference-FMUs v0.0.39, the Modelica Association's reference importer) into
# target/fmusim/fmusim for tests/python/test_fmusim.py, against the system's libraries (Debian:
# cmake, libsundials-dev, libminizip-dev, libxml2-dev, zlib1g-dev; .ci/run installs them).
# The sources are the directory MAGPIPE_REFERENCE_FMUS if set, else the files fmusim's build
# uses, kept in tests/fmusim/reference-fmus (BSD-2-Clause, its LICENSE.txt beside them); either
# way they are checked against tests/fmusim/SHA256SUMS.
# Does nothing when target/fmusim/fmusim is already v0.0.39.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
target=${CARGO_TARGET_DIR:-target}
case $target in /*) ;; *) target=$root/$target ;; esac
out=$target/fmusim
version=v0.0.39
if [ -x "$out/fmusim" ] && [ "$("$out/fmusim" --version 2>/dev/null | cut -d' ' -f2)" = "$version" ]; then
  echo "fmusim: $out/fmusim is $version"
  exit 0
fi
mkdir -p "$out"
src=${MAGPIPE_REFERENCE_FMUS:-$root/tests/fmusim/reference-fmus}
(cd "$src" && grep -v '^#' "$root/tests/fmusim/SHA256SUMS" | sha256sum -c --quiet -) \
  || { echo "fmusim: $src is not Reference-FMUs $version (tests/fmusim/SHA256SUMS)" >&2; exit 1; }
cmake -S "$root/tests/fmusim" -B "$out/build" -DREFERENCE_FMUS_DIR="$src" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$out/build" -j "$(nproc 2>/dev/null || echo 2)" >/dev/null
cp "$out/build/fmusim" "$out/fmusim"
echo "fmusim: built $("$out/fmusim" --version)"
