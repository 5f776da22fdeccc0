#!/usr/bin/env bash
# Instructions per state of the hot path, counted by callgrind: repeatable to the instruction for a
# given binary, whatever else the machine is doing, so a regression shows even where criterion's
# medians are noisy. Needs valgrind. Usage: benches/instructions.sh
set -euo pipefail
cd "$(dirname "$0")/.."
# The bench profile (fat LTO, one codegen unit): the code that `cargo bench` measures.
cargo build --profile bench --example hot_path --quiet
bin="${CARGO_TARGET_DIR:-target}/release/examples/hot_path"
calls=4096
count() { # instructions inside `measured_loop` (the loop over the states) of one run
    valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect='*measured_loop*' \
        "$bin" "$@" 2>&1 | awk '/Collected/ {print $4}'
}
printf '| case | control: instructions per call | batch: instructions per state |\n| --- | ---: | ---: |\n'
for case in n1q1 n3q1 n16q0 n16q4; do
    row="| $case |"
    for mode in control batch; do
        row="$row $(( $(count "$case" "$mode" "$calls") / calls )) |"
    done
    echo "$row"
done
