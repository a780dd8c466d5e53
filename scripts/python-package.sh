#!/usr/bin/env bash
# Installs the Python package coop (python/) into the project's environment `.venv/` as an
# editable install of the workspace build: the native module is the `lib_coop.so` that
# `cargo build --workspace` made, copied beside the Python half (python/pysrc/coop/), and a
# `coop.pth` puts python/pysrc on the environment's path. This is what `maturin develop` does,
# without its second build: maturin builds the crate alone, where Cargo unifies the features of
# its dependencies differently from the workspace build, and recompiles half of coop (about 4 min
# of CPU on a 2-core machine). A wheel for distribution: `.venv/bin/maturin build --release -m
# python/Cargo.toml`.
#
#   bash scripts/python-package.sh     # after cargo build --workspace
set -euo pipefail
cd "$(dirname "$0")/.."
py=$(bash scripts/python-env.sh)
target=${CARGO_TARGET_DIR:-target}
so="$target/debug/lib_coop.so"
if [ ! -f "$so" ]; then
  echo "python-package: $so is missing: run cargo build --workspace first" >&2
  exit 1
fi
install -m 0755 "$so" python/pysrc/coop/_coop.abi3.so
site=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$PWD/python/pysrc" >"$site/coop.pth"
"$py" -c 'import coop' || { echo "python-package: the installed coop does not import" >&2; exit 1; }
echo "python-package: coop installed into $(dirname "$(dirname "$py")") from $so" >&2
