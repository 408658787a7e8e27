#!/usr/bin/env bash
# Runs each fuzz target for SECONDS (default 600), one after another, from the kept corpus
# (tests/data/malformed/<target>/, read only) and fuzz/corpus/<target>/ (new inputs land there).
# Crashes land in fuzz/artifacts/<target>/: copy a reproducer into the kept corpus as crash-*.
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-600}"
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(rig depth_image points_csv map urdf mesh joints_csv points)
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t"
    start=$(date +%s)
    echo "fuzz: $t for ${seconds} s"
    # -s none: the project is safe Rust; panics, not memory errors, are what is looked for.
    nice cargo +nightly fuzz run -s none "$t" "corpus/$t" "../tests/data/malformed/$t" -- \
        -max_total_time="$seconds" -rss_limit_mb=4096 -print_final_stats=1 2>&1 | tail -n 25
    echo "fuzz: $t ran $(( $(date +%s) - start )) s"
done
